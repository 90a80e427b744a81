// Approximate penalised search (SearchKind::kApprox): the exact search's index
// (search_exact.h) searched with a slack: a candidate is ruled out as soon as its lower bound
// exceeds `slack` times what it would need to win, so the match's penalised distance is at
// most 1 / slack times the best one (a (1 + e)-approximate nearest neighbour with 1 + e =
// 1 / slack, penalty included). The chosen candidate is still measured with the reference's
// raw_distance. Optionally capped at `max_leaves` leaves. The synthesis also restricts it to
// coherent candidates (coherence.h, NeighbourSearch::find_among). See docs/search.md for the
// measured speed and quality loss.
#pragma once

#include "surftex/synth/search_exact.h"

namespace surftex {

struct ApproxSearchOptions {
  ExactSearchOptions index;
  double slack = 0.7;  ///< in (0, 1]; 1 is the exact search
  int max_leaves = 0;  ///< leaves visited per query (0: no cap)
};

class ApproxSearch : public NeighbourSearch {
 public:
  /// Throws InvalidArgument for a slack outside (0, 1] or a negative leaf cap.
  explicit ApproxSearch(const CandidateSet& candidates, const ApproxSearchOptions& options = {});
  Match find(const Query& q, const Penalty& p) const override;
  /// The pass hooks go to the index (ExactSearch's count tracking).
  void begin_pass(const UsageCounter& usage) override { index_.begin_pass(usage); }
  void count_raised(std::size_t candidate) override { index_.count_raised(candidate); }
  void end_pass() override { index_.end_pass(); }
  /// The index it searches (for its counters).
  const ExactSearch& index() const { return index_; }

 private:
  ExactSearch index_;
  ApproxSearchOptions options_;
};

}  // namespace surftex
