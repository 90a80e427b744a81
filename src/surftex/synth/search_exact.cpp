// ExactSearch (search_exact.h): builds the index from its pieces (basis, tree, blocks),
// chooses the leaf scan, and runs the queries (search_exact_traversal.cpp).
#include "surftex/synth/search_exact.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <omp.h>

#include "surftex/core/error.h"
#include "surftex/synth/search_exact_counts.h"
#include "surftex/synth/search_exact_query.h"
#include "surftex/synth/search_exact_scan.h"
#include "surftex/synth/search_exact_traversal.h"

namespace surftex {

std::vector<LeafScanKind> available_leaf_scans() {
  std::vector<LeafScanKind> k;
  if (exact::kAvx512Scan) k.push_back(LeafScanKind::kAvx512);
  k.push_back(LeafScanKind::kPortable);
  return k;
}

std::string to_string(LeafScanKind k) {
  switch (k) {
    case LeafScanKind::kFastest: return "fastest";
    case LeafScanKind::kPortable: return "portable";
    case LeafScanKind::kAvx512: return "avx512";
  }
  return "?";
}

ExactSearch::ExactSearch(const CandidateSet& C, const ExactSearchOptions& o) : NeighbourSearch(C) {
  const std::size_t n = C.size();
  const int D = C.dim;
  if (n == 0 || D <= 0) throw InvalidArgument("exact search: the candidate set is empty");
  if (o.dims < 1 || o.dims2 < 0 || o.leaf_size < 1)
    throw InvalidArgument("exact search: dims and leaf size must be positive, dims2 not negative");
  if (n > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
    throw InvalidArgument("exact search: too many candidates (at most 2^31 - 1)");
  if (C.features.size() != n * static_cast<std::size_t>(D))
    throw InvalidArgument("exact search: the candidate features are not candidates x dim floats");
  switch (o.scan) {
    case LeafScanKind::kFastest:
      scan_ = exact::kAvx512Scan ? exact::kAvx512Scan : &exact::kPortableScan;
      scan_kind_ = exact::kAvx512Scan ? LeafScanKind::kAvx512 : LeafScanKind::kPortable;
      break;
    case LeafScanKind::kPortable:
      scan_ = &exact::kPortableScan;
      scan_kind_ = LeafScanKind::kPortable;
      break;
    case LeafScanKind::kAvx512:
      if (!exact::kAvx512Scan)
        throw InvalidArgument("exact search: this build has no AVX-512 leaf scan (compile with -march supporting AVX-512BW)");
      scan_ = exact::kAvx512Scan;
      scan_kind_ = LeafScanKind::kAvx512;
      break;
  }
  // At most 63 coordinates in the integer stages: their squared distances stay below 2^32.
  const int d1 = std::min({o.dims, D, 62});
  const int d2 = std::clamp(o.dims2, d1, std::min(D, 63));
  const std::int64_t N = static_cast<std::int64_t>(n);

  auto ix = std::make_unique<exact::ExactIndex>();
  ix->candidates = &C;
  ix->basis = exact::PrincipalBasis::compute(C, o.pca_sample, d1);
  const exact::PrincipalBasis& B = ix->basis;

  // Every candidate in the principal basis (double, stored float) and its norms beyond
  // dims and dims2 (summed from the coordinates themselves: no cancellation).
  std::vector<float> pc(static_cast<std::size_t>(N) * D);
  std::vector<float> r1(N), r2(N);
  #pragma omp parallel
  {
    std::vector<double> x(D), y(B.padded);
    #pragma omp for schedule(static)
    for (std::int64_t c = 0; c < N; ++c) {
      const float* f = C.feature(c);
      for (int t = 0; t < D; ++t) x[t] = f[t] - B.mean[t];
      B.project(x.data(), 1, y.data());
      for (int j = 0; j < D; ++j) pc[static_cast<std::size_t>(c) * D + j] = static_cast<float>(y[j]);
      double tail = 0, t1 = 0, t2 = 0;
      for (int j = D - 1; j >= 0; --j) {
        tail += y[j] * y[j];
        if (j == d1) t1 = tail;
        if (j == d2) t2 = tail;
      }
      r1[c] = static_cast<float>(std::sqrt(t1));
      r2[c] = static_cast<float>(std::sqrt(t2));
    }
  }
  ix->tree = exact::KdTree::build(pc, D, r1, d1, o.leaf_size);
  ix->blocks = exact::QuantisedBlocks::build(C, B, ix->tree, pc, r1, r2, d2);
  ix->tree.leaf_members.clear();
  ix->tree.leaf_members.shrink_to_fit();
  index_ = std::move(ix);
  tracker_ = std::make_unique<exact::CountTracker>(index_->tree, index_->blocks);
}

ExactSearch::~ExactSearch() = default;

int ExactSearch::num_leaves() const { return static_cast<int>(index_->blocks.leaves.size()); }

double ExactSearch::explained_variance() const { return index_->basis.explained; }

SearchCounters ExactSearch::counters() const {
  SearchCounters s;
  s.queries = queries_.load();
  s.masked_queries = masked_queries_.load();
  s.clusters_visited = clusters_visited_.load();
  s.lanes_measured = lanes_measured_.load();
  s.exact_evaluations = exact_evaluations_.load();
  s.probe_limited = probe_limited_.load();
  return s;
}

std::size_t ExactSearch::memory_bytes() const {
  const exact::ExactIndex& ix = *index_;
  return ix.blocks.memory_bytes() + sizeof(float) * ix.tree.boxes.size() +
         sizeof(double) * (ix.basis.basis.size() + ix.basis.mean.size()) + sizeof(exact::KdTree::Node) * ix.tree.nodes.size();
}

void ExactSearch::track_counts(const std::uint32_t* counts) { tracker_->track(counts); }

void ExactSearch::begin_pass(const UsageCounter& usage) { track_counts(usage.counts().data()); }

void ExactSearch::count_raised(std::size_t candidate) { tracker_->count_raised(candidate); }

void ExactSearch::end_pass() { track_counts(nullptr); }

Match ExactSearch::search(const Query& q, const Penalty& p, int max_leaves, double slack) const {
  const int D = index_->blocks.dim;
  if (!(slack > 0 && slack <= 1)) throw InvalidArgument("search: slack must be in (0, 1]");
  if (q.dim != D || q.rotated.size() != 3 * static_cast<std::size_t>(D) ||
      (q.has_wildcards && q.weight.size() != 3 * static_cast<std::size_t>(D)))
    throw InvalidArgument("search: the query has " + std::to_string(q.dim) + " values, the candidates " +
                          std::to_string(D));
  thread_local exact::Scratch s;
  Match best;
  const bool limited = exact::run_query(*index_, *tracker_, *scan_, q, p, max_leaves, slack, s, best);
  queries_.fetch_add(1, std::memory_order_relaxed);
  if (q.has_wildcards) masked_queries_.fetch_add(1, std::memory_order_relaxed);
  clusters_visited_.fetch_add(s.visits, std::memory_order_relaxed);
  lanes_measured_.fetch_add(s.lanes_measured, std::memory_order_relaxed);
  exact_evaluations_.fetch_add(s.evaluations, std::memory_order_relaxed);
  if (limited) probe_limited_.fetch_add(1, std::memory_order_relaxed);
  return best;
}

}  // namespace surftex
