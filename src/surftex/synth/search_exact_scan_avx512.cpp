// The AVX-512 leaf scan (search_exact_scan.h): the integer stages 16 lanes at a time (16-bit
// pairs multiplied and summed into 32-bit lanes). Compiled where the target has AVX-512BW
// (-march=native on such a machine); elsewhere kAvx512Scan is nullptr.
#include "surftex/synth/search_exact_scan_impl.h"

#if defined(__AVX512BW__)

#include <immintrin.h>

namespace surftex::exact {

namespace {

// (maskz forms with every lane: GCC 12 warns about the undefined source of the plain ones.)
constexpr __mmask16 kAll = static_cast<__mmask16>(0xFFFF);

// acc + a.lo * b.lo + a.hi * b.hi per 32-bit lane (signed 16-bit halves, wrapping sums).
inline __m512i dot_pairs(__m512i acc, __m512i a, __m512i b) {
#if defined(__AVX512VNNI__)
  return _mm512_dpwssd_epi32(acc, a, b);
#else
  return _mm512_add_epi32(acc, _mm512_madd_epi16(a, b));
#endif
}

// Per lane, for each rotation r: init[r] + sum over the n pairs k of block[k] . query[r * n + k]
// (two chains per rotation: half as many dependent additions).
inline void dot_block(const std::int32_t* block, int n, const std::int32_t* query, const __m512i init[3],
                      __m512i out[3]) {
  __m512i a[3] = {init[0], init[1], init[2]}, b[3] = {_mm512_setzero_si512(), _mm512_setzero_si512(),
                                                      _mm512_setzero_si512()};
  int k = 0;
  for (; k + 1 < n; k += 2) {
    const __m512i u = _mm512_loadu_si512(block + static_cast<std::size_t>(k) * kLanes);
    const __m512i v = _mm512_loadu_si512(block + static_cast<std::size_t>(k + 1) * kLanes);
    for (int r = 0; r < 3; ++r) {
      a[r] = dot_pairs(a[r], u, _mm512_set1_epi32(query[r * n + k]));
      b[r] = dot_pairs(b[r], v, _mm512_set1_epi32(query[r * n + k + 1]));
    }
  }
  if (k < n) {
    const __m512i u = _mm512_loadu_si512(block + static_cast<std::size_t>(k) * kLanes);
    for (int r = 0; r < 3; ++r) a[r] = dot_pairs(a[r], u, _mm512_set1_epi32(query[r * n + k]));
  }
  for (int r = 0; r < 3; ++r) out[r] = _mm512_add_epi32(a[r], b[r]);
}

// The sum of the 16 lanes (wrapping).
inline std::uint32_t sum_lanes(__m512i a) {
  // (maskz extracts for both halves: GCC 12 warns about the cast, which it implements as one.)
  const __m256i h = _mm256_add_epi32(_mm512_maskz_extracti64x4_epi64(0xFF, a, 0), _mm512_maskz_extracti64x4_epi64(0xFF, a, 1));
  __m128i q = _mm_add_epi32(_mm256_castsi256_si128(h), _mm256_extracti128_si256(h, 1));
  q = _mm_add_epi32(q, _mm_shuffle_epi32(q, 0x4E));
  q = _mm_add_epi32(q, _mm_shuffle_epi32(q, 0xB1));
  return static_cast<std::uint32_t>(_mm_cvtsi128_si32(q));
}

// count_level of 16 lanes: the counts from `copy` (the tracked lane-ordered copy) when given,
// else gathered from `counts` by the candidate ids; lanes outside `valid` get 0.
inline __m512i count_levels(const std::uint32_t* copy, const std::int32_t* ids, const std::uint32_t* counts,
                            __mmask16 valid, std::uint32_t c_min, int K) {
  const __m512i cnt = copy ? _mm512_loadu_si512(copy)
                           : _mm512_mask_i32gather_epi32(_mm512_setzero_si512(), valid, _mm512_loadu_si512(ids), counts, 4);
  const __m512i diff = _mm512_maskz_max_epi32(kAll, _mm512_sub_epi32(cnt, _mm512_set1_epi32(static_cast<int>(c_min))),
                                              _mm512_setzero_si512());
  return _mm512_maskz_min_epu32(kAll, diff, _mm512_set1_epi32(K - 1));
}

// Per lane and rotation r: e[r] + (norm - q[r])^2, the sum with the gap of the trailing norms.
inline void with_gaps(const __m512i e[3], __m512i norm, const std::int32_t q[3], __m512i out[3]) {
  for (int r = 0; r < 3; ++r) {
    const __m512i g = _mm512_sub_epi32(norm, _mm512_set1_epi32(q[r]));
    out[r] = _mm512_add_epi32(e[r], _mm512_mullo_epi32(g, g));
  }
}

// Per lane min over r of e[r] + (norm - q[r])^2 (unsigned).
inline __m512i min_with_gap(const __m512i e[3], __m512i norm, const std::int32_t q[3]) {
  __m512i g[3];
  with_gaps(e, norm, q, g);
  return _mm512_maskz_min_epu32(kAll, g[0], _mm512_maskz_min_epu32(kAll, g[1], g[2]));
}

struct Avx512 {
  static void stage_blocks(const ExactIndex& ix, const QuantisedBlocks::Leaf& cl, const Penalty& p, Scratch& s,
                           bool per_lane, int K, std::uint32_t e1all, std::uint32_t e2all) {
    const QuantisedBlocks& Q = ix.blocks;
    const int ph = Q.head_pairs, pm = Q.mid_pairs, rp = Q.row_pairs;
    const __m512i e1thr = per_lane ? _mm512_load_si512(s.stage1_threshold) : _mm512_set1_epi32(static_cast<int>(e1all));
    const __m512i e2thr = per_lane ? _mm512_load_si512(s.stage2_threshold) : _mm512_set1_epi32(static_cast<int>(e2all));
    __m512i init_h[3], init_m[3];
    for (int r = 0; r < 3; ++r) {
      init_h[r] = _mm512_set1_epi32(static_cast<int>(s.stage1_sq[r]));
      init_m[r] = _mm512_set1_epi32(static_cast<int>(s.stage2_sq[r]));
    }
    for (std::int32_t b = cl.first_block; b < cl.first_block + cl.num_blocks; ++b) {
      const std::size_t lb0 = static_cast<std::size_t>(b) * kLanes;
      const __mmask16 valid = Q.valid[b];
      // Stage 1: E_head[r] = |U|^2 + |V_r|^2 - 2 U.V_r over the first coordinates, then the gap.
      const std::int32_t* rec = &Q.stage1[static_cast<std::size_t>(b) * (ph + 2) * kLanes];
      const __m512i hh = _mm512_loadu_si512(rec + ph * kLanes);
      __m512i ih[3], eh[3];
      for (int r = 0; r < 3; ++r) ih[r] = _mm512_add_epi32(init_h[r], hh);
      dot_block(rec, ph, s.stage1_pairs.data(), ih, eh);
      const __m512i m1 = min_with_gap(eh, _mm512_loadu_si512(rec + (ph + 1) * kLanes), s.stage1_trailing);
      __mmask16 keep = _mm512_mask_cmple_epu32_mask(valid, m1, _mm512_set1_epi32(static_cast<int>(e1all)));
      if (!keep) continue;
      // Each lane's own threshold: its factor from its count (the penalty rules out most of
      // the candidates a pass has already used).
      __m512i level = _mm512_setzero_si512();
      if (per_lane) {
        // Tracked descents read the counts from their lane-ordered copy (one load instead of a
        // gather); a copy older than the current counts holds lower ones, so count - c_min (at
        // least 0) is no larger, the factor no larger (the table is sorted when tracked) and the
        // threshold no smaller: conservative.
        level = count_levels(s.lane_count ? s.lane_count + lb0 : nullptr, &Q.candidate[lb0], p.counts, valid, p.c_min, K);
        keep = _mm512_mask_cmple_epu32_mask(keep, m1, _mm512_maskz_permutexvar_epi32(kAll, level, e1thr));
        if (!keep) continue;
      }
      // Stage 2: the next coordinates on top of E_head, then the gap beyond them.
      const std::int32_t* rec2 = &Q.stage2[static_cast<std::size_t>(b) * (pm + 2) * kLanes];
      const __m512i mm = _mm512_loadu_si512(rec2 + pm * kLanes);
      __m512i im[3], e2[3];
      for (int r = 0; r < 3; ++r) im[r] = _mm512_add_epi32(_mm512_add_epi32(eh[r], init_m[r]), mm);
      dot_block(rec2, pm, s.stage2_pairs.data(), im, e2);
      const __m512i m2 = min_with_gap(e2, _mm512_loadu_si512(rec2 + (pm + 1) * kLanes), s.stage2_trailing);
      keep = _mm512_mask_cmple_epu32_mask(keep, m2, per_lane ? _mm512_maskz_permutexvar_epi32(kAll, level, e2thr) : e2thr);
      if (!keep) continue;
      alignas(64) std::uint32_t m2s[kLanes];
      alignas(64) std::int32_t lvs[kLanes];
      _mm512_store_si512(m2s, m2);
      _mm512_store_si512(lvs, level);
      for (unsigned bits = keep; bits; bits &= bits - 1) {
        const int l = __builtin_ctz(bits);
        const std::size_t lane = lb0 + static_cast<std::size_t>(l);
        for (int k = 0; k < rp; k += kLanes) __builtin_prefetch(&Q.rows[lane * rp + k]);
        s.survivors.push_back({m2s[l], lvs[l], lane});
      }
    }
  }

