// Exact accelerated penalised search (the default, SearchKind::kExact): the same choice as
// BruteForceSearch for every query, penalty and tie-break included, found by pruning.
//
// Index, built once per level from the candidate features (deterministic):
//  - PCA: the principal basis V of the candidates (mean m), all dim directions, sorted by
//    variance. V is orthonormal, so |x - y|^2 = sum_j (V(x - y))_j^2, and for any J
//        sum_{j<J} (Vx - Vy)_j^2 + (|x|_{>=J} - |y|_{>=J})^2  <=  |x - y|^2,
//    |z|_{>=J} being the norm of the coordinates J.. of V(z - m) (the triangle inequality in
//    the trailing coordinates).
//  - A kd-tree on the first `dims` coordinates (widest coordinate split at its median, leaves
//    of at most leaf_size candidates); every node keeps the bounding box of its candidates
//    there and the range of their norms beyond. Leaves store their members in blocks of 16
//    lanes: the first `dims2` coordinates and the two trailing norms as 16-bit integers (the
//    integer stages, scan_cluster), all coordinates as one 16-bit row per member (the
//    completion), and the features as 16-bit integers for queries with wild cards.
//
// Search (the three rotations of the query together): depth-first descent, nearer child
// first, skipping every node whose box bound exceeds what can still win; in a leaf, the
// members are bounded with the first `dims` coordinates (stage 1) and `dims2` (stage 2), in
// exact integer arithmetic with a rounding allowance (scan_cluster: a member is ruled out
// only when its float bound is), the survivors' distances completed from their rows (in
// integers too: a lower bound within a few steps of the distance, less the member's and the
// query's measured rounding errors), and the ones that can still win evaluated with
// best_rotation / raw_distance, the reference's own function on the reference's own feature
// rows, so that the chosen distances are bit-identical. An unmasked exact query evaluates at
// once only the survivors sure to improve the best (their upper bound is below it); the others
// wait for the end of the descent and are evaluated then if they can still win. A leaf's
// nearest survivor (the smallest stage-2 bound times its factor) is completed first and the
// others are tested again through stage 2 at the best as it then is (in the first leaf, with
// no best yet, that rules out most of them before their rows are read). A
// member is dropped when its bound times its own penalty factor
// exceeds the best penalised distance found, a node when its bound times the table's smallest
// factor does (factors only scale distances up). Every test is conservative: a bound b rules
// out factor f only if sqrt(b) > sqrt(best / (f (1 - 1e-4))) + 1e-4, margins far above the
// float rounding of the bounds (about 1e-6) and of raw_distance (108 terms: 7e-6 relative),
// so no candidate that could win or tie is ever skipped.
//
// Queries with wild cards (boundary faces) use the masked distance |q - a|_w, for which the
// principal-basis bounds do not hold directly; leaves are bounded with the triangle
// inequality, |q - a|_w >= |q - mu|_w - |a - mu| for the leaf's full-space centroid mu
// (weights in [0, 1]), visited in increasing bound. Their members are bounded through the
// query filled with the mean m where a group of three features (a face's colour) is not all
// of weight 1: |q - a|_w^2 >= |x - a|^2 - sum over those groups of |a_g - m_g|^2, the first
// term bounded like an unmasked query's (the same stages and records), the second stored per
// member and group (scan_cluster_masked).
#pragma once

#include <atomic>
#include <cstdint>
#include <vector>

#include "surftex/synth/search.h"

namespace surftex {

struct ExactSearchOptions {
  int dims = 16;                   ///< coordinates of the tree and of stage 1 (at most 62)
  int dims2 = 32;                  ///< coordinates of stage 2 (clamped to [dims, min(dim, 63)])
  int leaf_size = 256;             ///< most candidates per leaf
  std::size_t pca_sample = 40000;  ///< candidates (evenly strided) used for the covariance
};

/// Totals over all searches so far (for benchmarks and docs).
struct SearchCounters {
  std::uint64_t queries = 0;
  std::uint64_t masked_queries = 0;     ///< queries with wild cards
  std::uint64_t clusters_visited = 0;   ///< leaves whose members were bounded
  std::uint64_t lanes_measured = 0;     ///< members whose full distance was computed
  std::uint64_t exact_evaluations = 0;  ///< candidates evaluated with best_rotation
  std::uint64_t probe_limited = 0;      ///< searches stopped by max_leaves (approximate)
};

class ExactSearch : public NeighbourSearch {
 public:
  /// Builds the index. `candidates` must outlive the search. Throws InvalidArgument for an
  /// empty set or non-positive options.
  explicit ExactSearch(const CandidateSet& candidates, const ExactSearchOptions& options = {});

