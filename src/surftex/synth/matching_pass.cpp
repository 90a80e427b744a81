#include "surftex/synth/matching_pass.h"

namespace surftex {

void run_matching_pass(const MatchingPass& pass, const std::vector<std::int32_t>& order,
                       const NeighbourSearch& search, UsageCounter& usage) {
  Query q;
  const std::int64_t n = static_cast<std::int64_t>(order.size());
  for (std::int64_t i = 0; i < n; ++i) {
    const Index f = order[i];
    pass.build_query(f, q);
    const Match m = search.find(q, usage.penalty());
    usage.add(static_cast<std::size_t>(m.candidate));
    pass.commit(f, m);
    if (pass.progress && (i + 1) % pass.progress_every == 0) pass.progress(i + 1);
  }
}

}  // namespace surftex
