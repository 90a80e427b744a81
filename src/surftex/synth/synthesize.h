// Coarse-to-fine texture synthesis on a face hierarchy (paper section 5, Algorithms 1 and 2,
// as docs/method.md rules), and the baselines the paper compares against, sharing the
// hierarchy, pyramids, neighbourhoods and search (only what differs is written per method).
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "surftex/exemplar/exemplar.h"
#include "surftex/synth/appearance.h"
#include "surftex/synth/direction_field.h"
#include "surftex/synth/oriented_search.h"
#include "surftex/synth/search.h"

namespace surftex {

enum class Method {
  /// The paper: level 0 from random values, level k > 0 from one inverse-Laplacian step
  /// (Eq. 9); one pass of count-penalised single-level matching per level; the matched face's
  /// four Laplacian children are copied (turned by the matched rotation).
  kPaper,
  /// The paper's pipeline with the penalty off: sampling with replacement (Efros & Leung).
  kGreedy,
  /// Each analysis face used at most once per level while unused ones remain (section 5.1's
  /// speckling case): infinite penalty above the least count.
  kNoReplacement,
  /// The paper's penalised matching with Wei & Levoy's initialisation: every level starts
  /// from random analysis values of that level, no Laplacian step (isolates claim (b)).
  kRandomInit,
  /// Wei & Levoy 2001 on surfaces (section 2.2): per level, random initialisation, one pass of
  /// two-level matching (level k and the parents at level k-1), one pass of single-level
  /// matching, greedy (sampling with replacement).
  kWeiLevoy,
  /// No synthesis: the sample tiled along the three axis projections and blended by the face
  /// normal (what artists use instead). The sample's texel matches a finest face, as in
  /// synthesis.
  kTriplanar,
  /// Beyond the paper (issue 21): the paper's pipeline, each query and candidate extended by
  /// the appearance vectors of the one-distant neighbours' sources (appearance.h; Lefebvre &
  /// Hoppe 2006). Combines with `coherence` and `passes`.
  kAppearance,
};
Method parse_method(const std::string& name);  ///< paper, greedy, no-replacement, random-init, wei-levoy, triplanar, appearance
std::string to_string(Method m);
const std::vector<std::string>& method_names();

struct ProgressEvent {
  int level = 0, levels = 0;
  std::int64_t done = 0, total = 0;  ///< faces matched at this level so far / in all
  int pass = 0, passes = 0;
};
using ProgressCallback = std::function<void(const ProgressEvent&)>;

struct SynthesisOptions {
  /// The paper here; SynthJob (and the CLI) default to kAppearance (pipeline/job.h).
  Method method = Method::kPaper;
  /// Matching passes: one value for every level, or one per level; empty: the method's
  /// default (method_defaults: the paper one, appearance two at the two coarsest levels). Extra
  /// passes buy structure at the coarse levels, where the elements are placed, and cost most
  /// at the finest, which holds 3/4 of the faces. Wei & Levoy's two passes are its own.
  std::vector<int> passes;
  /// Texture optimisation (optimise.h; Kwatra et al. 2005): E/M iterations per level after
  /// its matching passes (every face's neighbourhood matched, then every face the robustly
  /// weighted mean of what the matches covering it propose; the finest level keeps its last
  /// matches' sample values). One value for every level or one per level; empty or 0: off.
  std::vector<int> optimise;
  /// The count penalty multiplies the Euclidean distance by base^(c[j] - c_min); 1 turns it off.
  double penalty_base = 2.0;
  std::uint64_t seed = 0;
  SearchKind search = SearchKind::kExact;
  /// SearchKind::kApprox only: from this level on (never below 1) a face chooses among its
  /// coherent candidates (coherence.h: what its neighbours' sources predict, ~100 faces)
  /// instead of all; the levels below get the (1 + e)-approximate full search. Decision: 1,
  /// all but the coarsest, the fastest; K - 1 keeps the coarse levels' structure closer to
  /// the exact result at more time (docs/search.md, "Approximate search").
  int coherent_from_level = 1;
  /// The coherence bias kappa (Hertzmann et al. 2001; Ashikhmin 2001), 0: off (the paper).
  /// From level 1 on, a face takes the best of its coherent candidates (coherence.h) unless the
  /// best overall is closer by more than (1 + 2^(k - (K-1)) kappa)^2 in squared distance.
  /// Keeps elements whole (docs/method.md "Structure"); the search stays exact. Unset: the
  /// method's default (method_defaults: 0 for the paper, 0.25 for appearance).
  std::optional<double> coherence;
  /// How kappa changes over the levels: level k uses kappa 2^(slope (k - (K-1))). 1 (the
  /// default): halved per level towards the coarse ones (Hertzmann et al. 2001); 0: the same
  /// at every level; -1: doubled per level towards the coarse ones, where the elements' layout
  /// is decided. In [-2, 2]. Unset: the method's default (1; appearance: 0).
  std::optional<double> coherence_slope;
  /// Called every `progress_every` faces and at the end of each level (from the calling thread).
  ProgressCallback progress;
  std::int64_t progress_every = 2048;
  /// Keep per-level choices and counts in the result (for `eval` reuse statistics).
  bool keep_choices = true;
  /// Triplanar only: exponent of the normal blend weights |n_axis|^sharpness.
  double triplanar_sharpness = 4.0;
  /// Oriented synthesis (docs/direction.md): the direction field's source and the sample's
  /// symmetry. kNone (the default): isotropic, as the paper. Otherwise the exemplar must have
  /// been built with ExemplarOptions::grid_angles (direction_grid_angles), and each face only
  /// matches the (candidate, rotation) pairs whose orientation is within
  /// `orientation_slack_deg` of the best one the grids offer.
  DirectionSpec direction;
  double orientation_slack_deg = 2.0;
  /// Method::kAppearance only: the appearance vectors' size and weight (appearance.h).
  AppearanceOptions appearance;
};

/// The grid angles an exemplar needs for oriented synthesis with `spec`: four grids 15 degrees
/// apart (any direction within 7.5 degrees; the lattice and the three rotations give the rest
/// of the circle), or for a plane's fixed angle the one grid that offers it exactly.
std::vector<double> direction_grid_angles(const DirectionSpec& spec);

/// What a method's options default to at K levels, where SynthesisOptions (passes, coherence,
/// coherence_slope) and SynthJob (neighbourhood sizes) leave them unset. Chosen by measurement
/// (issue 21; docs/method.md "Defaults"): the paper's own values (one pass, no coherence bias,
/// 12 faces at level 0 and 36 above) for every method but appearance, which gets two passes and
/// three-ring neighbourhoods (72) at the two coarsest levels, where the elements are laid out,
/// one pass and two rings (36) above, and kappa 0.25 at every level (slope 0): a larger kappa
/// at the finest levels adds speckle (spectrum error 0.36 -> 0.61 on granite with kappa 1).
struct MethodDefaults {
  std::vector<int> passes;         ///< per level
  std::vector<int> neighbourhood;  ///< faces per neighbourhood, per level
  double coherence = 0, coherence_slope = 1;
};
/// `base_rows`: rows of the sample grid's coarsest level (sample size / 2^(K-1)); three rings
/// need at least kMinRowsForThreeRings of them, fewer get the paper's sizes.
MethodDefaults method_defaults(Method m, int levels, int base_rows);
constexpr int kMinRowsForThreeRings = 8;
/// `o` with its unset options (passes, coherence, coherence_slope) set to the method's defaults
/// (passes: one value where all levels have the same).
SynthesisOptions with_method_defaults(SynthesisOptions o, int levels);

/// Refuses (InvalidArgument) what oriented synthesis (`o.direction` enabled) cannot do: the
/// methods triplanar, wei-levoy, no-replacement and appearance, and texture optimisation. The
/// job checks it before any work, synthesize() again for its own callers.
void check_oriented_options(const SynthesisOptions& o);

/// A per-level option (`SynthesisOptions::passes`, `optimise`): one value for every level or
/// one per level. Its value at level k; `fallback` where the list is empty.
int level_value(const std::vector<int>& values, int k, int fallback);
/// Refuses (InvalidArgument) a per-level list whose length is neither 1 nor `levels` (0 only
/// where `may_be_empty`) or with a value outside [lo, hi]. The messages name `flag`, e.g.
/// "--passes: give one per level (4) or one for all", "--passes must be between 1 and 16".
void check_level_values(const std::vector<int>& values, int levels, int lo, int hi, const std::string& flag,
                        bool may_be_empty);

struct LevelRecord {
  std::vector<std::int64_t> choice;   ///< chosen candidate per synthesis face (last pass)
  std::vector<std::uint32_t> counts;  ///< times each candidate was chosen (last pass)
  std::size_t candidates = 0;         ///< candidates of the last pass
  /// Oriented synthesis: mean orientation error of the faces' allowed pairs (degrees) and
  /// mean number of allowed (subset, rotation) pairs per face; NaN when isotropic.
  double orientation_error_deg = std::numeric_limits<double>::quiet_NaN();
  double orientation_pairs = std::numeric_limits<double>::quiet_NaN();
  double seconds = 0;
  /// Neighbourhood searches of the level's passes: one per face and pass, plus the
  /// speculative results searched again (PassStats::researched).
  std::int64_t searches = 0;
};

struct SynthesisResult {
  std::vector<FaceSignal> G;  ///< G_S[k] for every level; G.back() is the texture
  std::vector<LevelRecord> levels;
};

/// The search structures of the exemplar's levels (make_search on exemplar.candidates(k)),
/// built before the synthesis: they depend on the exemplar alone, so a caller can build them
/// while it remeshes the surface (the job does, on a second thread). Holds pointers into the
/// exemplar, which must outlive it.
struct PreparedSearches {
  const Exemplar* exemplar = nullptr;
  SearchKind kind = SearchKind::kExact;
  std::vector<std::unique_ptr<NeighbourSearch>> level;  ///< one per level
  /// Oriented synthesis: the subsets and searches of each level (instead of `level`).
  std::vector<std::unique_ptr<OrientedCandidates>> oriented;
  /// Method::kAppearance: each level's appearance space, whose candidates `level` searches.
  std::vector<std::unique_ptr<AppearanceSpace>> appearance;
};
/// `appearance` (optional): prepare for Method::kAppearance with these options.
PreparedSearches prepare_searches(const Exemplar& exemplar, SearchKind kind, bool oriented = false,
                                  const AppearanceOptions* appearance = nullptr);

/// Synthesises a texture on `target` (K levels, the exemplar's K) from `exemplar`.
/// `target_ops` are the pyramid operators of `target`. Deterministic for a given seed.
/// `prepared` (optional, from prepare_searches for this exemplar and options.search) saves
/// building each level's search structure; the result is the same with or without it.
/// Throws InvalidArgument when the levels disagree, an option is out of range, or `prepared`
/// belongs to another exemplar or search kind.
SynthesisResult synthesize(const Exemplar& exemplar, const FaceHierarchy& target, const PyramidOps& target_ops,
                           const SynthesisOptions& options, const PreparedSearches* prepared = nullptr);

}  // namespace surftex
