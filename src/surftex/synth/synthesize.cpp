#include "surftex/synth/synthesize.h"

#include <chrono>
#include <cmath>

#include "surftex/core/error.h"
#include "surftex/core/rng.h"
#include "surftex/synth/matching_pass.h"

namespace surftex {

Method parse_method(const std::string& name) {
  if (name == "paper") return Method::kPaper;
  throw InvalidArgument("unknown method '" + name + "': use paper");
}

std::string to_string(Method m) {
  switch (m) {
    case Method::kPaper: return "paper";
  }
  return "?";
}

namespace {

// The synthesis neighbourhood of face f in the three rotations (sector shifts).
void build_query(const Neighbourhoods& N, const FaceSignal& G, Index f, Query& q) {
  const int n = N.size, p = n / 3, dim = 3 * n;
  q.dim = dim;
  q.rotated.assign(3 * dim, 0.f);
  q.weight.assign(3 * dim, 0.f);
  q.has_wildcards = false;
  const Index* nb = N.of(f);
  for (int r = 0; r < 3; ++r) {
    float* v = q.rotated.data() + r * dim;
    float* w = q.weight.data() + r * dim;
    for (int s = 0; s < 3; ++s)
      for (int i = 0; i < p; ++i) {
        const Index face = nb[((s + r) % 3) * p + i];  // query sector (s + r) faces analysis sector s
        const int t = s * p + i;
        if (face == kNone) {
          q.has_wildcards = true;
          continue;
        }
        for (int c = 0; c < 3; ++c) {
          v[3 * t + c] = G[face][c];
          w[3 * t + c] = 1.f;
        }
      }
  }
}

// Copies the four Laplacian children of analysis face `a` to those of synthesis face `s`,
// turned by the matched rotation: synthesis corner (i + r) % 3 takes analysis corner i.
void copy_children(const FaceSignal& from, Index a, FaceSignal& to, Index s, int r) {
  to[child_centre(s)] = from[child_centre(a)];
  for (int i = 0; i < 3; ++i) to[child_corner(s, (i + r) % 3)] = from[child_corner(a, i)];
}

}  // namespace

SynthesisResult synthesize(const Exemplar& ex, const FaceHierarchy& target, const PyramidOps& ops,
                           const SynthesisOptions& opt) {
  const int K = target.num_levels();
  if (ex.num_levels() != K)
    throw InvalidArgument("the sample has " + std::to_string(ex.num_levels()) + " levels and the surface " +
                          std::to_string(K) + ": they must agree");
  if (opt.passes < 1) throw InvalidArgument("passes must be at least 1");
  if (!(opt.penalty_base >= 1.0) || !std::isfinite(opt.penalty_base))
    throw InvalidArgument("penalty base must be a finite number >= 1 (1 turns the penalty off)");

  Rng rng(opt.seed);
  SynthesisResult R;
  R.G.resize(K);
  R.levels.resize(K);
  std::vector<FaceSignal> L(K);  // L_S[k], filled by the copies made at level k-1
  const std::vector<double> table = penalty_table(opt.penalty_base);

  for (int k = 0; k < K; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    const HierarchyLevel& level = target.level(k);
    const Index nf = level.num_faces();
    const CandidateSet& C = ex.candidates(k);
    FaceSignal& G = R.G[k];
    if (k == 0) {
      // Level 0 starts from random analysis values (section 5): any face of either grid.
      const Index na = ex.grid().level(0).num_faces();
      G.resize(nf);
      for (Index f = 0; f < nf; ++f) {
        const auto g = static_cast<std::int32_t>(rng.below(ex.num_grids()));
        G[f] = ex.pyramid(g).G[0][static_cast<Index>(rng.below(na))];
      }
    } else {
      // G_S[k] = L_S[k] + project(G_S[k-1])   (Eq. 9)
      G = ops.project(k, R.G[k - 1]);
      for (Index f = 0; f < nf; ++f)
        for (int c = 0; c < 3; ++c) G[f][c] += L[k][f][c];
      FaceSignal().swap(L[k]);
    }
    if (k + 1 < K) L[k + 1].assign(target.level(k + 1).num_faces(), RGB{0.f, 0.f, 0.f});

    const Neighbourhoods N = build_neighbourhoods(level.conn, nf, ex.neighbourhood_sizes()[k]);
    const std::unique_ptr<NeighbourSearch> search = make_search(opt.search, C);
    UsageCounter usage(C.size(), table);
    LevelRecord& rec = R.levels[k];
    if (opt.keep_choices) rec.choice.assign(nf, -1);
    MatchingPass mp;
    mp.reads = &N;
    mp.build_query = [&](Index f, Query& q) { build_query(N, G, f, q); };
    mp.commit = [&](Index f, const Match& m) {
      const CandidateRef& a = C.refs[m.candidate];
      G[f] = ex.value(k, a);
      if (k + 1 < K) copy_children(ex.pyramid(a.grid).L[k + 1], a.face, L[k + 1], f, m.rotation);
      if (opt.keep_choices) rec.choice[f] = m.candidate;
    };
    mp.progress_every = opt.progress_every;
    for (int pass = 0; pass < opt.passes; ++pass) {
      if (opt.progress)
        mp.progress = [&, pass](std::int64_t done) {
          opt.progress({k, K, done + static_cast<std::int64_t>(pass) * nf, static_cast<std::int64_t>(nf) * opt.passes, pass, opt.passes});
        };
      run_matching_pass(mp, rng.permutation(nf), *search, usage);
    }
    if (opt.keep_choices) rec.counts = usage.counts();
    rec.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (opt.progress)
      opt.progress({k, K, static_cast<std::int64_t>(nf) * opt.passes, static_cast<std::int64_t>(nf) * opt.passes, opt.passes - 1, opt.passes});
  }
  return R;
}

}  // namespace surftex
