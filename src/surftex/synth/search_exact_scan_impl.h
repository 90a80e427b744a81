// The leaf scans' algorithm (search_exact_scan.h), shared by both implementations: each
// instantiates it with its block primitives (Kernel), which bound one block of 16 members in
// the integer stages, and its completion (Kernel::row_bounds). Included by
// search_exact_scan_portable.cpp and search_exact_scan_avx512.cpp only.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "surftex/synth/search_exact_scan.h"

namespace surftex::exact {

// Kernel provides:
//   static void stage_blocks(const ExactIndex&, const QuantisedBlocks::Leaf&, const Penalty&, Scratch&,
//                            bool per_lane, int K, std::uint32_t e1all, std::uint32_t e2all);
//     pushes to s.survivors the lanes of the leaf whose stage-1 and stage-2 bounds are within
//     the thresholds (e1all / e2all, with per_lane also their level's), in lane order;
//   static void lane_levels(const ExactIndex&, std::int32_t block, const Penalty&, const Scratch&, int K,
//                           std::int32_t level[16]);
//     count_level of the block's lanes (0 for padding), from s.lane_count when given;
//   static void masked_stages(const ExactIndex&, std::int32_t block, Scratch&, const Lanes& thresholds,
//                             const std::int32_t level[16], const MaskedSteps&);
//     pushes to s.masked_survivors the block's lanes whose masked stage bounds are within;
//   static void row_bounds(const ExactIndex&, std::size_t lane, const Scratch&, double out[3], double* upper);
//     the completion's bounds (search_exact_scan.h).

/// The masked stages' constants of one leaf scan.
struct MaskedSteps {
  float root1, root2;  // sqrt(n1), sqrt(n2)
  float step;          // the stage step
  float group_step;    // the group deviations' step, rounded up
  float up;            // relative allowance of the float sums
};

template <class Kernel>
void scan_leaf(const ExactIndex& ix, int leaf, const Query& q, const Penalty& p, Scratch& s, Match& best) {
  const QuantisedBlocks& Q = ix.blocks;
  ++s.visits;
  const QuantisedBlocks::Leaf& cl = Q.leaves[leaf];
  s.survivors.clear();
  const float t1 = s.prune ? threshold_f(s.slack * best.penalised, s.min_factor) : kInf;
  const bool per_lane = s.prune && p.counts;
  const int K = per_lane ? ensure_thresholds(ix, p, best, s) : 1;
  const std::uint32_t e1all = integer_threshold(t1, Q.stage_step, Q.head_dims + 1);
  const std::uint32_t e2all = integer_threshold(t1, Q.stage_step, Q.stage2_dims + 1);
  Kernel::stage_blocks(ix, cl, p, s, per_lane, K, e1all, e2all);
  // The survivors' whole distances from their integer rows (all D coordinates, row_bounds).
  // An exact search takes first the survivor of smallest stage-2 bound times its level's
  // factor, then the others in lane order, each tested again against stage 2's threshold at
  // the current best if the best has improved since the blocks were scanned. In the first
  // leaf, with no best yet, every member survives: the nearest one, measured first, rules out
  // most of the others before their rows are read (the bunny at 250k faces: rows completed
  // per finest query 284 -> 84, reference evaluations 7.7 -> 3.4; a full sort by stage-2
  // bound alone cost more than it saved). Only speed depends on this order: the answer is the
  // minimum of (penalised distance, candidate, rotation) whatever the order, and the test
  // again is stage 2's own at a best that has only fallen.
  const bool ordered = s.ordered();
  if (ordered && s.survivors.size() > 1) {
    const std::vector<double>* tab = per_lane ? p.factor_sq : nullptr;
    auto m = std::min_element(s.survivors.begin(), s.survivors.end(), [tab](const Scratch::Survivor& a, const Scratch::Survivor& b) {
      return order_key(a.e2, tab, a.level) < order_key(b.e2, tab, b.level);
    });
    std::iter_swap(s.survivors.begin(), m);
  }
  float t = t1;
  bool improved = false;        // whether the best fell since the blocks were scanned
  std::uint32_t e2now = e2all;  // without per-lane levels, stage 2's threshold at the current best
  for (const Scratch::Survivor& sv : s.survivors) {
    const std::size_t lane = sv.lane;
    // (With per-lane levels, s.stage2_threshold is refreshed below whenever the best falls.)
    if (ordered && improved && sv.e2 > (per_lane ? s.stage2_threshold[sv.level] : e2now)) continue;
    ++s.lanes_measured;
    double root[3], upper[3];
    Kernel::row_bounds(ix, lane, s, root, s.defer ? upper : nullptr);
    float dist[3];
    for (int r = 0; r < 3; ++r) dist[r] = static_cast<float>(root[r] * root[r] * (1.0 - 1e-6));
    if (!(std::min({dist[0], dist[1], dist[2]}) <= t)) continue;
    const double before = best.penalised;
    if (s.defer)
      defer(ix, lane, dist, upper, q, p, s, best);
    else
      evaluate(ix, lane, dist, q, p, s, best);
    if (s.prune && best.penalised != before) {
      improved = true;
      t = threshold_f(s.slack * best.penalised, s.min_factor);
      e2now = integer_threshold(t, Q.stage_step, Q.stage2_dims + 1);
      if (per_lane) ensure_thresholds(ix, p, best, s);
    }
  }
}

template <class Kernel>
void scan_leaf_masked(const ExactIndex& ix, int c, const Query& q, const Penalty& p, Scratch& s, Match& best) {
  const QuantisedBlocks& Q = ix.blocks;
  ++s.visits;
  const int mpad = Q.leaf_stride;
  const float dm0 = s.centroid_dist[c], dm1 = s.centroid_dist[mpad + c],
              dm2 = s.centroid_dist[2 * static_cast<std::size_t>(mpad) + c];
  const bool per_lane = s.prune && p.counts;
  const int K = per_lane ? ensure_thresholds(ix, p, best, s) : 1;
  const float t1 = s.prune ? threshold_f(s.slack * best.penalised, s.min_factor) : kInf;
  const MaskedSteps steps{static_cast<float>(std::sqrt(Q.head_dims + 1.0)), static_cast<float>(std::sqrt(Q.stage2_dims + 1.0)),
                          static_cast<float>(Q.stage_step), static_cast<float>(Q.group_step * (1 + 1e-5)), 1.f + 1e-5f};
  s.masked_survivors.clear();
  const QuantisedBlocks::Leaf& cl = Q.leaves[c];
  for (std::int32_t b = cl.first_block; b < cl.first_block + cl.num_blocks; ++b) {
    const std::size_t lb0 = static_cast<std::size_t>(b) * kLanes;
    Lanes tl;
    std::int32_t level[kLanes] = {};
    if (per_lane) {
      Kernel::lane_levels(ix, b, p, s, K, level);
      alignas(64) float th[kLanes];
      for (int l = 0; l < kLanes; ++l) th[l] = Q.candidate[lb0 + l] < 0 ? -kInf : s.level_threshold[level[l]];
      tl = load(th);
    } else {
      tl = Lanes{} + t1;
    }
    if (s.prune) {
      const Lanes md = load(&Q.centroid_dist[lb0]);
      const Lanes e0 = positive(dm0 - md), e1 = positive(dm1 - md), e2 = positive(dm2 - md);
      const Lanes lb = vmin(e0 * e0, vmin(e1 * e1, e2 * e2));
      if (!(hmin(lb - tl) <= 0.f)) continue;
    }
    Kernel::masked_stages(ix, b, s, tl, level, steps);
  }
  s.lanes_measured += s.masked_survivors.size();
  // The survivors' |x_r - a| from their integer rows (all coordinates), less dev_r: a lower
  // bound of the masked distance for the reference's evaluation.
  const std::vector<double>* tab = per_lane ? p.factor_sq : nullptr;
  for (Scratch::MaskedSurvivor& m : s.masked_survivors) {
    double root[3];
    Kernel::row_bounds(ix, m.lane, s, root, nullptr);
    for (int r = 0; r < 3; ++r) {
      const double x = std::max(0.0, root[r] - s.delta[r]);
      m.d[r] = static_cast<float>(std::max(0.0, x * x - static_cast<double>(m.dev[r]) * (1 + 1e-6)) * (1.0 - 1e-6));
    }
    m.key = order_key(std::min({m.d[0], m.d[1], m.d[2]}), tab, m.level);
  }
  // An exact search evaluates them in increasing lower bound of their penalised distance (in
  // the first leaf, with no best yet, all of them are sorted; later the smallest is taken
  // first): the nearest ones, measured first, rule out most of the others. Only speed depends
  // on this order (see scan_leaf).
  if (s.ordered() && s.masked_survivors.size() > 1) {
    const auto less = [](const Scratch::MaskedSurvivor& a, const Scratch::MaskedSurvivor& b) {
      return a.key < b.key || (a.key == b.key && a.lane < b.lane);
    };
    if (t1 < kInf)
      std::iter_swap(s.masked_survivors.begin(), std::min_element(s.masked_survivors.begin(), s.masked_survivors.end(), less));
    else
      std::sort(s.masked_survivors.begin(), s.masked_survivors.end(), less);
  }
  float t = t1;
  for (const Scratch::MaskedSurvivor& m : s.masked_survivors) {
    if (!(std::min({m.d[0], m.d[1], m.d[2]}) <= t)) continue;
    const double before = best.penalised;
    evaluate(ix, m.lane, m.d, q, p, s, best);
    if (s.prune && best.penalised != before) t = threshold_f(s.slack * best.penalised, s.min_factor);
  }
}

}  // namespace surftex::exact
