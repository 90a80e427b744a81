// Penalised nearest-neighbour search over the candidate neighbourhoods of one level
// (paper sections 3.2 and 5.1, Algorithm 2).
//
// For a synthesis neighbourhood S (3 sectors of p faces, RGB each, some positions possibly
// missing = wild cards) and a candidate A, the raw squared distance at rotation r is
//     d_r(A) = sum over sectors s, positions q, channels of  w * (S[(s + r) % 3][q] - A[s][q])^2
// with w = 0 at missing positions, and the candidate's distance is min over r of d_r (the
// "three rotations" of section 4.6). The penalty multiplies the Euclidean distance by
// base^(c[j] - c_min) (docs/method.md "Sampling"), that is the squared distance by
// base^(2 (c[j] - c_min)). The chosen candidate minimises the penalised squared distance;
// ties go to the lowest candidate index, then the lowest rotation.
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "surftex/exemplar/exemplar.h"

namespace surftex {

/// A synthesis neighbourhood, prepared once per query in the three rotations.
struct Query {
  int dim = 0;
  /// rotated[r * dim + t]: value t of the query turned by rotation r (0 where missing).
  std::vector<float> rotated;
  /// weight[r * dim + t]: 1 where the value exists, 0 for a wild card.
  std::vector<float> weight;
  bool has_wildcards = false;
  /// The synthesis face asked for (the oriented search reads its allowed orientations by it;
  /// other searches ignore it). -1: none.
  Index face = -1;
};

/// How the count of past choices scales distances: factor_sq[delta] multiplies the raw
/// squared distance of a candidate chosen delta = c[j] - c_min times more than the least
/// chosen one. Deltas beyond the table use its last entry.
struct Penalty {
  const std::uint32_t* counts = nullptr;  ///< per candidate; nullptr: no penalty
  std::uint32_t c_min = 0;
  const std::vector<double>* factor_sq = nullptr;

  double factor(std::size_t c) const {
    if (!counts) return 1.0;
    const std::uint32_t d = counts[c] - c_min;
    const auto& t = *factor_sq;
    return d < t.size() ? t[d] : t.back();
  }
  /// The penalised squared distance of candidate c at raw squared distance `raw`. An infinite
  /// factor (sampling without replacement) gives infinity even at raw distance 0.
  double apply(float raw, std::size_t c) const {
    const double f = factor(c);
    return f == std::numeric_limits<double>::infinity() ? f : static_cast<double>(raw) * f;
  }
};

struct Match {
  std::int64_t candidate = -1;
  int rotation = 0;
  double penalised = std::numeric_limits<double>::infinity();
  float raw = std::numeric_limits<float>::infinity();  ///< raw squared distance at `rotation`
};

/// The raw squared distance of one candidate at one rotation: the single definition every
/// search backend uses, so that an accelerated search reproduces the reference bit for bit.
float raw_distance(const Query& q, int rotation, const float* candidate);

/// Best rotation of one candidate (lowest distance, lowest rotation on ties).
inline void best_rotation(const Query& q, const float* candidate, float& d, int& r) {
  d = raw_distance(q, 0, candidate);
  r = 0;
  for (int rr = 1; rr < 3; ++rr) {
    const float x = raw_distance(q, rr, candidate);
    if (x < d) {
      d = x;
      r = rr;
    }
  }
}

/// Candidate c measured as the reference measures it: its best rotation, raw and penalised
/// distance.
inline Match measure(const Query& q, const CandidateSet& C, const Penalty& p, std::int64_t c) {
  Match m;
  m.candidate = c;
  best_rotation(q, C.feature(static_cast<std::size_t>(c)), m.raw, m.rotation);
  m.penalised = p.apply(m.raw, static_cast<std::size_t>(c));
  return m;
}

enum class SearchKind { kBrute, kExact, kApprox };
SearchKind parse_search_kind(const std::string& name);  ///< "brute", "exact", "approx"
std::string to_string(SearchKind k);

class UsageCounter;

/// A search structure over one level's candidates (which must outlive it).
///
/// The const calls (find, find_among) may run concurrently; the non-const ones (the pass
/// hooks) only with no search running.
class NeighbourSearch {
 public:
  virtual ~NeighbourSearch() = default;
  NeighbourSearch(const NeighbourSearch&) = delete;
  NeighbourSearch& operator=(const NeighbourSearch&) = delete;

  /// The best match over all candidates (the reference's for brute and exact).
  virtual Match find(const Query& q, const Penalty& p) const = 0;

  /// The best of the candidates `among` (sorted, no repeats), measured and ordered as the
  /// reference does (coherence.h gives such lists); find(q, p) when `among` is empty or none
  /// of them has a finite penalised distance. Throws InvalidArgument for an index outside the set.
  Match find_among(const Query& q, const Penalty& p, const std::vector<std::int64_t>& among) const;

  /// The coherence bias of Ashikhmin 2001 and Hertzmann et al. 2001 (their kappa), exact: the
  /// best of `among` (the coherent candidates, as find_among measures them) when its penalised
  /// distance is at most `factor` times that of find(q, p), the best over all; else the latter.
  /// Both minima are exact, so the choice is a function of the query, the penalty and `among`.
  /// factor 1: find_among's choice between the two whenever they tie.
  Match find_coherent(const Query& q, const Penalty& p, const std::vector<std::int64_t>& among, double factor) const;

  /// Pass hooks (run_matching_pass): a pass over `usage`'s counts begins; from then until
  /// end_pass the counts only rise, each rise announced by count_raised after it. A search
  /// may keep state about the counts to search faster; results must not change. Defaults:
  /// nothing.
  virtual void begin_pass(const UsageCounter& usage) { (void)usage; }
  virtual void count_raised(std::size_t candidate) { (void)candidate; }
  virtual void end_pass() {}

  const CandidateSet& candidates() const { return *candidates_; }

 protected:
  explicit NeighbourSearch(const CandidateSet& candidates) : candidates_(&candidates) {}

 private:
  Match best_of(const Query& q, const Penalty& p, const std::vector<std::int64_t>& among) const;
  const CandidateSet* candidates_;
};

/// The reference: every candidate, every rotation, vectorised over the vector entries and
/// split over threads by candidate blocks (result independent of the number of threads).
class BruteForceSearch : public NeighbourSearch {
 public:
  explicit BruteForceSearch(const CandidateSet& c) : NeighbourSearch(c) {}
  Match find(const Query& q, const Penalty& p) const override;
};

/// The search of the given kind over `candidates` (search_factory.cpp).
std::unique_ptr<NeighbourSearch> make_search(SearchKind kind, const CandidateSet& candidates);

/// Keeps the penalty bookkeeping of one level: counts per candidate, exact c_min.
class UsageCounter {
 public:
  UsageCounter(std::size_t n, std::vector<double> factor_sq);
  Penalty penalty() const { return {counts_.data(), c_min_, &factor_sq_}; }
  void add(std::size_t c);
  const std::vector<std::uint32_t>& counts() const { return counts_; }
  std::uint32_t c_min() const { return c_min_; }

 private:
  std::vector<std::uint32_t> counts_;
  std::vector<std::size_t> histogram_;  // number of candidates with each count
  std::uint32_t c_min_ = 0;
  std::vector<double> factor_sq_;
};

/// The penalty table for base b: factor_sq[d] = b^(2 d) (b = 1: sampling with replacement).
std::vector<double> penalty_table(double base, std::size_t size = 64);

}  // namespace surftex
