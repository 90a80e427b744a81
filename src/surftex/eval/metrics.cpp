#include "surftex/eval/metrics.h"

#include <algorithm>
#include <cmath>

#include "surftex/core/error.h"

namespace surftex {

double wasserstein_1d(std::vector<std::pair<double, double>> a, std::vector<std::pair<double, double>> b) {
  // W1 = integral |F_a(x) - F_b(x)| dx over the merged breakpoints of the two CDFs.
  auto normalise = [](std::vector<std::pair<double, double>>& v) {
    std::sort(v.begin(), v.end());
    double s = 0;
    for (auto& p : v) s += p.second;
    if (!(s > 0)) throw InvalidArgument("wasserstein: weights must sum to a positive number");
    for (auto& p : v) p.second /= s;
  };
  if (a.empty() || b.empty()) throw InvalidArgument("wasserstein: empty distribution");
  normalise(a);
  normalise(b);
  std::size_t i = 0, j = 0;
  double fa = 0, fb = 0, x = std::min(a[0].first, b[0].first), w = 0;
  while (i < a.size() || j < b.size()) {
    const double xa = i < a.size() ? a[i].first : INFINITY;
    const double xb = j < b.size() ? b[j].first : INFINITY;
    const double nx = std::min(xa, xb);
    w += std::abs(fa - fb) * (nx - x);
    x = nx;
    while (i < a.size() && a[i].first == x) fa += a[i++].second;
    while (j < b.size() && b[j].first == x) fb += b[j++].second;
  }
  return w;
}

double histogram_w1(const std::vector<RGB>& a, const std::vector<double>& wa, const std::vector<RGB>& b,
                    const std::vector<double>& wb) {
  double total = 0;
  for (int c = 0; c < 3; ++c) {
    std::vector<std::pair<double, double>> va(a.size()), vb(b.size());
    for (std::size_t i = 0; i < a.size(); ++i) va[i] = {a[i][c], wa.empty() ? 1.0 : wa[i]};
    for (std::size_t i = 0; i < b.size(); ++i) vb[i] = {b[i][c], wb.empty() ? 1.0 : wb[i]};
    total += wasserstein_1d(std::move(va), std::move(vb));
  }
  return total / 3.0;
}

}  // namespace surftex
