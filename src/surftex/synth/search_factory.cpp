// make_search (search.h): the one place that knows every search.
#include "surftex/synth/search.h"
#include "surftex/synth/search_approx.h"
#include "surftex/synth/search_exact.h"

namespace surftex {

std::unique_ptr<NeighbourSearch> make_search(SearchKind kind, const CandidateSet& candidates) {
  switch (kind) {
    case SearchKind::kBrute: return std::make_unique<BruteForceSearch>(candidates);
    case SearchKind::kExact: return std::make_unique<ExactSearch>(candidates);
    case SearchKind::kApprox: return std::make_unique<ApproxSearch>(candidates);
  }
  return nullptr;
}

}  // namespace surftex
