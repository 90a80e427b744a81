// The portable leaf scan (search_exact_scan.h): the integer stages one lane at a time, in
// plain C++, compiled on every target; exact-vs-brute tested on every machine
// (tests/test_search.cpp runs every test once per compiled scan).
#include <algorithm>
#include <cmath>
#include <limits>

#include "surftex/synth/search_exact_scan_impl.h"

namespace surftex::exact {

namespace {

struct Portable {
  // Lane l of block b at rotation r: the stage-1 sum with its gap (e1) and the stage-2 sum
  // with its gap (e2), in wrapping 32-bit arithmetic.
  static void lane_stages(const QuantisedBlocks& Q, std::int32_t b, int l, const Scratch& s, int r, std::uint32_t& e1,
                          std::uint32_t& e2) {
    const int ph = Q.head_pairs, pm = Q.mid_pairs;
    const std::int32_t* s1 = &Q.stage1[static_cast<std::size_t>(b) * (ph + 2) * kLanes + l];
    const std::int32_t* s2 = &Q.stage2[static_cast<std::size_t>(b) * (pm + 2) * kLanes + l];
    std::uint32_t e = static_cast<std::uint32_t>(s1[ph * kLanes]) + s.stage1_sq[r];
    for (int k = 0; k < ph; ++k)
      for (int i = 0; i < 2; ++i) e += static_cast<std::uint32_t>(half(s1[k * kLanes], i) * half(s.stage1_pairs[r * ph + k], i));
    const std::int32_t g1 = s1[(ph + 1) * kLanes] - s.stage1_trailing[r];
    e1 = e + static_cast<std::uint32_t>(g1 * g1);
    e += static_cast<std::uint32_t>(s2[pm * kLanes]) + s.stage2_sq[r];
    for (int k = 0; k < pm; ++k)
      for (int i = 0; i < 2; ++i) e += static_cast<std::uint32_t>(half(s2[k * kLanes], i) * half(s.stage2_pairs[r * pm + k], i));
    const std::int32_t g2 = s2[(pm + 1) * kLanes] - s.stage2_trailing[r];
    e2 = e + static_cast<std::uint32_t>(g2 * g2);
  }

  static void stage_blocks(const ExactIndex& ix, const QuantisedBlocks::Leaf& cl, const Penalty& p, Scratch& s,
                           bool per_lane, int K, std::uint32_t e1all, std::uint32_t e2all) {
    const QuantisedBlocks& Q = ix.blocks;
    for (std::int32_t b = cl.first_block; b < cl.first_block + cl.num_blocks; ++b)
      for (int l = 0; l < kLanes; ++l) {
        const std::size_t lane = static_cast<std::size_t>(b) * kLanes + l;
        const std::int32_t a = Q.candidate[lane];
        if (a < 0) continue;
        std::uint32_t thr1 = e1all, thr2 = e2all, d = 0;
        if (per_lane) {
          d = count_level(s.lane_count ? s.lane_count[lane] : p.counts[a], p.c_min, K);
          thr1 = s.stage1_threshold[d];
          thr2 = s.stage2_threshold[d];
        }
        std::uint32_t m1 = std::numeric_limits<std::uint32_t>::max(), m2 = m1;
        for (int r = 0; r < 3; ++r) {
          std::uint32_t e1, e2;
          lane_stages(Q, b, l, s, r, e1, e2);
          m1 = std::min(m1, e1);
          m2 = std::min(m2, e2);
        }
        if (m1 <= thr1 && m2 <= thr2) s.survivors.push_back({m2, static_cast<std::int32_t>(d), lane});
      }
  }

  static void lane_levels(const ExactIndex& ix, std::int32_t b, const Penalty& p, const Scratch& s, int K,
                          std::int32_t* level) {
    const std::int32_t* id = &ix.blocks.candidate[static_cast<std::size_t>(b) * kLanes];
    const std::uint32_t* copy = s.lane_count ? s.lane_count + static_cast<std::size_t>(b) * kLanes : nullptr;
    for (int l = 0; l < kLanes; ++l)
      level[l] = id[l] < 0 ? 0 : static_cast<std::int32_t>(count_level(copy ? copy[l] : p.counts[id[l]], p.c_min, K));
  }

