#include "surftex/eval/elements.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "surftex/core/error.h"

namespace surftex {

float otsu_threshold(const Image& grey) {
  std::vector<double> hist(256, 0.0);
  for (const RGB& p : grey.pixels) hist[static_cast<std::size_t>(std::clamp(p[0], 0.f, 1.f) * 255.f + 0.5f)] += 1;
  const double n = static_cast<double>(grey.pixels.size());
  double total = 0;
  for (int i = 0; i < 256; ++i) total += i * hist[i];
  double w0 = 0, sum0 = 0, best = -1;
  int t_best = 127;
  for (int t = 0; t < 255; ++t) {  // class 0: bins <= t
    w0 += hist[t];
    sum0 += t * hist[t];
    const double w1 = n - w0;
    if (w0 <= 0 || w1 <= 0) continue;
    const double m0 = sum0 / w0, m1 = (total - sum0) / w1;
    const double between = w0 * w1 * (m0 - m1) * (m0 - m1);
    if (between > best) best = between, t_best = t;
  }
  return (t_best + 0.5f) / 255.f;  // between bin t (dark) and t + 1 (bright)
}

Image blurred_grey(const Image& img, double sigma) {
  if (img.empty()) throw InvalidArgument("element sizes: empty image");
  const int W = img.width, H = img.height;
  const int r = std::max(1, static_cast<int>(std::ceil(3 * sigma)));
  std::vector<double> k(2 * r + 1);
  double ks = 0;
  for (int i = -r; i <= r; ++i) ks += k[i + r] = std::exp(-0.5 * i * i / (sigma * sigma));
  for (double& x : k) x /= ks;
  std::vector<double> g(static_cast<std::size_t>(W) * H), t(g.size());
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const RGB& p = img.at(x, y);
      g[static_cast<std::size_t>(y) * W + x] = (double(p[0]) + p[1] + p[2]) / 3.0;
    }
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      double s = 0;
      for (int i = -r; i <= r; ++i) s += k[i + r] * g[static_cast<std::size_t>(y) * W + std::clamp(x + i, 0, W - 1)];
      t[static_cast<std::size_t>(y) * W + x] = s;
    }
  Image out(W, H);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      double s = 0;
      for (int i = -r; i <= r; ++i) s += k[i + r] * t[static_cast<std::size_t>(std::clamp(y + i, 0, H - 1)) * W + x];
      const float v = static_cast<float>(s);
      out.at(x, y) = RGB{v, v, v};
    }
  return out;
}

ElementSizes element_sizes(const Image& grey, float threshold, int x0, int y0, int w, int h) {
  std::vector<std::uint8_t> bright(static_cast<std::size_t>(w) * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) bright[static_cast<std::size_t>(y) * w + x] = grey.at(x0 + x, y0 + y)[0] > threshold;
  std::vector<std::int32_t> label(bright.size(), -1);
  std::vector<std::int32_t> stack;
  double sum_a[2] = {0, 0}, sum_alog[2] = {0, 0};
  for (std::size_t start = 0; start < bright.size(); ++start) {
    if (label[start] >= 0) continue;
    const std::uint8_t phase = bright[start];
    std::int64_t area = 0;
    label[start] = 1;
    stack.assign(1, static_cast<std::int32_t>(start));
    while (!stack.empty()) {  // flood fill, 4-connected
      const std::int32_t i = stack.back();
      stack.pop_back();
      ++area;
      const int x = i % w, y = i / w;
      const std::int32_t nb[4] = {x > 0 ? i - 1 : -1, x + 1 < w ? i + 1 : -1, y > 0 ? i - w : -1, y + 1 < h ? i + w : -1};
      for (std::int32_t j : nb)
        if (j >= 0 && label[j] < 0 && bright[j] == phase) label[j] = 1, stack.push_back(j);
    }
    const double a = static_cast<double>(area);
    sum_a[phase] += a;
    sum_alog[phase] += a * std::log2(a);
  }
  ElementSizes s;
  s.dark = sum_a[0] > 0 ? sum_alog[0] / sum_a[0] : 0.0;  // an absent phase: as if of 1-pixel elements
  s.bright = sum_a[1] > 0 ? sum_alog[1] / sum_a[1] : 0.0;
  return s;
}

// Windows of the sample's size covering the result: along each axis as many as it takes
// (ceil(R / w)), spread evenly from one border to the other (they overlap where R is not a
// multiple of w), so that every pixel is measured and none is favoured by position.
void check_result_covers_sample(const std::string& measure, const Image& sample, const Image& result) {
  if (sample.empty() || result.empty()) throw InvalidArgument(measure + ": empty image");
  if (result.width < sample.width || result.height < sample.height)
    throw InvalidArgument(measure + ": the result (" + std::to_string(result.width) + " x " +
                          std::to_string(result.height) + ") is smaller than the sample (" +
                          std::to_string(sample.width) + " x " + std::to_string(sample.height) + ")");
}

std::vector<int> covering_window_starts(int R, int w) {
  const int n = (R + w - 1) / w;
  std::vector<int> s;
  for (int i = 0; i < n; ++i) s.push_back(n == 1 ? 0 : static_cast<int>((static_cast<std::int64_t>(R - w) * i) / (n - 1)));
  return s;
}

ElementReport element_size_error(const Image& sample, const Image& result) {
  check_result_covers_sample("element sizes", sample, result);
  const int w = sample.width, h = sample.height;
  ElementReport rep;
  const Image gs = blurred_grey(sample), gr = blurred_grey(result);
  rep.threshold = otsu_threshold(gs);
  rep.sample = element_sizes(gs, rep.threshold, 0, 0, w, h);
  double sb = 0, sd = 0;
  int n = 0;
  for (int y0 : covering_window_starts(result.height, h))
    for (int x0 : covering_window_starts(result.width, w)) {
      const ElementSizes e = element_sizes(gr, rep.threshold, x0, y0, w, h);
      sb += e.bright, sd += e.dark, ++n;
    }
  rep.result.bright = sb / n;
  rep.result.dark = sd / n;
  rep.error = std::max(std::abs(rep.result.bright - rep.sample.bright), std::abs(rep.result.dark - rep.sample.dark));
  return rep;
}

}  // namespace surftex
