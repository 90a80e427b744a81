// Approximate penalised search (SearchKind::kApprox): the exact search's index (PCA bounds
// over k-means leaves, search_exact.h) visiting at most `max_leaves` leaves per query,
// in increasing lower bound (an inverted-file search with a probe limit). Queries whose exact
// search ends within the limit get the exact answer; the others the best candidate of the
// visited leaves, penalty included. See docs/search.md for the measured quality loss.
#pragma once

#include "surftex/synth/search_exact.h"

namespace surftex {

struct ApproxSearchOptions {
  ExactSearchOptions index;
  int max_leaves = 6;  ///< leaves visited per query (at least 1)
};

class ApproxSearch : public NeighbourSearch {
 public:
  explicit ApproxSearch(const CandidateSet& candidates, const ApproxSearchOptions& options = {});
  Match find(const Query& q, const Penalty& p) const override;
  const ExactSearch& index() const { return index_; }

 private:
  ExactSearch index_;
  int max_leaves_;
};

}  // namespace surftex
