// Texture optimisation on a face hierarchy (`--optimise N`; beyond the paper, issue 21).
//
// Kwatra, Essa, Bobick & Kwatra 2005, "Texture Optimization for Example-based Synthesis"
// (SIGGRAPH; section 2, Eqs. 1-3) define the texture energy
//     E(x) = sum over p in X+ of || x_p - z_p ||^r,   r = 0.8,
// over a set X+ of neighbourhoods x_p of the output, z_p the sample neighbourhood nearest to
// x_p, and minimise it by alternating
//  - the E-step: for every p, z_p = the nearest sample neighbourhood of the current x_p;
//  - the M-step: with z fixed, x = the minimiser of the re-weighted quadratic energy
//    sum_p w_p || x_p - z_p ||^2, w_p = || x_p - z_p ||^(r - 2) (iteratively re-weighted least
//    squares for the robust norm): each output value is the weighted mean of the values that
//    the z_p of all neighbourhoods covering it propose for it.
//
// On a face hierarchy (docs/method.md "Structure: texture optimisation"):
//  - X+ is every face's neighbourhood: the face itself and its ordered neighbourhood N.of(f) of
//    the level (Kwatra use neighbourhoods w/4 apart on a pixel grid; a face grid has no such
//    sub-lattice that is the same on a surface, and the E-step is a matching pass anyway);
//  - the E-step is a matching pass of the level's own search, with every option the level's
//    passes use (exact search, the three rotations, the count penalty, the coherence bias,
//    appearance space), run against a state that stays fixed during the step (a Jacobi step:
//    the matches do not write the values, so the step is the same for every visiting order up
//    to the penalty, whose counts start at zero as in any pass);
//  - the match of f, candidate A at rotation r, proposes the sample's level-k value of A for f
//    and, for the synthesis position ((s + r) % 3) p + i of N.of(f), the value of A's
//    position s p + i (search.h's rotation rule);
//  - the levels store Gaussian values G_S[k] and the Laplacian children L_S[k+1] that the
//    matches copy (synthesize.cpp, Eq. 9). The neighbourhoods compare G values, so the M-step
//    averages G_S[k]; the children each face passes on stay those of its own last match, as in
//    the paper's pass (averaging detail bands from unrelated sources would blur the next
//    level). Each face's source (coherence.h) is likewise its own last match.
//  - the finest level's values are the texture: after its last E-step they are its matches'
//    sample values (LevelOptimisation::finish_with_copies), not the M-step's means, which
//    are smoother than the sample (their histogram narrower);
//  - || x_p - z_p ||^2 sums over the covered faces and channels; it is clamped below at one
//    8-bit code per value so that an exact match's weight stays finite.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <vector>

#include "surftex/exemplar/exemplar.h"
#include "surftex/hierarchy/neighbourhood.h"
#include "surftex/synth/matching_pass.h"
#include "surftex/synth/search.h"

namespace surftex {

class Rng;

/// Kwatra et al.'s robust exponent r (section 2: "we use r = 0.8").
inline constexpr double kKwatraExponent = 0.8;

/// The M-step weight of a neighbourhood of `values` floats at squared distance d2 from its
/// match: max(d2, values / 255^2)^((r - 2) / 2).
double kwatra_weight(double d2, int values, double r = kKwatraExponent);

/// The weighted sums of the values proposed for each face of a level (the M-step).
class ProposalAverage {
 public:
  explicit ProposalAverage(Index num_faces);
  /// The proposals of face f's match: `centre` for f, and for N.of(f)[((s + r) % 3) p + i] the
  /// colour at position s p + i of `feature` (the candidate's vector; its first 3 N.size floats
  /// are colours), each with weight w.
  void add(const Neighbourhoods& N, Index f, const RGB& centre, const float* feature, int rotation, double w);
  /// Every face with a proposal gets their weighted mean; the others keep their value.
  void write(FaceSignal& G) const;

 private:
  std::vector<std::array<double, 4>> acc_;  // sum of w v per channel, sum of w
};

/// || x_p - z_p ||^2 of face f's match: the squared differences between G's values of f and of
/// N.of(f) and the values the match proposes for them (missing faces left out), and the number
/// of values compared.
double proposal_distance(const Neighbourhoods& N, const FaceSignal& G, Index f, const RGB& centre,
                         const float* feature, int rotation, int* values = nullptr);

/// One level's optimisation, after its matching passes.
struct LevelOptimisation {
  int iterations = 0;
  const Neighbourhoods* N = nullptr;  ///< the level's neighbourhoods
  const CandidateSet* C = nullptr;    ///< the candidates the search holds
  /// The level-k sample value of candidate c (the value a match writes for its face).
  std::function<const RGB&(std::int64_t c)> value;
  /// The pass the E-step repeats: its build_query, candidates_of and coherence_factor are
  /// used as they are; its commit is applied, in face order, to every face's final match
  /// (sources, Laplacian children, recorded choice) before the M-step writes the values.
  const MatchingPass* pass = nullptr;
  const std::vector<double>* penalty = nullptr;  ///< the count penalty's table
  /// After the last E-step, keep the values its matches' commits wrote (each face its match's
  /// sample value) instead of the M-step's means. The finest level does: its values are the
  /// texture, and means of several proposals are smoother than the sample (measured on gravel,
  /// appk72x2, seed 3, `--optimise 2`: W1 7.8 with the means, 6.3 with the copies, against
  /// 5.1 without optimisation), while the coarse levels' means only steer the matching.
  bool finish_with_copies = false;
};

struct OptimisationStats {
  std::int64_t searches = 0;         ///< E-step searches, speculative re-searches included
  std::vector<double> energy;        ///< sum of || x_p - z_p ||^r at each E-step
  std::vector<std::uint32_t> counts;  ///< the last E-step's choice counts
};

/// Runs `iterations` E/M steps on G (the level's values). Each E-step visits the faces in an
/// order drawn from `rng`. Deterministic; the output does not depend on the number of threads.
void optimise_level(const LevelOptimisation& opt, NeighbourSearch& search, FaceSignal& G, Rng& rng,
                    OptimisationStats* stats = nullptr);

}  // namespace surftex
