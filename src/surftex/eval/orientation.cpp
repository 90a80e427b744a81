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

namespace {
// Coherence and angle of the stripes from a structure tensor [[xx, xy], [xy, yy]] of gradients:
// the stripes run across the dominant gradient, hence the 90 degrees.
StructureOrientation from_tensor(double xx, double xy, double yy) {
  StructureOrientation o;
  const double tr = xx + yy;
  if (!(tr > 0)) return o;
  o.coherence = std::sqrt((xx - yy) * (xx - yy) + 4 * xy * xy) / tr;
  o.angle_deg = wrap180(0.5 * std::atan2(2 * xy, xx - yy) * kDeg + 90.0);
  return o;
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
  return from_tensor(xx, xy, yy);
}

StructureOrientation mesh_structure_orientation(const HierarchyLevel& L, const FaceSignal& colours,
                                                const std::vector<float>& field_angle) {
  const Index nf = L.num_faces();
  if (colours.size() != static_cast<std::size_t>(nf) || field_angle.size() != static_cast<std::size_t>(nf))
    throw InvalidArgument("mesh orientation: the colours or the field do not match the mesh's faces");
  // Faces around each vertex (CSR).
  const std::size_t nv = L.mesh.positions.size();
  std::vector<std::int64_t> start(nv + 1, 0);
  for (const auto& t : L.mesh.faces)
    for (int i = 0; i < 3; ++i) ++start[static_cast<std::size_t>(t[i]) + 1];
  for (std::size_t v = 0; v < nv; ++v) start[v + 1] += start[v];
  std::vector<Index> around(static_cast<std::size_t>(start[nv]));
  {
    std::vector<std::int64_t> fill(start.begin(), start.end() - 1);
    for (Index f = 0; f < nf; ++f)
      for (int i = 0; i < 3; ++i) around[static_cast<std::size_t>(fill[L.mesh.faces[f][i]]++)] = f;
  }
  auto grey = [&](Index f) { return (static_cast<double>(colours[f][0]) + colours[f][1] + colours[f][2]) / 3.0; };
  double xx = 0, xy = 0, yy = 0;
  #pragma omp parallel for schedule(static) reduction(+ : xx, xy, yy)
  for (Index f = 0; f < nf; ++f) {
    const float a = field_angle[f];
    if (std::isnan(a)) continue;
    const Vec3 n = face_normal(L.mesh, f);
    const auto& t = L.mesh.faces[f];
    Vec3 e0 = (L.mesh.positions[t[0]] + L.mesh.positions[t[1]]) * 0.5 - L.centroid[f];
    e0 = normalized(e0 - n * dot(e0, n));  // face_frame's e0 (synth/direction_field.h)
    const Vec3 e1 = cross(n, e0);
    const Vec3 u = e0 * std::cos(a) + e1 * std::sin(a), v = cross(n, u);
    // Normal equations of the least-squares gradient; a face shared by two corners counts once
    // per corner, which weighs the edge neighbours double (as a 1-ring stencil should).
    double a11 = 0, a12 = 0, a22 = 0, b1 = 0, b2 = 0;
    const double gf = grey(f);
    for (int i = 0; i < 3; ++i)
      for (std::int64_t j = start[t[i]]; j < start[t[i] + 1]; ++j) {
        const Index g = around[static_cast<std::size_t>(j)];
        if (g == f) continue;
        const Vec3 d = L.centroid[g] - L.centroid[f];
        const double du = dot(d, u), dv = dot(d, v), dy = grey(g) - gf;
        a11 += du * du, a12 += du * dv, a22 += dv * dv, b1 += du * dy, b2 += dv * dy;
      }
    const double det = a11 * a22 - a12 * a12;
    if (!(det > 1e-12 * (a11 + a22) * (a11 + a22))) continue;
    const double gx = (a22 * b1 - a12 * b2) / det, gy = (a11 * b2 - a12 * b1) / det;
    const double w = L.area[f];
    xx += w * gx * gx, xy += w * gx * gy, yy += w * gy * gy;
  }
  return from_tensor(xx, xy, yy);
}

namespace {
// The report of result orientation r against the sample's s, the angle error taken after
// turning the sample by `asked_deg` (modulo 180: stripes have no sign).
OrientationReport report_of(const StructureOrientation& r, const StructureOrientation& s, std::optional<double> asked_deg) {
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
}  // namespace

OrientationReport compare_mesh_orientation(const HierarchyLevel& level, const FaceSignal& colours,
                                           const std::vector<float>& field_angle, const Image& sample) {
  return report_of(mesh_structure_orientation(level, colours, field_angle), structure_orientation(sample), std::nullopt);
}

OrientationReport compare_orientation(const Image& result, const Image& sample, std::optional<double> asked_deg) {
  return report_of(structure_orientation(result), structure_orientation(sample), asked_deg);
}

}  // namespace surftex
