// Oriented search (docs/direction.md): each synthesis face matches only the analysis
// neighbourhoods whose orientation agrees with its direction field, with the count penalty and
// the exact search kept exact.
//
// Orientation of a match: analysis face a of grid g (the sample turned by psi_g), at rotation r
// (synthesis sector s + r reads analysis sector s, search.h), puts the analysis frame's e0 onto
// the synthesis face's direction towards its halfedge r, so the sample's rightward axis, at
// angle alpha_a = psi_g - beta_a in a's frame (beta_a: the angle of a's e0 in the grid), lands
// at phi_r(f) + alpha_a in the synthesis face's frame (phi_r: the angle of its halfedge r's
// midpoint there, about 120 r).
//
// The candidates of a level are split into subsets of one frame class, alpha mod 120 degrees
// (candidates of several grids whose alphas agree are one subset) (up and down triangles differ by 60): a face whose alpha is key + 120 j is
// described from its halfedge j (its feature's sectors shifted by j), which gives it the frame
// angle `key` and maps a rotation r' of the shifted row back to rotation (r' - j) mod 3 of the
// face. Each subset has its own search over its own CandidateSet; the candidates of the subsets
// that some face of the level may use, in subset order, are one global set with one
// UsageCounter (each analysis face once), and a subset's search sees the counts through a
// pointer offset into the global counts, with the global c_min. Per synthesis face the allowed (subset, rotation) pairs are those whose
// orientation error (mod 360 / symmetry) is within `slack_deg` of the smallest; the answer is
// the best over them by (penalised distance, global candidate index, rotation): the exact
// minimum over the allowed set, with the reference's tie-break, for brute and exact searches
// alike.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "surftex/synth/direction_field.h"
#include "surftex/synth/search.h"

namespace surftex {

/// The subsets of one analysis level and their searches (depend on the exemplar alone).
class OrientedCandidates {
 public:
  struct Subset {
    double key_deg = 0;       ///< frame angle of the sample's rightward axis, in [0, 120)
    std::size_t offset = 0;   ///< first global index
    CandidateSet set;         ///< the members' shifted feature rows
    std::unique_ptr<NeighbourSearch> search;
  };

  OrientedCandidates(const Exemplar& ex, int k, SearchKind kind);

  /// All candidates in subset order (refs only; no feature rows): the global index space of
  /// the level's UsageCounter and of Match::candidate.
  const CandidateSet& all() const { return all_; }
  const std::vector<Subset>& subsets() const { return subsets_; }
  /// The sector shift j of global candidate c.
  int shift(std::size_t c) const { return shift_[c]; }

 private:
  CandidateSet all_;
  std::vector<std::uint8_t> shift_;
  std::vector<Subset> subsets_;
};

/// The search of one synthesis level: the allowed pairs of each face, and the dispatch.
class OrientedSearch : public NeighbourSearch {
 public:
  /// `angle`: the field of the level (DirectionField::angle[k]), NaN: any orientation.
  OrientedSearch(const OrientedCandidates& cands, const HierarchyLevel& level, const std::vector<float>& angle,
                 int symmetry, double slack_deg);

  // candidates() (the base's): those of the subsets some face of the level may use, in subset
  // order (refs only). The global index space of the level's UsageCounter and of
  // Match::candidate: its c_min is the least count among candidates a face can choose (a grid
  // that no face's direction uses would hold it at 0 and void the penalty's pruning).

  /// The best allowed (candidate, rotation) of face q.face.
  Match find(const Query& q, const Penalty& p) const override;

  /// The pass hooks, forwarded to the used subsets' exact (or approximate) searches: each
  /// tracks its stretch of the level's counts (the pointer offset its queries' penalties carry),
  /// and hears of the rises of its own candidates. Results do not change (search_exact.h).
  void begin_pass(const UsageCounter& usage) override;
  void count_raised(std::size_t candidate) override;
  void end_pass() override;

  /// Mean over faces of the orientation error of their allowed pairs (degrees), and of the
  /// number of pairs (for stats and tests).
  double mean_error_deg() const { return mean_error_; }
  double mean_pairs() const;
  /// The allowed pairs of face f: (subset, rotation of the shifted rows).
  struct Pair {
    std::uint16_t subset;
    std::uint8_t rotation;
  };
  const Pair* pairs(Index f, int& count) const {
    count = static_cast<int>(start_[f + 1] - start_[f]);
    return pairs_.data() + start_[f];
  }

 private:
  const OrientedCandidates* c_;
  CandidateSet all_;
  std::vector<std::int64_t> offset_;  // per subset: first index in all_, -1 when no face uses it
  std::vector<std::int64_t> used_offset_;  // the used subsets' offsets, increasing
  std::vector<std::uint16_t> used_subset_;  // and their subsets
  std::vector<std::uint8_t> shift_;   // per index of all_
  std::vector<std::int64_t> start_;
  std::vector<Pair> pairs_;
  double mean_error_ = 0;
};

}  // namespace surftex