  static void lane_levels(const ExactIndex& ix, std::int32_t b, const Penalty& p, const Scratch& s, int K,
                          std::int32_t* level) {
    const std::size_t lb0 = static_cast<std::size_t>(b) * kLanes;
    _mm512_storeu_si512(level, count_levels(s.lane_count ? s.lane_count + lb0 : nullptr, &ix.blocks.candidate[lb0], p.counts,
                                            ix.blocks.valid[b], p.c_min, K));
  }

  static void masked_stages(const ExactIndex& ix, std::int32_t b, Scratch& s, const Lanes& tl, const std::int32_t* level,
                            const MaskedSteps& st) {
    const QuantisedBlocks& Q = ix.blocks;
    const int ph = Q.head_pairs, pm = Q.mid_pairs, gp = Q.group_pairs, rp = Q.row_pairs;
    const std::size_t lb0 = static_cast<std::size_t>(b) * kLanes;
    const std::int32_t* gd = &Q.group_dev[static_cast<std::size_t>(b) * gp * kLanes];
    alignas(64) float dev[3][kLanes];
    const std::int32_t* rec = &Q.stage1[static_cast<std::size_t>(b) * (ph + 2) * kLanes];
    const std::int32_t* rec2 = &Q.stage2[static_cast<std::size_t>(b) * (pm + 2) * kLanes];
    // The groups' deviations per rotation (exact integer sums, then rounded up in float).
    __m512i di[3] = {_mm512_setzero_si512(), _mm512_setzero_si512(), _mm512_setzero_si512()};
    for (int k = 0; k < gp; ++k) {
      const __m512i u = _mm512_loadu_si512(gd + static_cast<std::size_t>(k) * kLanes);
      for (int r = 0; r < 3; ++r) {
        const std::int32_t m = s.missing_groups[static_cast<std::size_t>(r) * gp + k];
        if (m) di[r] = dot_pairs(di[r], u, _mm512_set1_epi32(m));
      }
    }
    __m512 rhs[3];
    const __m512 thv = _mm512_loadu_ps(reinterpret_cast<const float*>(&tl));
    for (int r = 0; r < 3; ++r) {
      const __m512 dv = _mm512_mul_ps(_mm512_maskz_cvtepi32_ps(kAll, di[r]), _mm512_set1_ps(st.group_step));
      _mm512_store_ps(dev[r], dv);
      rhs[r] = _mm512_maskz_sqrt_ps(kAll, _mm512_mul_ps(_mm512_add_ps(thv, dv), _mm512_set1_ps(st.up)));
    }
    // Whether some rotation's bound step (sqrt(E_r) - root) - delta_r is within rhs_r.
    const auto within = [&](const __m512i e[3], float root) {
      __mmask16 k = 0;
      for (int r = 0; r < 3; ++r) {
        const __m512 d = _mm512_sub_ps(
            _mm512_mul_ps(_mm512_set1_ps(st.step),
                          _mm512_sub_ps(_mm512_maskz_sqrt_ps(kAll, _mm512_maskz_cvtepu32_ps(kAll, e[r])), _mm512_set1_ps(root))),
            _mm512_set1_ps(s.delta[r]));
        k |= _mm512_cmp_ps_mask(d, rhs[r], _CMP_LE_OQ);
      }
      return k;
    };
    // Stage 1, per rotation with its gap.
    const __m512i hh = _mm512_loadu_si512(rec + ph * kLanes);
    __m512i ih[3], eh[3], e1[3];
    for (int r = 0; r < 3; ++r) ih[r] = _mm512_add_epi32(_mm512_set1_epi32(static_cast<int>(s.stage1_sq[r])), hh);
    dot_block(rec, ph, s.stage1_pairs.data(), ih, eh);
    with_gaps(eh, _mm512_loadu_si512(rec + (ph + 1) * kLanes), s.stage1_trailing, e1);
    __mmask16 keep = static_cast<__mmask16>(Q.valid[b]) & within(e1, st.root1);
    if (!keep) return;
    // Stage 2.
    const __m512i mm = _mm512_loadu_si512(rec2 + pm * kLanes);
    __m512i im[3], e2[3];
    for (int r = 0; r < 3; ++r)
      im[r] = _mm512_add_epi32(_mm512_add_epi32(eh[r], _mm512_set1_epi32(static_cast<int>(s.stage2_sq[r]))), mm);
    dot_block(rec2, pm, s.stage2_pairs.data(), im, e2);
    with_gaps(e2, _mm512_loadu_si512(rec2 + (pm + 1) * kLanes), s.stage2_trailing, e2);
    keep &= within(e2, st.root2);
    for (unsigned bits = keep; bits; bits &= bits - 1) {
      const int l = __builtin_ctz(bits);
      const std::size_t lane = lb0 + static_cast<std::size_t>(l);
      for (int k = 0; k < rp; k += kLanes) __builtin_prefetch(&Q.rows[lane * rp + k]);
      s.masked_survivors.push_back({lane, {dev[0][l], dev[1][l], dev[2][l]}, level[l], {}, 0});
    }
  }