  /// The reference's choice (BruteForceSearch::find), found by pruning. Thread-safe.
  Match find(const Query& q, const Penalty& p) const override { return search(q, p, 0); }

  /// Approximate variants. `max_leaves` > 0: at most that many leaves, those of smallest
  /// bound (a set that depends on the query alone; exact when the search ends before).
  /// `slack` < 1: a candidate is ruled out when its bound exceeds slack times what it needs
  /// to win, so the result's penalised distance is at most best / slack (the (1 + e)
  /// approximate nearest neighbour, 1 / slack = 1 + e). Defaults: the exact search.
  Match search(const Query& q, const Penalty& p, int max_leaves, double slack = 1.0) const;

  /// Lets the exact search bound whole subtrees by the smallest count below them. `counts`
  /// (the UsageCounter's array) must only rise, and no search may run concurrently with this
  /// call, until the next call; nullptr ends it (run_matching_pass calls it between batches
  /// and at its end). Searches with another counts array ignore it. Results do not change.
  /// A call with the array of the previous call updates only what the changed counts touch.
  void track_counts(const std::uint32_t* counts) const;

  /// Tells a tracking search that the count of `candidate` in the tracked array rose (call it
  /// after every rise, with no search running; without tracking it does nothing). Keeps the
  /// tracked state valid in a few operations: the member leaves its leaf's set of least-used
  /// candidates, whose box is recomputed (with the nodes above) only when half of that set
  /// has left since the last recomputation or it is empty. Results do not change.
  void count_raised(std::size_t candidate) const;

  std::size_t num_candidates() const { return n_; }
  const CandidateSet& candidates() const { return *c_; }
  int num_leaves() const { return static_cast<int>(clusters_.size()); }
  /// Share of the candidates' variance (about their mean) in the first `dims` directions.
  double explained_variance() const { return explained_; }
  /// Bytes held by the index (the candidate set itself not included).
  std::size_t memory_bytes() const;
  SearchCounters counters() const;

 private:
  struct Cluster {  // a leaf's member blocks
    std::int32_t first_block = 0, num_blocks = 0;
  };
  struct Node {
    std::int32_t second = -1;  // second child (the first is the next node); -1 for a leaf
    std::int32_t leaf = -1;    // leaf index, -1 for an inner node
    float res_lo = 0, res_hi = 0;
  };
  struct Scratch;
  void project(const double* x, int rows, double* y) const;
  void prepare_rows(Scratch& s) const;
  float node_bound(std::int32_t n, const Scratch& s) const;
  float box_bound(const float* box, float res_lo, float res_hi, const Scratch& s) const;
  void child_bounds(const std::int32_t c[2], bool tracked, const Scratch& s, float all[2], float low[2]) const;
  void prefetch_leaf(int c) const;
  void prefetch_masked(int c) const;
  void track_node(std::size_t i, const std::uint32_t* counts) const;
  double min_factor(int c, const Penalty& p, double floor) const;
  int ensure_thresholds(const Penalty& p, const Match& best, Scratch& s) const;
  void lane_levels(std::int32_t b, const Penalty& p, const Scratch& s, int K, std::int32_t* level) const;
  std::int32_t quantise(double x) const;
  std::int32_t quantise_row(double x) const;
  void descend(const Query& q, const Penalty& p, Scratch& s, Match& best) const;
  bool descend_limited(const Query& q, const Penalty& p, int max_leaves, Scratch& s, Match& best) const;
  bool scan_masked(const Query& q, const Penalty& p, int max_leaves, Scratch& s, Match& best) const;
  void row_bounds(std::size_t lane, const Scratch& s, double out[3], double* upper) const;
  float lane_threshold(std::int64_t a, double f, const Penalty& p, Scratch& s, const Match& best) const;
  void defer(std::size_t lane, const float dist[3], const double upper[3], const Query& q, const Penalty& p, Scratch& s, Match& best) const;
  void finish_deferred(const Query& q, const Penalty& p, Scratch& s, Match& best) const;
  bool uses_tracking(const Penalty& p, const Scratch& s) const;
  void lane_stages(std::int32_t b, int l, const Scratch& s, int r, std::uint32_t& e1, std::uint32_t& e2) const;
  void scan_cluster(int c, const Query& q, const Penalty& p, Scratch& s, Match& best) const;
  void scan_cluster_masked(int c, const Query& q, const Penalty& p, Scratch& s, Match& best) const;
  void evaluate(std::size_t lane, const float dist[3], const Query& q, const Penalty& p, Scratch& s, Match& best) const;
  void measure_lane(std::int64_t a, double f, float t, const float dist[3], const Query& q, Scratch& s, Match& best) const;

