// What one exact-search query shares between the traversal (search_exact_traversal.cpp) and
// the leaf scans (search_exact_scan.h): the index, the pruning margins and thresholds, the
// per-thread working memory, and the reference's evaluation of a member. Internal to the
// exact search (search_exact.h explains the method).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include "surftex/synth/search.h"
#include "surftex/synth/search_exact_basis.h"
#include "surftex/synth/search_exact_blocks.h"
#include "surftex/synth/search_exact_lanes.h"
#include "surftex/synth/search_exact_tree.h"

namespace surftex::exact {

/// The built index: basis, tree and blocks over the candidates (which it does not own).
struct ExactIndex {
  const CandidateSet* candidates = nullptr;
  PrincipalBasis basis;
  KdTree tree;
  QuantisedBlocks blocks;
};

// Safety margins of every pruning test (see search_exact.h): a bound b prunes a candidate of
// factor f only if sqrt(b) > sqrt(best / (f (1 - kRel))) + kAbs.
constexpr double kRel = 1e-4;
constexpr double kAbs = 1e-4;
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr double kInfD = std::numeric_limits<double>::infinity();

/// A candidate's row in the threshold tables: count - c_min clamped to [0, K - 1] (a count
/// below c_min, read from a stale copy, gets the smallest factor: conservative).
inline std::uint32_t count_level(std::uint32_t count, std::uint32_t c_min, int K) {
  return std::min<std::uint32_t>(count > c_min ? count - c_min : 0, static_cast<std::uint32_t>(K - 1));
}

/// The largest raw bound that can still hold a candidate of factor f beating or tying `best`.
inline double threshold(double best, double f) {
  if (!(best < kInfD)) return kInfD;
  const double s = std::sqrt(best / (f * (1.0 - kRel))) + kAbs;
  return s * s;
}

/// Same, as a float no smaller than the double.
inline float threshold_f(double best, double f) {
  const double t = threshold(best, f);
  if (!(t < 3e38)) return kInf;
  const float x = static_cast<float>(t);
  return static_cast<double>(x) >= t ? x : std::nextafter(x, kInf);
}

/// The integer threshold of float threshold t (the leaf scans' stages): a stage ruled out by
/// it has sqrt(E) > sqrt(t) / step + sqrt(n), n the number of its quantised coordinates.
inline std::uint32_t integer_threshold(float t, double step, int n) {
  if (!(t < kInf)) return std::numeric_limits<std::uint32_t>::max();
  const double x = std::sqrt(std::max(0.0, static_cast<double>(t))) / step + std::sqrt(static_cast<double>(n));
  const double e = x * x * (1.0 + 1e-9) + 1.0;
  return e >= 4294967295.0 ? std::numeric_limits<std::uint32_t>::max() : static_cast<std::uint32_t>(e);
}

/// The leaf scans' order key of a survivor: its lower bound times its count level's factor
/// (`table`, the penalty's factors when the scan has per-lane levels, else none: factor 1).
inline double order_key(double bound, const std::vector<double>* table, std::int32_t level) {
  return table ? bound * (*table)[static_cast<std::size_t>(level)] : bound;
}

/// The reference's order: lower penalised distance, then lower candidate index; a candidate
/// is taken only with a finite penalised distance (BruteForceSearch starts from infinity).
inline void consider(Match& best, std::int64_t c, double pd, float d, int r) {
  if (pd < best.penalised || (pd == best.penalised && pd < kInfD && c < best.candidate)) {
    best.candidate = c;
    best.penalised = pd;
    best.raw = d;
    best.rotation = r;
  }
}

/// Per-thread working memory of one query.
struct Scratch {
  std::vector<double> work;   // 3 x dim: the rotations less the mean, then 3 x padded: projected
  std::vector<float> coords;  // 3 x row stride: the rotations in the principal basis (zero padded)
  std::vector<float> head;    // 3 x head stride: their first head_dims coordinates (zero padded)
  float head_trailing[3] = {0, 0, 0};  // their norms beyond head_dims
  double norm[3] = {0, 0, 0};          // |x_r - mean| of the rows (prepare_rows)
  // The rotations' stage coordinates: stage1_pairs / stage2_pairs[r * pairs + k] coordinates
  // 2 k and 2 k + 1 of stage 1 / the rest of stage 2 times -2 as two 16-bit halves; their sums
  // of squares, their norms beyond head_dims / stage2_dims.
  std::vector<std::int32_t> stage1_pairs, stage2_pairs;
  std::uint32_t stage1_sq[3] = {0, 0, 0}, stage2_sq[3] = {0, 0, 0};
  std::int32_t stage1_trailing[3] = {0, 0, 0}, stage2_trailing[3] = {0, 0, 0};
  // The completion's rows (row_pairs pairs of -2 x per rotation), their sums of squares and
  // rounding errors (row_bounds), in steps, after and before clamping.
  std::vector<std::int32_t> row_query;
  std::uint32_t row_sq[3] = {0, 0, 0};
  double row_err[3] = {0, 0, 0};
  double row_err_up[3] = {0, 0, 0};

