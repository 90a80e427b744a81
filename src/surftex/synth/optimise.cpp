// Texture optimisation (Kwatra, Essa, Bobick & Kwatra 2005, section 2); see optimise.h.
#include "surftex/synth/optimise.h"

#include <cmath>

#include "surftex/core/rng.h"

namespace surftex {

double kwatra_weight(double d2, int values, double r) {
  // w_p = ||x_p - z_p||^(r - 2) (Kwatra et al. 2005, section 2, the re-weighted M-step), with
  // the norm clamped at one 8-bit code per value (RMS): an exact match must not take all weight.
  const double floor = static_cast<double>(values) / (255.0 * 255.0);
  return std::pow(std::max(d2, floor), 0.5 * (r - 2.0));
}

ProposalAverage::ProposalAverage(Index num_faces) : acc_(static_cast<std::size_t>(num_faces), {0, 0, 0, 0}) {}

namespace {
// f(synthesis face, proposed value) for the faces the match of face f covers.
template <class F>
void for_proposals(const Neighbourhoods& N, Index f, const RGB& centre, const float* feature, int rotation, F&& fn) {
  fn(f, centre[0], centre[1], centre[2]);
  const int p = N.size / 3;
  const Index* nb = N.of(f);
  for (int s = 0; s < 3; ++s)
    for (int i = 0; i < p; ++i) {
      // Rotation r compares query position ((s + r) % 3) p + i with candidate position s p + i.
      const Index g = nb[((s + rotation) % 3) * p + i];
      if (g == kNone) continue;
      const float* v = feature + 3 * (s * p + i);
      fn(g, v[0], v[1], v[2]);
    }
}
}  // namespace

void ProposalAverage::add(const Neighbourhoods& N, Index f, const RGB& centre, const float* feature, int rotation,
                          double w) {
  for_proposals(N, f, centre, feature, rotation, [&](Index g, float a, float b, float c) {
    std::array<double, 4>& x = acc_[static_cast<std::size_t>(g)];
    x[0] += w * a;
    x[1] += w * b;
    x[2] += w * c;
    x[3] += w;
  });
}

void ProposalAverage::write(FaceSignal& G) const {
  for (std::size_t g = 0; g < acc_.size(); ++g) {
    const std::array<double, 4>& x = acc_[g];
    if (!(x[3] > 0)) continue;
    for (int c = 0; c < 3; ++c) G[g][c] = static_cast<float>(x[c] / x[3]);
  }
}

double proposal_distance(const Neighbourhoods& N, const FaceSignal& G, Index f, const RGB& centre,
                         const float* feature, int rotation, int* values) {
  double d2 = 0;
  int n = 0;
  for_proposals(N, f, centre, feature, rotation, [&](Index g, float a, float b, float c) {
    const RGB& x = G[static_cast<std::size_t>(g)];
    const double da = x[0] - a, db = x[1] - b, dc = x[2] - c;
    d2 += da * da + db * db + dc * dc;
    n += 3;
  });
  if (values) *values = n;
  return d2;
}

void optimise_level(const LevelOptimisation& opt, NeighbourSearch& search, FaceSignal& G, Rng& rng,
                    OptimisationStats* stats) {
  const Neighbourhoods& N = *opt.N;
  const Index nf = static_cast<Index>(G.size());
  // The E-step's matches read a state that no commit changes (they only record), so no result
  // of the speculative pass can be invalidated by a value: its read sets are empty (one
  // missing position per face), and only the penalty's checks remain (matching_pass.h).
  Neighbourhoods no_reads;
  no_reads.size = 1;
  no_reads.table.assign(static_cast<std::size_t>(nf), kNone);
  std::vector<Match> match(static_cast<std::size_t>(nf));
  for (int it = 0; it < opt.iterations; ++it) {
    // E-step: z_p for every face's neighbourhood, against the values of the last M-step.
    MatchingPass e = *opt.pass;
    e.reads = &no_reads;
    e.progress = nullptr;
    e.commit = [&](Index f, const Match& m) { match[static_cast<std::size_t>(f)] = m; };
    UsageCounter usage(opt.C->size(), *opt.penalty);
    PassStats ps;
    run_matching_pass(e, rng.permutation(static_cast<std::size_t>(nf)), search, usage, &ps);
    // M-step: every face the weighted mean of the values proposed for it, the weights from the
    // distances to the values the E-step matched (x_p of Eq. 1 at this iteration).
    ProposalAverage avg(nf);
    double energy = 0;
    for (Index f = 0; f < nf; ++f) {
      const Match& m = match[static_cast<std::size_t>(f)];
      const RGB& centre = opt.value(m.candidate);
      const float* feature = opt.C->feature(static_cast<std::size_t>(m.candidate));
      int values = 0;
      const double d2 = proposal_distance(N, G, f, centre, feature, m.rotation, &values);
      energy += std::pow(d2, 0.5 * kKwatraExponent);
      avg.add(N, f, centre, feature, m.rotation, kwatra_weight(d2, values));
    }
    // The faces' sources, Laplacian children and choices: those of their own match.
    for (Index f = 0; f < nf; ++f) opt.pass->commit(f, match[static_cast<std::size_t>(f)]);
    if (!(opt.finish_with_copies && it + 1 == opt.iterations)) avg.write(G);
    if (stats) {
      stats->searches += ps.faces + ps.researched;
      stats->energy.push_back(energy);
      stats->counts = usage.counts();
    }
  }
}

}  // namespace surftex
