#include "surftex/synth/search.h"

#include <cmath>
#include <omp.h>

#include "surftex/core/error.h"

namespace surftex {

float raw_distance(const Query& q, int rotation, const float* candidate) {
  const float* s = q.rotated.data() + static_cast<std::size_t>(rotation) * q.dim;
  float d = 0.f;
  if (q.has_wildcards) {
    const float* w = q.weight.data() + static_cast<std::size_t>(rotation) * q.dim;
    #pragma omp simd reduction(+ : d)
    for (int t = 0; t < q.dim; ++t) {
      const float e = s[t] - candidate[t];
      d += w[t] * e * e;
    }
  } else {
    #pragma omp simd reduction(+ : d)
    for (int t = 0; t < q.dim; ++t) {
      const float e = s[t] - candidate[t];
      d += e * e;
    }
  }
  return d;
}

SearchKind parse_search_kind(const std::string& name) {
  if (name == "brute") return SearchKind::kBrute;
  if (name == "exact") return SearchKind::kExact;
  if (name == "approx") return SearchKind::kApprox;
  throw InvalidArgument("unknown search '" + name + "': use brute, exact or approx");
}

std::string to_string(SearchKind k) {
  switch (k) {
    case SearchKind::kBrute: return "brute";
    case SearchKind::kExact: return "exact";
    case SearchKind::kApprox: return "approx";
  }
  return "?";
}

namespace {
// Strict order on matches: penalised distance, then candidate index (then rotation, which is
// already the lowest for that candidate).
inline bool better(const Match& a, const Match& b) {
  if (a.penalised != b.penalised) return a.penalised < b.penalised;
  return a.candidate < b.candidate;
}
}  // namespace

Match BruteForceSearch::find(const Query& q, const Penalty& p) const {
  const CandidateSet& C = candidates();
  const std::int64_t n = static_cast<std::int64_t>(C.size());
  Match best;
  // Small sets are not worth the threads.
  const bool parallel = n * q.dim >= 200000 && !omp_in_parallel();
  #pragma omp parallel if (parallel)
  {
    Match local;
    #pragma omp for schedule(static) nowait
    for (std::int64_t c = 0; c < n; ++c) {
      const Match m = measure(q, C, p, c);
      if (m.penalised < local.penalised) local = m;  // strict: the first (lowest) index wins ties within a block
    }
    #pragma omp critical(surftex_brute_reduce)
    if (local.candidate >= 0 && (best.candidate < 0 || better(local, best))) best = local;
  }
  return best;
}

Match NeighbourSearch::best_of(const Query& q, const Penalty& p, const std::vector<std::int64_t>& among) const {
  // The best of the named candidates, as BruteForceSearch measures and orders them (the list
  // is sorted: a strict comparison keeps the lowest index on ties).
  const CandidateSet& C = candidates();
  Match best;
  for (const std::int64_t c : among) {
    if (c < 0 || static_cast<std::size_t>(c) >= C.size())
      throw InvalidArgument("search: candidate " + std::to_string(c) + " is not in the set");
    const Match m = measure(q, C, p, c);
    if (m.penalised < best.penalised) best = m;
  }
  return best;
}

Match NeighbourSearch::find_among(const Query& q, const Penalty& p, const std::vector<std::int64_t>& among) const {
  if (among.empty()) return find(q, p);
  const Match best = best_of(q, p, among);
  return best.candidate >= 0 ? best : find(q, p);
}

Match NeighbourSearch::find_coherent(const Query& q, const Penalty& p, const std::vector<std::int64_t>& among,
                                     double factor) const {
  const Match all = find(q, p);
  if (among.empty()) return all;
  const Match coherent = best_of(q, p, among);
  // Hertzmann et al. 2001, section 3.2: the coherent match wins unless the best match overall
  // is closer by more than the factor. (An infinite penalised distance never wins.)
  if (coherent.candidate >= 0 && coherent.penalised <= factor * all.penalised) return coherent;
  return all;
}

UsageCounter::UsageCounter(std::size_t n, std::vector<double> factor_sq)
    : counts_(n, 0), histogram_{n}, factor_sq_(std::move(factor_sq)) {}

void UsageCounter::add(std::size_t c) {
  const std::uint32_t old = counts_[c]++;
  if (histogram_.size() <= old + 1) histogram_.resize(old + 2, 0);
  --histogram_[old];
  ++histogram_[old + 1];
  while (histogram_[c_min_] == 0) ++c_min_;  // exact c_min (Algorithm 2 lags it by one query)
}

std::vector<double> penalty_table(double base, std::size_t size) {
  std::vector<double> t(size);
  for (std::size_t d = 0; d < size; ++d) t[d] = std::pow(base, 2.0 * static_cast<double>(d));
  return t;
}

}  // namespace surftex
