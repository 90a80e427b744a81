// Coherent candidates for the approximate search (`--search approx`): k-coherence
// (Ashikhmin 2001; Tong et al. 2002) carried over to face hierarchies.
//
// Every synthesis face keeps the analysis face its value stands for, its source: after the
// inverse-Laplacian step of level k (Eq. 9) a face's source is the analysis child whose
// Laplacian value was copied to it (its parent's match at level k-1, turned by the matched
// rotation); once matched in the pass, the match itself. Face f matched to analysis face B at
// rotation r sees, at its neighbourhood position t = ((s + r) % 3) p + i, what B sees at
// position s p + i (search.h). If f's neighbour g at position t stands for analysis face A and
// the texture is coherent there, B is the face that has A at position s p + i: B =
// inv[s p + i][A]. The coherent set of f is that face for every neighbour and every rotation,
// plus f's own source, restricted to the candidates: about 3 x 36 + 1 faces instead of all
// ~57,000 of a 128 px sample. The search then takes the best of them with the reference's
// penalised distance (NeighbourSearch::find_among, search.h).
#pragma once

#include <cstdint>
#include <vector>

#include "surftex/exemplar/exemplar.h"
#include "surftex/hierarchy/neighbourhood.h"

namespace surftex {

/// What a synthesis face's value stands for: an analysis face of one grid (grid -1: none).
struct Source {
  std::int32_t grid = -1;
  Index face = kNone;
};

class CoherenceTable {
 public:
  /// For analysis level k of `ex` and its candidates (ex.candidates(k), whose indices the
  /// candidates() lists hold). Throws InvalidArgument for a level `ex` does not have.
  CoherenceTable(const Exemplar& ex, int k);

  /// Replaces `out` with the candidates coherent with the sources of f and of its neighbours
  /// N.of(f) (N: the synthesis neighbourhoods of the level, of the sample's size), sorted and
  /// without repeats. Empty when no source maps to a candidate.
  void candidates(const Neighbourhoods& N, const std::vector<Source>& src, Index f,
                  std::vector<std::int64_t>& out) const;

 private:
  int n_ = 0, p_ = 0;            // neighbourhood size, faces per sector
  Index na_ = 0;                 // analysis faces of the level
  std::vector<Index> inv_;       // inv_[t * na_ + A] = B with N(B)[t] = A, or kNone
  std::vector<std::int32_t> cand_;  // cand_[grid * na_ + face]: candidate index or -1
};

}  // namespace surftex
