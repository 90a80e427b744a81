#include "surftex/synth/search_approx.h"

#include "surftex/core/error.h"

namespace surftex {

ApproxSearch::ApproxSearch(const CandidateSet& candidates, const ApproxSearchOptions& options)
    : index_(candidates, options.index), o_(options) {
  if (!(o_.slack > 0 && o_.slack <= 1)) throw InvalidArgument("approximate search: slack must be in (0, 1]");
  if (o_.max_leaves < 0) throw InvalidArgument("approximate search: max_leaves must not be negative");
}

Match ApproxSearch::find(const Query& q, const Penalty& p) const { return index_.search(q, p, o_.max_leaves, o_.slack); }

}  // namespace surftex
