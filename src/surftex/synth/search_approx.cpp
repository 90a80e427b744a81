#include "surftex/synth/search_approx.h"

#include <string>

#include "surftex/core/error.h"

namespace surftex {

ApproxSearch::ApproxSearch(const CandidateSet& candidates, const ApproxSearchOptions& options)
    : index_(candidates, options.index), o_(options) {
  if (!(o_.slack > 0 && o_.slack <= 1)) throw InvalidArgument("approximate search: slack must be in (0, 1]");
  if (o_.max_leaves < 0) throw InvalidArgument("approximate search: max_leaves must not be negative");
}

Match ApproxSearch::find(const Query& q, const Penalty& p) const {
  if (q.candidates.empty()) return index_.search(q, p, o_.max_leaves, o_.slack);
  // The best of the named candidates, as BruteForceSearch measures and orders them (the list
  // is sorted: a strict comparison keeps the lowest index on ties).
  const CandidateSet& C = index_.candidates();
  Match best;
  for (const std::int64_t c : q.candidates) {
    if (c < 0 || static_cast<std::size_t>(c) >= C.size())
      throw InvalidArgument("approximate search: candidate " + std::to_string(c) + " is not in the set");
    const Match m = measure(q, C, p, c);
    if (m.penalised < best.penalised) best = m;
  }
  return best.candidate >= 0 ? best : index_.search(q, p, o_.max_leaves, o_.slack);
}

}  // namespace surftex
