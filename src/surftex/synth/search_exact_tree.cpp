#include "surftex/synth/search_exact_tree.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace surftex::exact {

KdTree KdTree::build(const std::vector<float>& pc, int D, const std::vector<float>& r1, int d1, int leaf_size) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  KdTree T;
  T.head_dims = d1;
  T.head_stride = (d1 + 15) / 16 * 16;
  const int hs = T.head_stride;
  const std::int64_t N = static_cast<std::int64_t>(r1.size());
  std::vector<std::int32_t> perm(N);
  std::iota(perm.begin(), perm.end(), 0);
  struct Work {
    std::int64_t lo, hi;
    std::int32_t parent;  // node whose second child this is (-1: first child or root)
  };
  std::vector<Work> work{{0, N, -1}};
  while (!work.empty()) {
    const Work wk = work.back();
    work.pop_back();
    const std::int32_t id = static_cast<std::int32_t>(T.nodes.size());
    if (wk.parent >= 0) T.nodes[wk.parent].second = id;
    T.nodes.emplace_back();
    std::vector<float> lo(d1, kInf), hi(d1, -kInf);
    float rlo = kInf, rhi = 0;
    for (std::int64_t i = wk.lo; i < wk.hi; ++i) {
      const float* x = &pc[static_cast<std::size_t>(perm[i]) * D];
      for (int j = 0; j < d1; ++j) {
        lo[j] = std::min(lo[j], x[j]);
        hi[j] = std::max(hi[j], x[j]);
      }
      rlo = std::min(rlo, r1[perm[i]]);
      rhi = std::max(rhi, r1[perm[i]]);
    }
    for (int j = 0; j < hs; ++j) T.boxes.push_back(j < d1 ? lo[j] - 1e-6f * std::abs(lo[j]) - 1e-7f : -kInf);
    for (int j = 0; j < hs; ++j) T.boxes.push_back(j < d1 ? hi[j] + 1e-6f * std::abs(hi[j]) + 1e-7f : kInf);
    T.nodes.back().trailing_lo = rlo * (1.f - 1e-6f);
    T.nodes.back().trailing_hi = rhi * (1.f + 1e-6f);
    if (wk.hi - wk.lo <= leaf_size) {
      T.nodes.back().leaf = static_cast<std::int32_t>(T.leaf_members.size());
      T.leaf_members.emplace_back(perm.begin() + wk.lo, perm.begin() + wk.hi);
      continue;
    }
    int split = 0;
    for (int j = 1; j < d1; ++j)
      if (hi[j] - lo[j] > hi[split] - lo[split]) split = j;
    const std::int64_t mid = wk.lo + (wk.hi - wk.lo) / 2;
    std::nth_element(perm.begin() + wk.lo, perm.begin() + mid, perm.begin() + wk.hi, [&](std::int32_t a, std::int32_t b) {
      const float xa = pc[static_cast<std::size_t>(a) * D + split], xb = pc[static_cast<std::size_t>(b) * D + split];
      return xa < xb || (xa == xb && a < b);
    });
    work.push_back({mid, wk.hi, id});  // second child, built after the first
    work.push_back({wk.lo, mid, -1});
  }
  T.parent.assign(T.nodes.size(), -1);
  for (std::size_t i = 0; i < T.nodes.size(); ++i) {
    const Node& nd = T.nodes[i];
    if (nd.leaf < 0) T.parent[i + 1] = T.parent[static_cast<std::size_t>(nd.second)] = static_cast<std::int32_t>(i);
  }
  return T;
}

}  // namespace surftex::exact