  static void row_bounds(const ExactIndex& ix, std::size_t lane, const Scratch& s, double out[3], double* upper) {
    const QuantisedBlocks& Q = ix.blocks;
    const int rp = Q.row_pairs;
    std::uint32_t e[3];
    const std::int32_t* row = &Q.rows[lane * rp];
    __m512i a[3] = {_mm512_setzero_si512(), _mm512_setzero_si512(), _mm512_setzero_si512()};
    for (int k = 0; k < rp; k += kLanes) {
      const __m512i u = _mm512_loadu_si512(row + k);
      for (int r = 0; r < 3; ++r)
        a[r] = dot_pairs(a[r], u, _mm512_loadu_si512(&s.row_query[static_cast<std::size_t>(r) * rp + k]));
    }
    for (int r = 0; r < 3; ++r) e[r] = Q.row_norms[lane].sq + s.row_sq[r] + sum_lanes(a[r]);
    const double err = Q.row_norms[lane].err;
    for (int r = 0; r < 3; ++r) {
      const double root = std::sqrt(static_cast<double>(e[r]));
      out[r] = Q.row_step * std::max(0.0, root - err - s.row_err[r]);
      // |u - v_r| / step <= |U - V_r| + |u / step - U| + |v_r / step - V_r|.
      if (upper) upper[r] = Q.row_step * (root + err + s.row_err_up[r]) * (1 + 1e-9);
    }
  }
};

// With 16 head coordinates the twelve box-and-rotation sums are reduced together (three
// four-way reductions instead of twelve), a float sum in another order: a lower bound like
// box_bound's, within the margins. Other widths: box_bound.
void avx512_child_bounds(const ExactIndex& ix, const CountTracker* tracker, const std::int32_t c[2], const Scratch& s,
                         float all[2], float low[2]) {
  const KdTree& T = ix.tree;
  const int hs = T.head_stride;
  const bool tracked = tracker != nullptr;
  if (hs != kLanes) {
    for (int i = 0; i < 2; ++i) {
      const std::size_t n = static_cast<std::size_t>(c[i]);
      all[i] = node_bound(T, c[i], s);
      low[i] = tracked ? box_bound(tracker->low_box(n), hs, tracker->low_trailing_lo(n), tracker->low_trailing_hi(n), s) : kInf;
    }
    return;
  }
  const float* box[4];
  float lo[4], hi[4];
  for (int i = 0; i < 2; ++i) {
    const std::size_t n = static_cast<std::size_t>(c[i]);
    box[i] = T.box(n);
    lo[i] = T.nodes[n].trailing_lo;
    hi[i] = T.nodes[n].trailing_hi;
    box[2 + i] = tracked ? tracker->low_box(n) : box[i];
    lo[2 + i] = tracked ? tracker->low_trailing_lo(n) : lo[i];
    hi[2 + i] = tracked ? tracker->low_trailing_hi(n) : hi[i];
  }
  __m512 acc[12];
  for (int b = 0; b < 4; ++b) {
    const __m512 bl = _mm512_loadu_ps(box[b]), bh = _mm512_loadu_ps(box[b] + hs);
    for (int r = 0; r < 3; ++r) {
      const __m512 y = _mm512_loadu_ps(&s.head[static_cast<std::size_t>(r) * hs]);
      // (maskz forms with every lane: GCC 12 warns about the undefined source of the plain one.)
      const __m512 e = _mm512_maskz_max_ps(0xFFFF, _mm512_maskz_max_ps(0xFFFF, _mm512_sub_ps(bl, y), _mm512_sub_ps(y, bh)),
                                           _mm512_setzero_ps());
      acc[3 * b + r] = _mm512_mul_ps(e, e);
    }
  }
  // Four sums at a time: halves of 256 bits, then of 128, then within each 128-bit lane.
  float sum[12];
  for (int k = 0; k < 12; k += 4) {
    const __m512 u = _mm512_add_ps(_mm512_maskz_shuffle_f32x4(0xFFFF, acc[k], acc[k + 1], 0x44),
                                   _mm512_maskz_shuffle_f32x4(0xFFFF, acc[k], acc[k + 1], 0xEE));
    const __m512 w = _mm512_add_ps(_mm512_maskz_shuffle_f32x4(0xFFFF, acc[k + 2], acc[k + 3], 0x44),
                                   _mm512_maskz_shuffle_f32x4(0xFFFF, acc[k + 2], acc[k + 3], 0xEE));
    __m512 x = _mm512_add_ps(_mm512_maskz_shuffle_f32x4(0xFFFF, u, w, 0x88), _mm512_maskz_shuffle_f32x4(0xFFFF, u, w, 0xDD));
    x = _mm512_add_ps(x, _mm512_maskz_permute_ps(0xFFFF, x, 0x4E));
    x = _mm512_add_ps(x, _mm512_maskz_permute_ps(0xFFFF, x, 0xB1));
    alignas(64) float t[16];
    _mm512_store_ps(t, x);
    for (int i = 0; i < 4; ++i) sum[k + i] = t[4 * i];
  }
  float out[4];
  for (int b = 0; b < 4; ++b) {
    out[b] = kInf;
    for (int r = 0; r < 3; ++r) {
      const float g = std::max(0.f, std::max(lo[b] - s.head_trailing[r], s.head_trailing[r] - hi[b]));
      out[b] = std::min(out[b], sum[3 * b + r] + g * g);
    }
  }
  for (int i = 0; i < 2; ++i) {
    all[i] = out[i];
    low[i] = tracked ? out[2 + i] : kInf;
  }
}

const LeafScan kAvx512{"avx512", avx512_child_bounds, scan_leaf<Avx512>, scan_leaf_masked<Avx512>};

}  // namespace

const LeafScan* const kAvx512Scan = &kAvx512;

}  // namespace surftex::exact

#else

namespace surftex::exact {
const LeafScan* const kAvx512Scan = nullptr;
}  // namespace surftex::exact

#endif