  const CandidateSet* c_;
  std::size_t n_ = 0;
  int dim_ = 0;  // feature dimension
  int d1_ = 0;   // tree and stage 1 coordinates
  int d2_ = 0;   // stage 2 coordinates
  int hs_ = 0;   // d1_ rounded up to 16
  int rs_ = 0;   // floats per row of the query's coordinates (dim_ rounded up to 16)
  int ph_ = 0, pm_ = 0;  // pairs of 16-bit coordinates per block in stage 1 / the rest of stage 2
  double qs_ = 1;  // quantisation step of the stages' integer coordinates
  double explained_ = 0;
  std::vector<double> mean_;   // dim_
  std::vector<double> basis_;    // dim_ x dim_, row j = principal direction j
  std::vector<double> basis_t_;  // the same transposed, rows padded to pd_ (project)
  int pd_ = 0;                   // dim_ rounded up to 32
  std::vector<Node> nodes_;    // depth-first order, root 0
  std::vector<float> box_;     // per node: hs_ lower then hs_ upper bounds
  std::vector<Cluster> clusters_;
  int mpad_ = 0;  // leaves rounded up to a multiple of 16 (leaf arrays are padded)
  std::vector<float> mu_, mu_rad_;  // leaf centroids mu_[t * mpad_ + c] and radii
  // Members, lane = block * 16 + l: res1_[lane] the norm beyond d1_. The stages'
  // integer coordinates (see scan_cluster), one record of 16-lane rows per block and stage:
  // st1_[(b * (ph_ + 2) + k) * 16 + l] for k < ph_ coordinates 2 k and 2 k + 1 (< d1_, else 0)
  // as the low and high 16 bits, then the row of their sums of squares and the row of the
  // norms beyond d1_; st2_ the same for coordinates d1_ + 2 k (+ 1) < d2_ (pm_ pairs) and the
  // norms beyond d2_. valid_[b]: the block's lanes holding a candidate, one bit each.
  std::vector<float> headf_, res1_;  // headf_[lane * d1_ + j]: the first coordinates (track_counts)
  std::vector<std::int32_t> rowq_;  // rowq_[lane * rp_ + k]: coordinates 2 k, 2 k + 1 (quantise_row)
  struct RowNorm {
    std::uint32_t sq = 0;  // the row's sum of squares
    float err = 0;         // |u / rq_ - U|, the row's rounding error in steps, rounded up
  };
  std::vector<RowNorm> rn_;
  int rp_ = 0, rk_ = 0;             // pairs per row (padded to 16); largest integer magnitude
  double rq_ = 1;                   // the rows' step
  // gdev_[(b * gp_ + g / 2) * 16 + l]: the squared deviation of group g (features 3 g, 3 g + 1,
  // 3 g + 2) from the mean, in gs_ steps rounded up, two groups to a pair.
  std::vector<std::int32_t> gdev_;
  int ng_ = 0, gp_ = 0;            // groups, pairs of them
  double gs_ = 1;                  // their step
  double umax_ = 0;                // the largest distance of a candidate to the mean
  std::vector<std::int32_t> st1_, st2_;
  std::vector<std::uint16_t> valid_;
  std::vector<float> mu_dist_;  // per lane: distance of the features to the leaf centroid
  std::vector<std::int32_t> id_;  // candidate index per lane, -1 for padding

  // track_counts: per node, the smallest count m of its candidates when last tracked, and
  // the box (as box_) and trailing-norm range of those with count m.
  mutable std::vector<std::uint32_t> node_min_;
  mutable std::vector<std::uint32_t> lane_count_;  // per lane: the count when last tracked
  mutable std::vector<float> low_box_, low_res_;
  mutable std::vector<char> node_dirty_;
  // count_raised: per leaf node, the members with the minimum count now and at the last
  // recomputation; per candidate its lane, per block its leaf's node, per node its parent.
  mutable std::vector<std::uint32_t> low_n_, low_n0_;
  std::vector<std::int32_t> lane_of_, block_node_, parent_;
  mutable const std::uint32_t* tracked_ = nullptr;

  mutable std::atomic<std::uint64_t> n_queries_{0}, n_masked_{0}, n_clusters_{0}, n_lanes_{0}, n_exact_{0},
      n_limited_{0};
};

}  // namespace surftex
