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
//    integer stages of the leaf scan), all coordinates as one 16-bit row per member (the
//    completion), and the features as 16-bit integers for queries with wild cards.
//
// Search (the three rotations of the query together): depth-first descent, nearer child
// first, skipping every node whose box bound exceeds what can still win; in a leaf, the
// members are bounded with the first `dims` coordinates (stage 1) and `dims2` (stage 2), in
// exact integer arithmetic with a rounding allowance (the leaf scan: a member is ruled out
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
// member and group (the masked leaf scan).
//
// Code: search_exact_basis (the principal basis), search_exact_tree (the kd-tree),
// search_exact_blocks (the quantised member blocks), search_exact_counts (count tracking),
// search_exact_traversal (descent and leaf order), search_exact_scan (the leaf scan: one
// signature, a portable and an AVX-512 implementation), search_exact_query (what they share).
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "surftex/synth/search.h"

namespace surftex {

namespace exact {
struct ExactIndex;
class CountTracker;
struct LeafScan;
}  // namespace exact

/// The leaf scan's implementation (search_exact_scan.h). All give the same matches.
enum class LeafScanKind {
  kFastest,   ///< AVX-512 where compiled in, else portable
  kPortable,  ///< plain C++ (compiled on every target)
  kAvx512,    ///< AVX-512BW intrinsics (only where the compiler targets AVX-512BW)
};
/// The implementations compiled into this build, fastest first (kPortable always among them).
std::vector<LeafScanKind> available_leaf_scans();
std::string to_string(LeafScanKind k);

struct ExactSearchOptions {
  int dims = 16;                   ///< coordinates of the tree and of stage 1 (at most 62)
  int dims2 = 32;                  ///< coordinates of stage 2 (clamped to [dims, min(dim, 63)])
  int leaf_size = 256;             ///< most candidates per leaf
  std::size_t pca_sample = 40000;  ///< candidates (evenly strided) used for the covariance
  LeafScanKind scan = LeafScanKind::kFastest;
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
  /// empty set, non-positive options or a leaf scan this build does not have.
  explicit ExactSearch(const CandidateSet& candidates, const ExactSearchOptions& options = {});
  ~ExactSearch() override;

  /// The reference's choice (BruteForceSearch::find), found by pruning. Thread-safe.
  Match find(const Query& q, const Penalty& p) const override { return search(q, p, 0); }

  /// Approximate variants. `max_leaves` > 0: at most that many leaves, those of smallest
  /// bound (a set that depends on the query alone; exact when the search ends before).
  /// `slack` < 1: a candidate is ruled out when its bound exceeds slack times what it needs
  /// to win, so the result's penalised distance is at most best / slack (the (1 + e)
  /// approximate nearest neighbour, 1 / slack = 1 + e). Defaults: the exact search.
  Match search(const Query& q, const Penalty& p, int max_leaves, double slack = 1.0) const;

  /// Lets the search bound whole subtrees by the smallest count below them
  /// (search_exact_counts.h). `counts` (the UsageCounter's array) must only rise until the
  /// next call; nullptr ends it. Searches with another counts array ignore it. Results do not
  /// change. A call with the array of the previous call updates only what the changed counts
  /// touch. No search may run concurrently (like every non-const call).
  void track_counts(const std::uint32_t* counts);

  /// The pass hooks (NeighbourSearch): a pass tracks its counts from its start to its end
  /// (track_counts), and tells the search of every rise. count_raised keeps the tracked state
  /// valid in a few operations (without tracking it does nothing). Results do not change.
  void begin_pass(const UsageCounter& usage) override;
  void count_raised(std::size_t candidate) override;
  void end_pass() override;

  std::size_t num_candidates() const { return candidates().size(); }
  int num_leaves() const;
  /// Share of the candidates' variance (about their mean) in the first `dims` directions.
  double explained_variance() const;
  /// Bytes held by the index (the candidate set itself not included).
  std::size_t memory_bytes() const;
  SearchCounters counters() const;
  /// The leaf scan this search uses (never kFastest).
  LeafScanKind leaf_scan() const { return scan_kind_; }

 private:
  std::unique_ptr<const exact::ExactIndex> index_;
  std::unique_ptr<exact::CountTracker> tracker_;
  const exact::LeafScan* scan_ = nullptr;
  LeafScanKind scan_kind_ = LeafScanKind::kPortable;

  mutable std::atomic<std::uint64_t> queries_{0}, masked_queries_{0}, clusters_visited_{0}, lanes_measured_{0},
      exact_evaluations_{0}, probe_limited_{0};
};

}  // namespace surftex
