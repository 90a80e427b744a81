// Appearance-space neighbourhoods for `--method appearance` (beyond the paper; issue 21).
//
// Lefebvre & Hoppe 2006 ("Appearance-space texture synthesis", SIGGRAPH; sections 3 and 4)
// replace every exemplar pixel's colour by an appearance vector, the PCA projection of the
// colours of its 5 x 5 neighbourhood, synthesise exemplar coordinates, and compare
// neighbourhoods of the appearance vectors looked up at those coordinates: each entry then
// carries what lies around it, so a small neighbourhood sees whole elements (their figure 5:
// the same neighbourhood size keeps features that colour matching breaks).
//
// On face hierarchies (docs/method.md "Structure: appearance space"):
//  - the raw local vector of an analysis face f at level k is its own colour and, for every
//    position q of a sector of its ordered neighbourhood (12 faces at level 0, 36 above, as the
//    level's matching uses; a missing face counts as f's colour), the sector mean
//    (v_a + v_b + v_c) / 3 and the magnitude of the first sector harmonic
//    |v_a + w v_b + w^2 v_c| / 3, w = exp(2 pi i / 3), per channel. A turn by 120 degrees
//    permutes the sectors cyclically, which changes neither: the vector does not depend on the
//    face's frame (the paper's 60-degree rotations and a surface's arbitrary halfedge 0 stay
//    free; Lefebvre & Hoppe use a tangent frame instead, which an isotropic method has not);
//  - PCA over the level's candidates (both grids): the `dims` principal coordinates, scaled by
//    weight / sqrt(1 + 2p) so that weight 1 makes one appearance vector weigh about one
//    colour; a principal direction's sign is fixed by its largest entry (deterministic);
//  - a synthesis face stands for its source (coherence.h: the analysis face its value came
//    from, Lefebvre & Hoppe's synthesised coordinate) and its appearance vector is its
//    source's;
//  - the query of face f is the paper's colour neighbourhood (3 n values) followed by the
//    appearance vectors of f's 12 one-distant neighbours (sector-ordered, positions 0..3 of
//    each sector of the level's stencil: neighbourhood.cpp sorts the one-distant ring first);
//    the candidate features are the same for the candidate's own neighbours. A rotation is a
//    sector shift of both parts, the search is the paper's exact penalised search on the
//    longer vectors, and the output colour is still copied from the sample.
// A commit changes only the committed face's colour and source, both inside the level's
// neighbourhood of the faces that read it, so the speculative pass stays exact.
#pragma once

#include <vector>

#include "surftex/exemplar/exemplar.h"
#include "surftex/hierarchy/neighbourhood.h"
#include "surftex/synth/coherence.h"
#include "surftex/synth/search.h"

namespace surftex {

struct AppearanceOptions {
  int dims = 6;         ///< principal coordinates per face (a multiple of 3, at most 24)
  double weight = 1.0;  ///< scale of the appearance part against the colours (> 0)
  bool operator==(const AppearanceOptions&) const = default;
};

/// Faces of a sector that the appearance part of a neighbourhood reads (the one-distant ones).
inline constexpr int kAppearancePerSector = 4;

class AppearanceSpace {
 public:
  /// Level k of `ex`. Throws InvalidArgument for bad options.
  AppearanceSpace(const Exemplar& ex, int k, const AppearanceOptions& options);

  const AppearanceOptions& options() const { return opt_; }
  /// The appearance vector (options().dims floats) of analysis face `face` of grid `grid`.
  const float* of(std::int32_t grid, Index face) const {
    return desc_.data() + (static_cast<std::size_t>(grid) * na_ + face) * opt_.dims;
  }
  /// The exemplar's candidates of level k, same refs in the same order (so coherence.h's
  /// indices hold), each feature the colour neighbourhood then the appearance part.
  const CandidateSet& candidates() const { return cands_; }
  /// Share of the raw local vectors' variance kept by the principal coordinates.
  double kept_variance() const { return kept_; }

  /// The query of synthesis face f: the colours of N.of(f) in G, then the appearance vectors
  /// of the sources of its one-distant neighbours (a face without a source: a wild card).
  void build_query(const Neighbourhoods& N, const FaceSignal& G, const std::vector<Source>& src, Index f,
                   Query& q) const;

 private:
  AppearanceOptions opt_;
  int p_ = 0;                // faces per sector of the level's neighbourhood
  Index na_ = 0;             // analysis faces of the level
  std::vector<float> desc_;  // grids x na_ x dims
  CandidateSet cands_;
  double kept_ = 0;
};

}  // namespace surftex
