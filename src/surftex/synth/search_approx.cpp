#include "surftex/synth/search_approx.h"

#include "surftex/core/error.h"

namespace surftex {

ApproxSearch::ApproxSearch(const CandidateSet& candidates, const ApproxSearchOptions& options)
    : index_(candidates, options.index), max_leaves_(options.max_leaves) {
  if (max_leaves_ < 1) throw InvalidArgument("approximate search: max_leaves must be at least 1");
}

Match ApproxSearch::find(const Query& q, const Penalty& p) const { return index_.search(q, p, max_leaves_); }

}  // namespace surftex