  static void masked_stages(const ExactIndex& ix, std::int32_t b, Scratch& s, const Lanes& tl, const std::int32_t* level,
                            const MaskedSteps& st) {
    const QuantisedBlocks& Q = ix.blocks;
    const int gp = Q.group_pairs;
    const std::size_t lb0 = static_cast<std::size_t>(b) * kLanes;
    const std::int32_t* gd = &Q.group_dev[static_cast<std::size_t>(b) * gp * kLanes];
    for (int l = 0; l < kLanes; ++l) {
      const std::size_t lane = lb0 + static_cast<std::size_t>(l);
      if (Q.candidate[lane] < 0) continue;
      bool in1 = false, in2 = false;
      float dev[3];
      for (int r = 0; r < 3; ++r) {
        std::uint32_t di = 0;
        for (int k = 0; k < gp; ++k)
          for (int i = 0; i < 2; ++i)
            di += static_cast<std::uint32_t>(half(gd[static_cast<std::size_t>(k) * kLanes + l], i) *
                                             half(s.missing_groups[static_cast<std::size_t>(r) * gp + k], i));
        dev[r] = static_cast<float>(di) * st.group_step;
        const float rhs = std::sqrt((tl[l] + dev[r]) * st.up);
        std::uint32_t m1, m2;
        lane_stages(Q, b, l, s, r, m1, m2);
        in1 = in1 || st.step * (std::sqrt(static_cast<float>(m1)) - st.root1) - s.delta[r] <= rhs;
        in2 = in2 || st.step * (std::sqrt(static_cast<float>(m2)) - st.root2) - s.delta[r] <= rhs;
      }
      if (in1 && in2) s.masked_survivors.push_back({lane, {dev[0], dev[1], dev[2]}, level[l], {}, 0});
    }
  }

  static void row_bounds(const ExactIndex& ix, std::size_t lane, const Scratch& s, double out[3], double* upper) {
    const QuantisedBlocks& Q = ix.blocks;
    const int rp = Q.row_pairs;
    const std::int32_t* row = &Q.rows[lane * rp];
    std::uint32_t e[3];
    for (int r = 0; r < 3; ++r) {
      e[r] = Q.row_norms[lane].sq + s.row_sq[r];
      for (int k = 0; k < rp; ++k)
        for (int i = 0; i < 2; ++i)
          e[r] += static_cast<std::uint32_t>(half(row[k], i) * half(s.row_query[static_cast<std::size_t>(r) * rp + k], i));
    }
    const double err = Q.row_norms[lane].err;
    for (int r = 0; r < 3; ++r) {
      const double root = std::sqrt(static_cast<double>(e[r]));
      out[r] = Q.row_step * std::max(0.0, root - err - s.row_err[r]);
      // |u - v_r| / step <= |U - V_r| + |u / step - U| + |v_r / step - V_r|.
      if (upper) upper[r] = Q.row_step * (root + err + s.row_err_up[r]) * (1 + 1e-9);
    }
  }
};

void portable_child_bounds(const ExactIndex& ix, const CountTracker* tracker, const std::int32_t c[2], const Scratch& s,
                           float all[2], float low[2]) {
  const int hs = ix.tree.head_stride;
  for (int i = 0; i < 2; ++i) {
    const std::size_t n = static_cast<std::size_t>(c[i]);
    all[i] = node_bound(ix.tree, c[i], s);
    low[i] = tracker ? box_bound(tracker->low_box(n), hs, tracker->low_trailing_lo(n), tracker->low_trailing_hi(n), s) : kInf;
  }
}

}  // namespace

const LeafScan kPortableScan{"portable", portable_child_bounds, scan_leaf<Portable>, scan_leaf_masked<Portable>};

}  // namespace surftex::exact
