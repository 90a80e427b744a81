#include "surftex/synth/search_approx.h"

#include "surftex/core/error.h"

namespace surftex {

namespace {
const ApproxSearchOptions& checked(const ApproxSearchOptions& o) {
  if (!(o.slack > 0 && o.slack <= 1)) throw InvalidArgument("approximate search: slack must be in (0, 1]");
  if (o.max_leaves < 0) throw InvalidArgument("approximate search: max_leaves must not be negative");
  return o;
}
}  // namespace

ApproxSearch::ApproxSearch(const CandidateSet& candidates, const ApproxSearchOptions& options)
    : NeighbourSearch(candidates), index_(candidates, checked(options).index), options_(options) {}

Match ApproxSearch::find(const Query& q, const Penalty& p) const {
  return index_.search(q, p, options_.max_leaves, options_.slack);
}

}  // namespace surftex
