// The leaf scan of the exact search (search_exact.h): one signature, two implementations,
// search_exact_scan_avx512.cpp (compiled where the target has AVX-512BW) and
// search_exact_scan_portable.cpp (plain C++, compiled everywhere). Both give the same bounds
// up to float rounding within the margins, so the same matches: the reference's. Which one a
// search uses is ExactSearchOptions::scan (the fastest compiled one by default).
//
// Unmasked query, one leaf, in integers first. Stage 1 bounds each member with its first
// head_dims coordinates plus the gap of the norms beyond (n1 = head_dims + 1 numbers), stage 2
// with stage2_dims plus the gap of the norms beyond those (n2 = stage2_dims + 1): for each,
// member u and query v (the float coordinates) are clamped to [-kQuant, kQuant] steps (a
// projection onto a box, which brings no two points further apart) and rounded to integers U,
// V, so |U - V| <= |u - v| / step + sqrt(n) and E = |U - V|^2, computed exactly as |U|^2 +
// |V|^2 - 2 U.V in wrapping 32-bit arithmetic (E < 2^32: n2 (2 kQuant)^2 < 2^32 for
// stage2_dims <= 63), rules the member out at float threshold t when sqrt(E) > sqrt(t) / step
// + sqrt(n) (integer_threshold). The members left are completed from their integer rows (all
// coordinates, row_bounds: the measured rounding errors instead of the worst case) and
// evaluated with the reference's function if they can still win.
//
// The completion (row_bounds): per rotation r a lower bound of the distance |u - v_r| of a
// member's coordinates u and the query row v_r. Their rows in steps of row_step, U = round(u /
// row_step) (u lies inside the box of +-row_limit steps) and V_r = round(c(v_r / row_step)), c
// the clamp to that box (a projection onto a convex set holding u / row_step, so it brings v_r
// no further from it), give by the triangle inequality
//     |u - v_r| / step >= |u / step - c(v_r / step)| >= |U - V_r| - |u / step - U| - |c(v_r / step) - V_r|,
// the two rounding errors measured (the member's when the index is built, rounded up; the
// query's in prepare_rows), not their worst case sqrt(D) / 2 each: about sqrt(D / 12) each.
// |U - V_r|^2 = |U|^2 + |V_r|^2 - 2 U.V_r is summed exactly in integers (wrapping; below
// 2^32). It gives step (|U - V_r| - errors)_+ per rotation, and the upper bounds step (|U -
// V_r| + errors), the query's error taken before clamping (defer).
//
// Masked query, one leaf. Rotation r's filled row x_r holds the query where a whole group of
// three features (a face's colour) has weight 1 and the mean elsewhere (the missing groups
// M_r), so that for every member a
//     |q_r - a|_w^2 >= sum over the groups not in M_r of |q_r - a|^2 = |x_r - a|^2 - dev_r(a),
// dev_r(a) = sum over the groups g in M_r of |a_g - mean_g|^2 (weights in [0, 1], at least
// the kept ones 1), an identity for the second step. |x_r - a| is bounded below like an
// unmasked query's (stage 1, stage 2, the completion, from the same integer records) and
// dev_r from above (group_dev, rounded up); delta_r takes the float rounding of the
// coordinates (relative 2^-24 of |x_r - mean| + |a - mean|) with a factor of a thousand to
// spare. A lane is ruled out when for every rotation its bound exceeds sqrt(its threshold +
// dev_r). Before, the triangle-inequality bound min_r (|q_r - mu|_w - |a - mu|)_+^2 rules out
// whole blocks.
#pragma once

#include <cstdint>

#include "surftex/synth/search_exact_counts.h"
#include "surftex/synth/search_exact_query.h"

namespace surftex::exact {

struct LeafScan {
  const char* name;
  /// The traversal's bounds of the children c[0], c[1] of a node: box_bound of their boxes
  /// (all) and, with `tracker`, of their low boxes (low; else +inf).
  void (*child_bounds)(const ExactIndex& ix, const CountTracker* tracker, const std::int32_t c[2], const Scratch& s,
                       float all[2], float low[2]);
  /// Unmasked query: bounds the members of leaf `leaf` and evaluates (or defers, s.defer)
  /// those that can still win, updating `best`.
  void (*scan)(const ExactIndex& ix, int leaf, const Query& q, const Penalty& p, Scratch& s, Match& best);
  /// Masked query (wild cards): the same with the masked bounds.
  void (*scan_masked)(const ExactIndex& ix, int leaf, const Query& q, const Penalty& p, Scratch& s, Match& best);
};

/// Plain C++, compiled on every target.
extern const LeafScan kPortableScan;
/// AVX-512BW intrinsics; nullptr where the compiler does not target AVX-512BW.
extern const LeafScan* const kAvx512Scan;

}  // namespace surftex::exact
