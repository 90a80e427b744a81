#include "surftex/eval/orientation.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "surftex/core/error.h"

namespace surftex {

namespace {
constexpr double kDeg = 180.0 / 3.14159265358979323846;
constexpr double kDerivativeScale = 1.0;  // px
double wrap180(double a) {
  double x = std::fmod(a, 180.0);
  return x < 0 ? x + 180.0 : x;
}
}  // namespace

StructureOrientation structure_orientation(const Image& img) {
  if (img.width < 3 || img.height < 3) throw InvalidArgument("orientation needs an image of at least 3 x 3 pixels");
  // Grey image smoothed by a Gaussian of kDerivativeScale px (the tensor's derivative scale,
  // clamp-to-edge), then central differences: derivatives of Gaussian.
  const int W = img.width, H = img.height;
  std::vector<double> g(static_cast<std::size_t>(W) * H), t(g.size());
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const RGB& p = img.at(x, y);
      g[static_cast<std::size_t>(y) * W + x] = (static_cast<double>(p[0]) + p[1] + p[2]) / 3.0;
    }
  const int R = static_cast<int>(std::ceil(3 * kDerivativeScale));
  std::vector<double> k(2 * R + 1);
  double ks = 0;
  for (int i = -R; i <= R; ++i) ks += k[i + R] = std::exp(-0.5 * i * i / (kDerivativeScale * kDerivativeScale));
  for (double& v : k) v /= ks;
  for (int pass = 0; pass < 2; ++pass) {
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        double s = 0;
        for (int i = -R; i <= R; ++i) {
          const int xx = pass == 0 ? std::clamp(x + i, 0, W - 1) : x, yy = pass == 1 ? std::clamp(y + i, 0, H - 1) : y;
          s += k[i + R] * g[static_cast<std::size_t>(yy) * W + xx];
        }
        t[static_cast<std::size_t>(y) * W + x] = s;
      }
    g.swap(t);
  }
  auto grey = [&](int x, int y) { return g[static_cast<std::size_t>(y) * W + x]; };
  double xx = 0, xy = 0, yy = 0;
  for (int y = 1; y + 1 < img.height; ++y)
    for (int x = 1; x + 1 < img.width; ++x) {
      const double gx = 0.5 * (grey(x + 1, y) - grey(x - 1, y));
      const double gy = 0.5 * (grey(x, y - 1) - grey(x, y + 1));  // y up: counter-clockwise as seen
      xx += gx * gx, xy += gx * gy, yy += gy * gy;
    }
  StructureOrientation o;
  const double tr = xx + yy;
  if (!(tr > 0)) return o;
  o.coherence = std::sqrt((xx - yy) * (xx - yy) + 4 * xy * xy) / tr;
  o.angle_deg = wrap180(0.5 * std::atan2(2 * xy, xx - yy) * kDeg + 90.0);
  return o;
}

OrientationReport compare_orientation(const Image& result, const Image& sample, std::optional<double> asked_deg) {
  const StructureOrientation r = structure_orientation(result), s = structure_orientation(sample);
  OrientationReport o;
  o.angle_deg_result = r.angle_deg;
  o.angle_deg_sample = s.angle_deg;
  o.coherence_result = r.coherence;
  o.coherence_sample = s.coherence;
  o.coherence_ratio = s.coherence > 0 ? r.coherence / s.coherence : 0;
  o.asked_deg = asked_deg;
  const double e = wrap180(r.angle_deg - s.angle_deg - asked_deg.value_or(0.0));
  o.angle_error_deg = std::min(e, 180.0 - e);
  return o;
}

}  // namespace surftex
