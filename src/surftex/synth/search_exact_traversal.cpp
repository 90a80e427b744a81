#include "surftex/synth/search_exact_traversal.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "surftex/core/error.h"

namespace surftex::exact {

namespace {

// The smallest penalty factor of the members of leaf c (stops early at `floor`).
double min_factor(const QuantisedBlocks& Q, int c, const Penalty& p, double floor) {
  const QuantisedBlocks::Leaf& cl = Q.leaves[c];
  const std::size_t l0 = static_cast<std::size_t>(cl.first_block) * kLanes;
  const std::size_t l1 = l0 + static_cast<std::size_t>(cl.num_blocks) * kLanes;
  double f = kInfD;
  for (std::size_t l = l0; l < l1 && f > floor; ++l)
    if (Q.candidate[l] >= 0) f = std::min(f, p.factor(static_cast<std::size_t>(Q.candidate[l])));
  return f;
}

// Asks for the stage-1 data of leaf c.
inline void prefetch_leaf(const QuantisedBlocks& Q, int c) {
  const QuantisedBlocks::Leaf& cl = Q.leaves[c];
  const std::int32_t* base = &Q.stage1[static_cast<std::size_t>(cl.first_block) * (Q.head_pairs + 2) * kLanes];
  const std::size_t lines = static_cast<std::size_t>(Q.head_pairs + 2) * cl.num_blocks;  // 64 bytes each
  for (std::size_t i = 0; i < lines; ++i) __builtin_prefetch(base + i * kLanes);
}

// Asks for the data of leaf c that the masked leaf scan reads first: its stage-1 records
// (prefetch_leaf), triangle-bound distances and group deviations.
inline void prefetch_masked(const QuantisedBlocks& Q, int c) {
  prefetch_leaf(Q, c);
  const QuantisedBlocks::Leaf& cl = Q.leaves[c];
  const std::size_t b0 = static_cast<std::size_t>(cl.first_block), nb = static_cast<std::size_t>(cl.num_blocks);
  for (std::size_t i = 0; i < nb; ++i) __builtin_prefetch(&Q.centroid_dist[(b0 + i) * kLanes]);
  const std::int32_t* g = &Q.group_dev[b0 * Q.group_pairs * kLanes];
  for (std::size_t i = 0; i < static_cast<std::size_t>(Q.group_pairs) * nb; ++i) __builtin_prefetch(g + i * kLanes);
}

// Whether a search with penalty p may use the tracked counts (CountTracker): pruning, the
// tracked array, and a table that does not decrease (so a lower count bounds the factor).
inline bool uses_tracking(const CountTracker& tracker, const Penalty& p, const Scratch& s) {
  return s.prune && p.counts && p.counts == tracker.tracked() && std::is_sorted(p.factor_sq->begin(), p.factor_sq->end());
}

// The query rows x_r - mean (s.work, 3 x dim) in the principal basis (double, stored float):
// their first head_dims coordinates and all of them as padded vectors, their norms beyond
// head_dims and stage2_dims, their integer forms for the stages and the completion, their norms.
void prepare_rows(const ExactIndex& ix, Scratch& s) {
  const QuantisedBlocks& Q = ix.blocks;
  const int D = Q.dim, d1 = Q.head_dims, d2 = Q.stage2_dims, hs = ix.tree.head_stride;
  const int rs = (D + kLanes - 1) / kLanes * kLanes;  // row stride of s.coords
  const int ph = Q.head_pairs, pm = Q.mid_pairs, rp = Q.row_pairs, pd = ix.basis.padded;
  s.coords.assign(3 * static_cast<std::size_t>(rs), 0.f);
  s.head.assign(3 * static_cast<std::size_t>(hs), 0.f);
  s.stage1_pairs.assign(3 * static_cast<std::size_t>(ph), 0);
  s.stage2_pairs.assign(3 * static_cast<std::size_t>(pm), 0);
  s.row_query.assign(3 * static_cast<std::size_t>(rp), 0);
  double* ys = s.work.data() + 3 * static_cast<std::size_t>(D);
  ix.basis.project(s.work.data(), 3, ys);
  for (int r = 0; r < 3; ++r) {
    const double* y = ys + static_cast<std::size_t>(r) * pd;
    float* row = &s.coords[static_cast<std::size_t>(r) * rs];
    double tail = 0, t1 = 0, t2 = 0;
    for (int j = D - 1; j >= 0; --j) {
      const double x = y[j];
      const float xf = static_cast<float>(x);
      row[j] = xf;
      if (j < d1) s.head[static_cast<std::size_t>(r) * hs + j] = xf;
      tail += x * x;
      if (j == d1) t1 = tail;
      if (j == d2) t2 = tail;
    }
    s.head_trailing[r] = static_cast<float>(std::sqrt(t1));
    s.norm[r] = std::sqrt(tail);
    // The integer coordinates, quantised from the stored floats like the members'.
    s.stage1_sq[r] = s.stage2_sq[r] = 0;
    for (int j = 0; j < d2; ++j) {
      const std::int32_t x = Q.quantise(row[j]);
      const int jj = j < d1 ? j : j - d1;
      // -2 x as the low (even coordinate) or high (odd) 16 bits.
      put_half(j < d1 ? s.stage1_pairs[static_cast<std::size_t>(r) * ph + jj / 2] : s.stage2_pairs[static_cast<std::size_t>(r) * pm + jj / 2],
               jj % 2, -2 * x);
      (j < d1 ? s.stage1_sq[r] : s.stage2_sq[r]) += static_cast<std::uint32_t>(x * x);
    }
    s.stage1_trailing[r] = Q.quantise(static_cast<float>(std::sqrt(t1)));
    s.stage2_trailing[r] = Q.quantise(static_cast<float>(std::sqrt(t2)));
    // The completion's integer row: -2 x per coordinate, two to a pair, and |x|^2.
    s.row_sq[r] = 0;
    double err = 0, err_up = 0;
    for (int j = 0; j < D; ++j) {
      const double v = row[j];
      const std::int32_t x = Q.quantise_row(v);
      put_half(s.row_query[static_cast<std::size_t>(r) * rp + j / 2], j % 2, -2 * x);
      s.row_sq[r] += static_cast<std::uint32_t>(x * x);
      const double e = std::clamp(v / Q.row_step, -static_cast<double>(Q.row_limit), static_cast<double>(Q.row_limit)) - x;
      err += e * e;
      err_up += (v / Q.row_step - x) * (v / Q.row_step - x);
    }
    s.row_err[r] = std::sqrt(err) * (1 + 1e-9);
    s.row_err_up[r] = std::sqrt(err_up) * (1 + 1e-9);
  }
}

// The end of a deferred descent: the contenders measured with the reference's function in
// increasing lower bound, each only when it can still win or tie against the best so far
// (evaluate), their first feature rows asked for together. The reference's order (penalised
// distance, then index) does not depend on the order of evaluation.
void finish_deferred(const ExactIndex& ix, const Query& q, const Penalty& p, Scratch& s, Match& best) {
  s.defer = false;
  std::sort(s.contenders.begin(), s.contenders.end(), [](const Scratch::Contender& x, const Scratch::Contender& y) {
    return x.key < y.key || (x.key == y.key && x.lane < y.lane);
  });
  const int D = ix.blocks.dim;
  for (std::size_t i = 0; i < s.contenders.size() && i < 4; ++i) {
    const char* row = reinterpret_cast<const char*>(
        ix.candidates->feature(static_cast<std::size_t>(ix.blocks.candidate[s.contenders[i].lane])));
    for (int k = 0; k < D * static_cast<int>(sizeof(float)); k += 64) __builtin_prefetch(row + k);
  }
  // No early stop on the keys: only evaluate's thresholds carry the margins (an absolute one
  // among them) that make "cannot win or tie" safe near distance 0.
  for (const Scratch::Contender& c : s.contenders) evaluate(ix, c.lane, c.dist, q, p, s, best);
}

// Unmasked query, exact: depth-first descent of the kd-tree, nearer child first, skipping
// every node that cannot hold a candidate whose bound times its factor is within the best
// penalised distance found. Untracked: a node's bound against the table's smallest factor.
// Tracked (counts only rose since tracking began): the candidates of a node with its tracked
// minimum count m lie in its low box and have a factor of at least f(m), the others one of at
// least f(m + 1) (the table does not decrease); a node is out when neither part can win.
void descend(const ExactIndex& ix, const CountTracker& tracker, const LeafScan& scan, const Query& q, const Penalty& p,
             Scratch& s, Match& best) {
  const KdTree& T = ix.tree;
  const bool tracked = uses_tracking(tracker, p, s);
  s.lane_count = tracked ? tracker.lane_counts() : nullptr;
  auto& stack = s.dfs;
  stack.clear();
  stack.push_back({0.f, -kInf, 0, 0});
  // Whether entry e can still hold a winner: its full bound against the threshold of the
  // factor of its second part (untracked: the smallest factor), its low box against the
  // factor of its minimum.
  auto open = [&](const Scratch::Entry& e) {
    if (!s.prune) return true;
    if (!tracked) return static_cast<double>(e.all) <= threshold(s.slack * best.penalised, s.min_factor);
    const int K = ensure_thresholds(ix, p, best, s);
    // Differences to c_min, which may have risen past a stale m (0: the smallest factor).
    const std::uint32_t m = tracker.node_min(static_cast<std::size_t>(e.node));
    return e.low <= s.level_threshold[count_level(m, p.c_min, K)] || e.all <= s.level_threshold[count_level(m + 1, p.c_min, K)];
  };
  while (!stack.empty()) {
    const Scratch::Entry e = stack.back();
    stack.pop_back();
    if (e.node != 0 && !open(e)) continue;
    const KdTree::Node& nd = T.nodes[e.node];
    if (nd.leaf >= 0) {
      // The leaf's smallest factor can rule it out without looking at its members.
      if (s.prune && p.counts && !tracked &&
          static_cast<double>(e.all) > threshold(s.slack * best.penalised, min_factor(ix.blocks, nd.leaf, p, s.min_factor)))
        continue;
      scan.scan(ix, nd.leaf, q, p, s, best);
      continue;
    }
    Scratch::Entry ch[2];
    const std::int32_t cs[2] = {e.node + 1, nd.second};
    float all[2], low[2];
    scan.child_bounds(ix, tracked ? &tracker : nullptr, cs, s, all, low);
    for (int i = 0; i < 2; ++i) ch[i] = {all[i], low[i], cs[i], std::min(all[i], low[i])};
    // Push the farther child first so that the nearer one is taken next; ask for the data
    // of a leaf about to be scanned.
    if (ch[1].key < ch[0].key) std::swap(ch[0], ch[1]);
    if (T.nodes[ch[0].node].leaf >= 0) prefetch_leaf(ix.blocks, T.nodes[ch[0].node].leaf);
    for (int i = 1; i >= 0; --i)
      if (open(ch[i])) stack.push_back(ch[i]);
  }
}

// Unmasked query, limited: best-first descent of the kd-tree (a heap of nodes by bound; a
// child's box lies in its parent's, so its bound is no smaller and leaves come out in
// increasing bound), stopping when the smallest bound times the smallest factor exceeds the
// best found or after max_leaves leaves. The leaves counted are the max_leaves of smallest
// bound whether scanned or ruled out, a set that depends on the query alone, so the result is
// the best of their members: one more count on another candidate only makes that candidate
// worse, which the speculative pass relies on. Returns whether the limit stopped it.
bool descend_limited(const ExactIndex& ix, const LeafScan& scan, const Query& q, const Penalty& p, int max_leaves,
                     Scratch& s, Match& best) {
  const KdTree& T = ix.tree;
  auto& heap = s.heap;  // min-heap on the bound
  const auto later = [](const std::pair<float, std::int32_t>& a, const std::pair<float, std::int32_t>& b) {
    return a.first > b.first || (a.first == b.first && a.second > b.second);
  };
  heap.clear();
  heap.emplace_back(0.f, 0);
  int leaves = 0;
  while (!heap.empty()) {
    std::pop_heap(heap.begin(), heap.end(), later);
    const auto [b, n] = heap.back();
    heap.pop_back();
    if (s.prune && static_cast<double>(b) > threshold(s.slack * best.penalised, s.min_factor)) break;
    const KdTree::Node& nd = T.nodes[n];
    if (nd.leaf >= 0) {
      if (max_leaves > 0 && leaves >= max_leaves) return true;
      ++leaves;
      // The leaf's smallest factor can rule it out without looking at its members.
      if (s.prune && p.counts &&
          static_cast<double>(b) > threshold(s.slack * best.penalised, min_factor(ix.blocks, nd.leaf, p, s.min_factor)))
        continue;
      scan.scan(ix, nd.leaf, q, p, s, best);
      continue;
    }
    const float t = s.prune ? threshold_f(s.slack * best.penalised, s.min_factor) : kInf;
    for (const std::int32_t c : {n + 1, nd.second}) {
      const float bc = node_bound(T, c, s);
      if (bc > t) continue;
      if (T.nodes[c].leaf >= 0) prefetch_leaf(ix.blocks, T.nodes[c].leaf);
      heap.emplace_back(bc, c);
      std::push_heap(heap.begin(), heap.end(), later);
    }
  }
  return false;
}

// Masked query: bounds every leaf, (|q_r - mu|_w - radius)_+^2 with the masked distance to
// its centroid shrunk by the relative margin (float sums of non-negative terms are within
// 1e-5 of the exact sum), then visits the leaves in increasing bound, at most max_leaves of
// them. Returns whether the limit stopped it.
bool scan_masked(const ExactIndex& ix, const CountTracker& tracker, const LeafScan& scan, const Query& q, const Penalty& p,
                 int max_leaves, Scratch& s, Match& best) {
  const QuantisedBlocks& Q = ix.blocks;
  const int D = Q.dim, gp = Q.group_pairs, mpad = Q.leaf_stride;
  const std::vector<double>& mean = ix.basis.mean;
  const int m = static_cast<int>(Q.leaves.size());
  // The triangle inequality needs |x|_w <= |x|: weights in [0, 1] (they are 0 or 1).
  for (float x : q.weight)
    if (!(x >= 0.f && x <= 1.f)) s.prune = false;
  // The filled rows of the masked leaf scan: the groups of weight 1 (all three features) as
  // they are, the others at the mean, in the principal basis like an unmasked query's; the
  // missing groups' masks; the rows' rounding allowance.
  s.work.resize(3 * static_cast<std::size_t>(D + ix.basis.padded));
  s.missing_groups.assign(3 * static_cast<std::size_t>(gp), 0);
  for (int r = 0; r < 3; ++r) {
    const float* v = q.rotated.data() + static_cast<std::size_t>(r) * D;
    const float* w = q.weight.data() + static_cast<std::size_t>(r) * D;
    double* x = s.work.data() + static_cast<std::size_t>(r) * D;
    for (int g = 0; g < Q.groups; ++g) {
      const int t0 = 3 * g, t1 = std::min(D, 3 * g + 3);
      bool kept = true;
      for (int t = t0; t < t1; ++t) kept = kept && w[t] >= 1.f;
      for (int t = t0; t < t1; ++t) x[t] = kept ? v[t] - mean[t] : 0.0;
      if (!kept) put_half(s.missing_groups[static_cast<std::size_t>(r) * gp + g / 2], g % 2, 1);
    }
  }
  prepare_rows(ix, s);
  for (int r = 0; r < 3; ++r) s.delta[r] = static_cast<float>(1e-4 * (Q.max_radius + s.norm[r]) + 1e-4);
  s.leaf_bound.resize(mpad);
  s.centroid_dist.resize(3 * static_cast<std::size_t>(mpad));
  float* lb = s.leaf_bound.data();
  for (int g = 0; g < mpad; g += kLanes) {
    const Lanes rad = load(&Q.radius[g]);
    Lanes bound = {};
    for (int r = 0; r < 3; ++r) {
      const float* v = q.rotated.data() + static_cast<std::size_t>(r) * D;
      const float* w = q.weight.data() + static_cast<std::size_t>(r) * D;
      Lanes a = {};
      for (int t = 0; t < D; ++t) {
        if (w[t] == 0.f) continue;
        const Lanes e = v[t] - load(&Q.centroid[static_cast<std::size_t>(t) * mpad + g]);
        a += w[t] * (e * e);
      }
      const Lanes dm = vsqrt(a * static_cast<float>(1.0 - kRel));
      std::memcpy(&s.centroid_dist[static_cast<std::size_t>(r) * mpad + g], &dm, sizeof dm);
      Lanes x = positive(dm - rad);
      x *= x;
      bound = r == 0 ? x : vmin(bound, x);
    }
    std::memcpy(lb + g, &bound, sizeof bound);
  }
  s.leaf_order.clear();
  for (int c = 0; c < m; ++c) s.leaf_order.emplace_back(lb[c], c);
  std::sort(s.leaf_order.begin(), s.leaf_order.end());
  int visits = 0;
  // Tracked counts (see descend): the lanes' levels from the tracked copy, a leaf's smallest
  // factor from its tracked minimum.
  const bool tracked = uses_tracking(tracker, p, s);
  s.lane_count = tracked ? tracker.lane_counts() : nullptr;
  for (std::size_t i = 0; i < s.leaf_order.size(); ++i) {
    const auto [b, c] = s.leaf_order[i];
    if (s.prune && static_cast<double>(b) > threshold(s.slack * best.penalised, s.min_factor)) break;
    if (max_leaves > 0 && visits >= max_leaves) return true;
    ++visits;  // counted even when ruled out below: the visited set depends on the query alone
    if (i + 1 < s.leaf_order.size()) prefetch_masked(Q, s.leaf_order[i + 1].second);
    // The leaf's smallest factor can rule it out without measuring its members.
    if (s.prune && p.counts) {
      double f;
      if (tracked) {
        const std::vector<double>& table = *p.factor_sq;
        const std::uint32_t mc = tracker.node_min(static_cast<std::size_t>(Q.block_node[Q.leaves[c].first_block]));
        f = table[std::min<std::size_t>(mc > p.c_min ? mc - p.c_min : 0, table.size() - 1)];
      } else {
        f = min_factor(Q, c, p, s.min_factor);
      }
      if (static_cast<double>(b) > threshold(s.slack * best.penalised, f)) continue;
    }
    scan.scan_masked(ix, c, q, p, s, best);
  }
  return false;
}

}  // namespace

bool run_query(const ExactIndex& ix, const CountTracker& tracker, const LeafScan& scan, const Query& q, const Penalty& p,
               int max_leaves, double slack, Scratch& s, Match& best) {
  const int D = ix.blocks.dim;
  s.evaluations = s.visits = s.lanes_measured = 0;
  s.lane_count = nullptr;
  s.defer = false;
  s.free_order = slack == 1 && max_leaves <= 0;
  s.slack = slack;
  s.threshold_best = std::numeric_limits<double>::quiet_NaN();  // never equal: refresh on first use
  // Smallest factor a candidate can have: the table's minimum (1 for penalty_table).
  s.min_factor = 1.0;
  s.prune = true;
  if (p.counts) {
    if (!p.factor_sq || p.factor_sq->empty()) throw InvalidArgument("search: a penalty with counts needs a factor table");
    s.min_factor = *std::min_element(p.factor_sq->begin(), p.factor_sq->end());
    if (!(s.min_factor > 0) || !std::isfinite(s.min_factor)) s.prune = false;
  }
  if (q.has_wildcards) return scan_masked(ix, tracker, scan, q, p, max_leaves, s, best);
  s.work.resize(3 * static_cast<std::size_t>(D + ix.basis.padded));
  const std::vector<double>& mean = ix.basis.mean;
  for (int r = 0; r < 3; ++r)
    for (int t = 0; t < D; ++t)
      s.work[static_cast<std::size_t>(r) * D + t] = q.rotated[static_cast<std::size_t>(r) * D + t] - mean[t];
  prepare_rows(ix, s);
  if (max_leaves > 0) return descend_limited(ix, scan, q, p, max_leaves, s, best);
  // Deferred evaluation (defer) for the exact answer only: with slack < 1 (approximate) the
  // answer depends on the order in which the best improves, which deferral changes.
  s.defer = s.prune && slack == 1;
  s.contenders.clear();
  descend(ix, tracker, scan, q, p, s, best);
  if (s.defer) finish_deferred(ix, q, p, s, best);
  return false;
}

}  // namespace surftex::exact
