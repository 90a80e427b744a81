#include "surftex/eval/spectrum.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <string>
#include <unsupported/Eigen/FFT>  // Eigen's FFT module (kissfft inside): mixed radix, any size

#include "surftex/core/error.h"
#include "surftex/eval/elements.h"

namespace surftex {

std::vector<double> radial_power_spectrum(const Image& img, int x0, int y0, int w, int h) {
  if (w < 4 || h < 4 || x0 < 0 || y0 < 0 || x0 + w > img.width || y0 + h > img.height)
    throw InvalidArgument("spectrum: window " + std::to_string(w) + " x " + std::to_string(h) + " at (" +
                          std::to_string(x0) + ", " + std::to_string(y0) + ") is not a 4 x 4 or larger window of the " +
                          std::to_string(img.width) + " x " + std::to_string(img.height) + " image");
  using C = std::complex<double>;
  std::vector<double> g(static_cast<std::size_t>(w) * h);
  double mean = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const RGB& p = img.at(x0 + x, y0 + y);
      mean += g[static_cast<std::size_t>(y) * w + x] = (double(p[0]) + p[1] + p[2]) / 3.0;
    }
  mean /= static_cast<double>(g.size());
  // Periodic Hann window, separable: hx(x) = sin^2(pi x / w).
  auto hann = [](int n) {
    std::vector<double> v(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) v[i] = std::pow(std::sin(std::numbers::pi * i / n), 2);
    return v;
  };
  const std::vector<double> hx = hann(w), hy = hann(h);
  double hsum2 = 0;
  for (double a : hy)
    for (double b : hx) hsum2 += a * a * b * b;
  std::vector<C> f(g.size());
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      f[i] = (g[i] - mean) * hx[x] * hy[y];
    }
  Eigen::FFT<double> fft;
  std::vector<C> in(static_cast<std::size_t>(std::max(w, h))), out;
  for (int y = 0; y < h; ++y) {  // rows
    in.assign(f.begin() + static_cast<std::ptrdiff_t>(y) * w, f.begin() + static_cast<std::ptrdiff_t>(y + 1) * w);
    fft.fwd(out, in);
    std::copy(out.begin(), out.end(), f.begin() + static_cast<std::ptrdiff_t>(y) * w);
  }
  in.resize(static_cast<std::size_t>(h));
  for (int x = 0; x < w; ++x) {  // columns
    for (int y = 0; y < h; ++y) in[y] = f[static_cast<std::size_t>(y) * w + x];
    fft.fwd(out, in);
    for (int y = 0; y < h; ++y) f[static_cast<std::size_t>(y) * w + x] = out[y];
  }
  const int N = std::min(w, h), R = N / 2;
  std::vector<double> sum(static_cast<std::size_t>(R), 0.0), count(static_cast<std::size_t>(R), 0.0);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const double fu = (u <= w / 2 ? u : u - w) / double(w), fv = (v <= h / 2 ? v : v - h) / double(h);
      const int r = static_cast<int>(std::lround(N * std::sqrt(fu * fu + fv * fv)));
      if (r < 1 || r > R) continue;
      sum[r - 1] += std::norm(f[static_cast<std::size_t>(v) * w + u]) / hsum2;
      count[r - 1] += 1;
    }
  for (int r = 0; r < R; ++r) sum[r] /= count[r];  // every ring r >= 1 holds a lattice point
  return sum;
}

std::vector<double> welch_power_spectrum(const Image& img, int x0, int y0, int w, int h) {
  const int sw = w / 2, sh = h / 2;
  std::vector<double> sum;
  int n = 0;
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) {
      const std::vector<double> p = radial_power_spectrum(img, x0 + i * (w - sw) / 2, y0 + j * (h - sh) / 2, sw, sh);
      if (sum.empty()) sum.assign(p.size(), 0.0);
      for (std::size_t r = 0; r < p.size(); ++r) sum[r] += p[r];
      ++n;
    }
  for (double& v : sum) v /= n;
  return sum;
}

SpectrumReport spectrum_error(const Image& sample, const Image& result) {
  check_result_covers_sample("spectrum", sample, result);
  const int w = sample.width, h = sample.height;
  SpectrumReport rep;
  rep.sample = welch_power_spectrum(sample, 0, 0, w, h);
  rep.result.assign(rep.sample.size(), 0.0);
  int n = 0;
  for (int y0 : covering_window_starts(result.height, h))
    for (int x0 : covering_window_starts(result.width, w)) {
      const std::vector<double> p = welch_power_spectrum(result, x0, y0, w, h);
      for (std::size_t r = 0; r < p.size(); ++r) rep.result[r] += p[r];
      ++n;
    }
  for (double& p : rep.result) p /= n;
  // Shape, not level: each spectrum divided by its mean power over the disc (ring r weighted
  // by r, its share of the lattice points), so that a result with the sample's spectrum at
  // another contrast scores 0 here (the contrast is the histogram's business).
  auto normalise = [](std::vector<double>& p) {
    double s = 0, wsum = 0;
    for (std::size_t i = 0; i < p.size(); ++i) s += (i + 1.0) * p[i], wsum += i + 1.0;
    if (s > 0)
      for (double& v : p) v *= wsum / s;
  };
  normalise(rep.sample);
  normalise(rep.result);
  // A floor far below 8-bit quantisation noise (1/255^2/12 ~ 1e-6), so that a flat image
  // scores finitely.
  constexpr double kFloor = 1e-12;
  const std::size_t R = rep.sample.size();
  double lo = 0, hi = 0;
  int nlo = 0, nhi = 0;
  for (std::size_t i = 0; i < R; ++i) {
    const double d = std::log2(rep.result[i] + kFloor) - std::log2(rep.sample[i] + kFloor);
    rep.error += std::abs(d);
    const std::size_t r = i + 1, N = 2 * R;  // N: the sub-window's size
    if (8 * r <= N) lo += d, ++nlo;
    if (4 * r > N) hi += d, ++nhi;
  }
  rep.error /= static_cast<double>(R);
  rep.low = nlo ? lo / nlo : 0.0;
  rep.high = nhi ? hi / nhi : 0.0;
  return rep;
}

}  // namespace surftex
