#include "surftex/eval/emd.h"

#include <lemon/network_simplex.h>
#include <lemon/smart_graph.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <unordered_map>

#include "surftex/core/error.h"

namespace surftex {

namespace {

// Masses scaled to integers summing to exactly kScale (largest remainder rounding), so that
// the network simplex works on exact integer flows.
constexpr std::int64_t kScale = std::int64_t{1} << 40;

std::vector<std::int64_t> integer_masses(const std::vector<double>& w, const char* side) {
  double sum = 0;
  for (double x : w) {
    if (!(x >= 0) || !std::isfinite(x))
      throw InvalidArgument(std::string("transport: the ") + side + " weights must be finite and >= 0");
    sum += x;
  }
  if (!(sum > 0)) throw InvalidArgument(std::string("transport: the ") + side + " weights sum to 0");
  std::vector<std::int64_t> m(w.size());
  std::vector<std::pair<double, std::size_t>> rest(w.size());
  std::int64_t total = 0;
  for (std::size_t i = 0; i < w.size(); ++i) {
    const double x = w[i] / sum * static_cast<double>(kScale);
    m[i] = static_cast<std::int64_t>(std::floor(x));
    total += m[i];
    rest[i] = {x - static_cast<double>(m[i]), i};
  }
  // Hand the units lost by flooring to the largest remainders (ties: lowest index).
  std::sort(rest.begin(), rest.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first > b.first : a.second < b.second;
  });
  for (std::size_t k = 0; total < kScale; ++k, ++total) ++m[rest[k % rest.size()].second];
  for (std::size_t k = 0; total > kScale; ++k) {  // rounding of the doubles can overshoot
    std::int64_t& x = m[rest[rest.size() - 1 - k % rest.size()].second];
    if (x > 0) --x, --total;
  }
  return m;
}

}  // namespace

double transport_cost(const std::vector<double>& supply, const std::vector<double>& demand,
                      const std::vector<double>& cost) {
  const std::size_t n = supply.size(), m = demand.size();
  if (n == 0 || m == 0) throw InvalidArgument("transport: both distributions need at least one point");
  if (cost.size() != n * m)
    throw InvalidArgument("transport: the cost matrix has " + std::to_string(cost.size()) + " entries, expected " +
                          std::to_string(n) + " x " + std::to_string(m));
  for (double c : cost)
    if (!(c >= 0) || !std::isfinite(c)) throw InvalidArgument("transport: costs must be finite and >= 0");
  const std::vector<std::int64_t> a = integer_masses(supply, "supply"), b = integer_masses(demand, "demand");

  // Integer costs too: with double costs LEMON's pivot rules were seen to cycle for minutes on
  // degenerate pivots (rounded reduced costs); integers make every test exact. Costs are
  // scaled by up to 2^20 (less where the potentials, bounded by (n + m + 1) * max cost, could
  // overflow), and the plan found is priced with the given costs.
  double max_cost = 0;
  for (double c : cost) max_cost = std::max(max_cost, c);
  const double unit = max_cost > 0 ? std::min(1048576.0, 0x1p61 / (static_cast<double>(n + m + 1) * max_cost)) : 1.0;
  using Graph = lemon::SmartDigraph;
  Graph g;
  g.reserveNode(static_cast<int>(n + m));
  g.reserveArc(static_cast<int>(n * m));
  std::vector<Graph::Node> na(n), nb(m);
  for (auto& v : na) v = g.addNode();
  for (auto& v : nb) v = g.addNode();
  Graph::NodeMap<std::int64_t> sup(g);
  Graph::ArcMap<std::int64_t> arc_cost(g);
  Graph::ArcMap<double> true_cost(g);
  for (std::size_t i = 0; i < n; ++i) sup[na[i]] = a[i];
  for (std::size_t j = 0; j < m; ++j) sup[nb[j]] = -b[j];
  for (std::size_t i = 0; i < n; ++i) {
    if (a[i] == 0) continue;
    for (std::size_t j = 0; j < m; ++j)
      if (b[j] != 0) {
        const Graph::Arc e = g.addArc(na[i], nb[j]);
        arc_cost[e] = std::llround(cost[i * m + j] * unit);
        true_cost[e] = cost[i * m + j];
      }
  }
  lemon::NetworkSimplex<Graph, std::int64_t, std::int64_t> ns(g);
  ns.supplyMap(sup).costMap(arc_cost);
  const auto status = ns.run();
  // The problem is a complete bipartite transport with equal totals: always feasible, bounded.
  if (status != lemon::NetworkSimplex<Graph, std::int64_t, std::int64_t>::OPTIMAL)
    throw InvalidArgument("transport: the network simplex found no optimal plan");
  double total = 0;
  for (Graph::ArcIt e(g); e != lemon::INVALID; ++e) total += static_cast<double>(ns.flow(e)) * true_cost[e];
  return total / static_cast<double>(kScale);
}

std::array<double, 3> ColourHistogram::centre(std::size_t i) const {
  const int f = bin[i];
  const int b[3] = {f / (bins * bins), (f / bins) % bins, f % bins};
  std::array<double, 3> c{};
  for (int k = 0; k < 3; ++k) c[k] = (b[k] + 0.5) * 256.0 / bins - 0.5;
  return c;
}

ColourHistogram colour_histogram(const std::vector<RGB>& values, const std::vector<double>& weights, int bins) {
  if (bins < 1 || bins > 256) throw InvalidArgument("colour histogram: bins must be in [1, 256] (got " + std::to_string(bins) + ")");
  if (!weights.empty() && weights.size() != values.size())
    throw InvalidArgument("colour histogram: " + std::to_string(weights.size()) + " weights for " +
                          std::to_string(values.size()) + " values");
  std::unordered_map<int, double> acc;
  for (std::size_t i = 0; i < values.size(); ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    if (!(w > 0)) continue;
    int f = 0;
    for (int c = 0; c < 3; ++c) {
      double x = static_cast<double>(values[i][c]) * 255.0;
      x = std::isnan(x) ? 0.0 : std::clamp(x, 0.0, 255.0);
      f = f * bins + std::min(bins - 1, static_cast<int>(std::floor(x * bins / 256.0)));
    }
    acc[f] += w;
  }
  if (acc.empty()) throw InvalidArgument("colour histogram: no value with a positive weight");
  ColourHistogram h;
  h.bins = bins;
  std::vector<std::pair<int, double>> v(acc.begin(), acc.end());
  std::sort(v.begin(), v.end());
  for (const auto& [f, w] : v) h.bin.push_back(f), h.weight.push_back(w);
  return h;
}

double histogram_emd_rgb(const ColourHistogram& a, const ColourHistogram& b) {
  if (a.bins != b.bins) throw InvalidArgument("histogram EMD: the histograms have different bin counts");
  std::vector<double> cost(a.bin.size() * b.bin.size());
  for (std::size_t i = 0; i < a.bin.size(); ++i) {
    const auto ca = a.centre(i);
    for (std::size_t j = 0; j < b.bin.size(); ++j) {
      const auto cb = b.centre(j);
      double d = 0;
      for (int k = 0; k < 3; ++k) d += (ca[k] - cb[k]) * (ca[k] - cb[k]);
      cost[i * b.bin.size() + j] = std::sqrt(d);
    }
  }
  return transport_cost(a.weight, b.weight, cost);
}

double histogram_emd_rgb(const std::vector<RGB>& a, const std::vector<double>& wa, const std::vector<RGB>& b,
                         const std::vector<double>& wb, int bins) {
  return histogram_emd_rgb(colour_histogram(a, wa, bins), colour_histogram(b, wb, bins));
}

}  // namespace surftex