  struct Survivor {
    std::uint32_t e2;     // its stage-2 bound (min over the rotations, integer steps squared)
    std::int32_t level;   // its count level in that stage (the thresholds' index)
    std::size_t lane;
  };
  std::vector<Survivor> survivors;  // lanes left after stage 2
  // Deferred evaluation (defer, finish_deferred): the lanes that may improve the best, with
  // their bounds, measured at the end of the descent.
  bool defer = false;
  // Whether the answer is the minimum over the candidates left whatever the order in which
  // they are measured (the exact search: no slack, no leaf limit); the leaf scans then measure
  // the nearest survivors first.
  bool free_order = false;
  struct Contender {
    double key;  // lower bound of its penalised distance
    std::size_t lane;
    float dist[3];
  };
  std::vector<Contender> contenders;
  // Masked queries: missing_groups[r * group_pairs + k] the groups 2 k, 2 k + 1 missing from
  // rotation r's filled row (1 in their 16-bit half); delta[r] the rows' rounding allowance;
  // the lanes left after stage 2 with their groups' deviations per rotation.
  std::vector<std::int32_t> missing_groups;
  float delta[3] = {0, 0, 0};
  struct MaskedSurvivor {
    std::size_t lane;
    float dev[3];
    std::int32_t level;  // its count level (0 without counts)
    float d[3];          // the completion's lower bounds of the masked distance per rotation
    double key;          // min over the rotations of d times the level's factor
  };
  std::vector<MaskedSurvivor> masked_survivors;
  struct Entry {
    float all;    // bound of every candidate below the node
    float low;    // bound of those with the tracked minimum count (tracked descents only)
    std::int32_t node;
    float key;    // the smaller of the two: nearer child first
  };
  std::vector<Entry> dfs;
  std::vector<std::pair<float, std::int32_t>> heap, leaf_order;
  std::vector<float> leaf_bound, centroid_dist;  // masked: leaf bounds, distances to the centroids (3 x leaves)
  static constexpr std::size_t kLevels = 8;
  float level_threshold[kLevels] = {};  // threshold by count_level, for best penalised distance threshold_best
  // The same for the integer stages, padded to 16 with the last entry (a vector to permute).
  alignas(64) std::uint32_t stage1_threshold[16] = {}, stage2_threshold[16] = {};
  double threshold_best = std::numeric_limits<double>::quiet_NaN();
  const std::vector<double>* threshold_table = nullptr;
  double slack = 1;       // bounds are compared with slack * best (1: exact)
  double min_factor = 1;  // smallest factor any candidate can have
  bool prune = true;      // false when the penalty table or the weights do not allow pruning
  // Whether the leaf scans take their survivors nearest first (free_order, and thresholds to
  // rule the others out with).
  bool ordered() const { return free_order && prune; }
  // The tracked lane-ordered copy of the counts in a tracked descent (CountTracker), else
  // nullptr: the levels are read from the penalty's counts.
  const std::uint32_t* lane_count = nullptr;
  std::uint64_t evaluations = 0, visits = 0, lanes_measured = 0;
};

/// Refreshes s.level_threshold (threshold by count_level) for `best` when it changed:
/// threshold(best, factor of the level); the last entry stands for every larger difference
/// with the smallest of the remaining factors (no larger than a candidate's own, so the
/// threshold is no smaller: conservative); returns its size.
inline int ensure_thresholds(const ExactIndex& ix, const Penalty& p, const Match& best, Scratch& s) {
  const std::vector<double>& table = *p.factor_sq;
  const int K = static_cast<int>(std::min<std::size_t>(table.size(), Scratch::kLevels));
  if (s.threshold_best == best.penalised && s.threshold_table == &table) return K;
  for (int d = 0; d < K; ++d) {
    double f = table[d];
    if (d == K - 1)
      for (std::size_t e = d; e < table.size(); ++e) f = std::min(f, table[e]);
    s.level_threshold[d] = threshold_f(s.slack * best.penalised, f);
  }
  const QuantisedBlocks& Q = ix.blocks;
  for (int d = 0; d < kLanes; ++d) {
    s.stage1_threshold[d] = d < K ? integer_threshold(s.level_threshold[d], Q.stage_step, Q.head_dims + 1) : s.stage1_threshold[K - 1];
    s.stage2_threshold[d] = d < K ? integer_threshold(s.level_threshold[d], Q.stage_step, Q.stage2_dims + 1) : s.stage2_threshold[K - 1];
  }
  s.threshold_best = best.penalised;
  s.threshold_table = &table;
  return K;
}

/// The threshold of candidate a (factor f): from the table by its count (no smaller than its
/// own: see ensure_thresholds), without counts the one of factor 1; infinite without pruning.
inline float lane_threshold(const ExactIndex& ix, std::int64_t a, double f, const Penalty& p, Scratch& s, const Match& best) {
  if (!s.prune) return kInf;
  if (p.counts) {
    const int K = ensure_thresholds(ix, p, best, s);
    return s.level_threshold[count_level(p.counts[a], p.c_min, K)];
  }
  return threshold_f(s.slack * best.penalised, f);
}

/// The reference's own measurement of candidate a (factor f, threshold t: lane_threshold),
/// `dist[r]` a lower bound of its raw distance at rotation r. Only the rotations whose bound
/// is within the threshold are measured: a rotation beyond it cannot win, and cannot tie with
/// one within it, so the reference's choice (the lowest distance, the lowest rotation on ties)
/// is unchanged whenever the candidate can win; when none is within, the candidate cannot win.
inline void measure_lane(const ExactIndex& ix, std::int64_t a, double f, float t, const float dist[3], const Query& q,
                         Scratch& s, Match& best) {
  const float* row = ix.candidates->feature(static_cast<std::size_t>(a));
  float dd = kInf;
  int r = -1;
  for (int rr = 0; rr < 3; ++rr) {
    if (!(dist[rr] <= t)) continue;
    const float x = raw_distance(q, rr, row);
    if (r < 0 || x < dd) {
      dd = x;
      r = rr;
    }
  }
  if (r < 0) return;
  ++s.evaluations;
  consider(best, a, static_cast<double>(dd) * f, dd, r);
}

/// The reference's evaluation of lane `lane` when `dist`, a lower bound of its distance (a few
/// integer steps below it), times its factor can still win or tie (measure_lane).
inline void evaluate(const ExactIndex& ix, std::size_t lane, const float dist[3], const Query& q, const Penalty& p,
                     Scratch& s, Match& best) {
  const std::int64_t a = ix.blocks.candidate[lane];
  if (a < 0) return;
  const double f = p.factor(static_cast<std::size_t>(a));
  measure_lane(ix, a, f, lane_threshold(ix, a, f, p, s, best), dist, q, s, best);
}

/// Deferred evaluation (unmasked exact queries). Lane `lane` has a rotation whose lower bound
/// dist[r] is within the threshold; evaluate measures it with the reference's function, whose
/// cost is mostly the cache miss on its feature row. When its upper bound f (|U - V_r| step +
/// errors + delta)^2 (1 + 1e-4) (`upper`, row_bounds; delta and the factor cover the float
/// rounding of the coordinates and of raw_distance, as in the masked bounds) is below the best
/// so far, it is sure to improve the best: measured at once, which keeps the thresholds tight.
/// Otherwise it may not (at the 200k planar target's finest level 7 of the 16 evaluations per
/// query did not): kept as a contender for finish_deferred, which measures the contenders once
/// the best is final. Leaving the best where it is only leaves the thresholds higher than they
/// could be, never too low, so no candidate that can win or tie is ruled out meanwhile.
inline void defer(const ExactIndex& ix, std::size_t lane, const float dist[3], const double upper[3], const Query& q,
                  const Penalty& p, Scratch& s, Match& best) {
  const std::int64_t a = ix.blocks.candidate[lane];
  if (a < 0) return;
  const double f = p.factor(static_cast<std::size_t>(a));
  const float t = lane_threshold(ix, a, f, p, s, best);
  float low = kInf;
  double up = kInfD;
  for (int r = 0; r < 3; ++r) {
    if (!(dist[r] <= t)) continue;
    low = std::min(low, dist[r]);
    const double u = upper[r] + 1e-4 * (ix.blocks.max_radius + s.norm[r]) + 1e-4;
    up = std::min(up, u * u);
  }
  if (!(low <= t)) return;
  // An infinite factor (no replacement) gives no bound.
  const double pu = f == kInfD ? kInfD : up * f * (1 + 1e-4);
  if (pu < best.penalised)
    measure_lane(ix, a, f, t, dist, q, s, best);
  else
    s.contenders.push_back({static_cast<double>(low) * f, lane, {dist[0], dist[1], dist[2]}});
}

/// Lower bound of every candidate in a box (KdTree::boxes layout) with the given trailing-norm
/// range: min over rotations of the squared distance of the query's first coordinates to the
/// box plus the gap of the trailing norms.
inline float box_bound(const float* b, int head_stride, float trailing_lo, float trailing_hi, const Scratch& s) {
  const int hs = head_stride;
  float best = kInf;
  for (int r = 0; r < 3; ++r) {
    const float* y = &s.head[static_cast<std::size_t>(r) * hs];
    Lanes acc = {};
    for (int k = 0; k < hs; k += kLanes) {
      const Lanes yk = load(y + k);
      const Lanes e = positive(vmax(load(b + k) - yk, yk - load(b + hs + k)));
      acc += e * e;
    }
    const float g = std::max(0.f, std::max(trailing_lo - s.head_trailing[r], s.head_trailing[r] - trailing_hi));
    best = std::min(best, hsum(acc) + g * g);
  }
  return best;
}

/// box_bound of tree node n.
inline float node_bound(const KdTree& T, std::int32_t n, const Scratch& s) {
  const KdTree::Node& nd = T.nodes[static_cast<std::size_t>(n)];
  return box_bound(T.box(static_cast<std::size_t>(n)), T.head_stride, nd.trailing_lo, nd.trailing_hi, s);
}

}  // namespace surftex::exact
