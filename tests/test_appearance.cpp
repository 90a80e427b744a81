// `--method appearance` (synth/appearance.h): appearance-space neighbourhoods (Lefebvre &
// Hoppe 2006) on top of the paper's pipeline. Exactness, determinism, the count penalty kept.
#include <gtest/gtest.h>

#include <omp.h>

#include <algorithm>
#include <cmath>

#include "surftex/core/error.h"
#include "surftex/eval/metrics.h"
#include "surftex/exemplar/exemplar.h"
#include "surftex/image/image.h"
#include "surftex/synth/appearance.h"
#include "surftex/synth/synthesize.h"
#include "surftex/synth/targets.h"
#include "test_util.h"

using namespace surftex;

namespace {

Image sample_of(const std::string& name, int& levels) {
  std::vector<std::string> warnings;
  return prepare_sample(load_image(test::data_file("textures/" + name)), levels, warnings);
}

struct Plane {
  Exemplar ex;
  FaceHierarchy target;
};

std::unique_ptr<Plane> plane_for(const Image& s, int K, int n) {
  ExemplarOptions eo;
  eo.levels = K;
  return std::unique_ptr<Plane>(new Plane{Exemplar(s, eo), plane_target(n, K)});
}

SynthesisResult synth(const Plane& p, const SynthesisOptions& opt, int threads, const PreparedSearches* prepared = nullptr) {
  const int saved = omp_get_max_threads();
  omp_set_num_threads(threads);
  const PyramidOps ops(p.target);
  SynthesisResult r = synthesize(p.ex, p.target, ops, opt, prepared);
  omp_set_num_threads(saved);
  return r;
}

double w1_of(const Plane& p, const SynthesisResult& r) {
  return 255.0 * histogram_w1(r.G.back(), p.target.finest().area, p.ex.face_values(p.ex.num_levels() - 1), {});
}

SynthesisOptions appearance_options() {
  SynthesisOptions opt;
  opt.method = Method::kAppearance;
  opt.coherence = 1.0;
  opt.passes = {2};
  opt.seed = 5;
  return opt;
}

}  // namespace

// A synthesis state that copies the sample face for face (every face its own source) gives
// every candidate's own feature as its query: the two sides are built alike.
TEST(Appearance, QueryOfACopiedSampleIsTheCandidate) {
  int K = 3;
  const Image s = sample_of("burlwood.png", K);
  const Exemplar ex(s, ExemplarOptions{.levels = K});
  for (int k : {0, K - 1}) {
    const AppearanceSpace app(ex, k, AppearanceOptions{});
    const CandidateSet& C = app.candidates();
    ASSERT_EQ(C.size(), ex.candidates(k).size());
    ASSERT_EQ(C.dim, ex.candidates(k).dim + 12 * app.options().dims);
    EXPECT_GT(app.kept_variance(), 0.5);
    EXPECT_LE(app.kept_variance(), 1.0 + 1e-9);
    for (int g = 0; g < ex.num_grids(); ++g) {
      const FaceSignal& G = ex.pyramid(g).G[k];
      std::vector<Source> src(G.size());
      for (Index f = 0; f < static_cast<Index>(G.size()); ++f) src[f] = {g, f};
      const auto search = make_search(SearchKind::kExact, C);
      int checked = 0;
      for (std::size_t c = 0; c < C.size(); c += std::max<std::size_t>(1, C.size() / 40)) {
        if (C.refs[c].grid != g) continue;
        Query q;
        app.build_query(ex.neighbourhoods(k), G, src, C.refs[c].face, q);
        ASSERT_EQ(q.dim, C.dim);
        EXPECT_FALSE(q.has_wildcards);
        for (int t = 0; t < C.dim; ++t) ASSERT_EQ(q.rotated[t], C.feature(c)[t]) << "level " << k << " t " << t;
        const Match m = search->find(q, Penalty{});
        EXPECT_EQ(m.raw, 0.f);
        ++checked;
      }
      EXPECT_GT(checked, 3);
    }
  }
}

// A rotation turns the colour part and the appearance part alike: in rotation r, each part's
// sector s holds rotation 0's sector (s + r) % 3 (the appearance vectors themselves are
// invariant under the turn, appearance.h, so a sector shift is all a rotation does to them).
TEST(Appearance, RotationsAreSectorShiftsOfBothParts) {
  int K = 3;
  const Image s = sample_of("burlwood.png", K);
  const Exemplar ex(s, ExemplarOptions{.levels = K});
  const int k = K - 1;
  const AppearanceSpace app(ex, k, AppearanceOptions{});
  const FaceSignal& G = ex.pyramid(0).G[k];
  std::vector<Source> src(G.size());
  for (Index f = 0; f < static_cast<Index>(G.size()); ++f) src[f] = {1, (f * 7) % static_cast<Index>(G.size())};
  const Index f = ex.candidates(k).refs[ex.candidates(k).size() / 2].face;
  Query q;
  app.build_query(ex.neighbourhoods(k), G, src, f, q);
  const int n = ex.neighbourhoods(k).size, p = n / 3, d = app.options().dims, a = 3 * n;
  for (int r = 1; r < 3; ++r)
    for (int sct = 0; sct < 3; ++sct) {
      const int from = (sct + r) % 3;
      for (int i = 0; i < 3 * p; ++i) ASSERT_EQ(q.rotated[r * q.dim + 3 * sct * p + i], q.rotated[3 * from * p + i]);
      for (int i = 0; i < 4 * d; ++i) ASSERT_EQ(q.rotated[r * q.dim + a + sct * 4 * d + i], q.rotated[a + from * 4 * d + i]);
    }
}

// The search stays exact: the accelerated search and the brute-force reference give the same
// bytes, on one thread and on two, with and without prepared searches; and it is not the paper.
TEST(Appearance, ExactEqualsBruteForceThreadsAndPrepared) {
  int K = 3;
  const Image s = sample_of("burlwood.png", K);
  const auto p = plane_for(s, K, 20);
  SynthesisOptions opt = appearance_options();
  const FaceSignal exact = synth(*p, opt, 2).G.back();
  EXPECT_EQ(exact, synth(*p, opt, 1).G.back());
  SynthesisOptions brute = opt;
  brute.search = SearchKind::kBrute;
  EXPECT_EQ(exact, synth(*p, brute, 1).G.back());
  const PreparedSearches prep = prepare_searches(p->ex, SearchKind::kExact, false, &opt.appearance);
  EXPECT_EQ(exact, synth(*p, opt, 2, &prep).G.back());
  SynthesisOptions paper = opt;
  paper.method = Method::kPaper;
  EXPECT_NE(exact, synth(*p, paper, 2).G.back());
  // Searches prepared for the paper's candidates, or other appearance options, are refused.
  const PreparedSearches plain = prepare_searches(p->ex, SearchKind::kExact);
  EXPECT_THROW(synth(*p, opt, 1, &plain), InvalidArgument);
  EXPECT_THROW(synth(*p, paper, 1, &prep), InvalidArgument);
  SynthesisOptions other = opt;
  other.appearance.weight = 2.0;
  EXPECT_THROW(synth(*p, other, 1, &prep), InvalidArgument);
}

// A 72-face (three-ring) neighbourhood at the coarsest level keeps the search exact and the
// result independent of the thread count.
TEST(Appearance, ThreeRingsAtLevelZeroExactAndDeterministic) {
  int K = 3;
  const Image s = sample_of("burlwood.png", K);
  ExemplarOptions eo;
  eo.levels = K;
  eo.neighbourhood_sizes = {72, 36, 36};
  const Plane p{Exemplar(s, eo), plane_target(20, K)};
  ASSERT_EQ(p.ex.candidates(0).neighbourhood, 72);
  SynthesisOptions opt = appearance_options();
  const FaceSignal exact = synth(p, opt, 2).G.back();
  EXPECT_EQ(exact, synth(p, opt, 1).G.back());
  SynthesisOptions brute = opt;
  brute.search = SearchKind::kBrute;
  EXPECT_EQ(exact, synth(p, brute, 1).G.back());
  EXPECT_THROW(resolve_neighbourhood_sizes({48}, 3), InvalidArgument);
}

// The count penalty still holds the colour histogram: W1 near the paper's, and clearly below
// the same method with the penalty off (sampling with replacement).
TEST(Appearance, CountPenaltyKeepsTheHistogram) {
  int K = 3;
  const Image s = sample_of("burlwood.png", K);
  const auto p = plane_for(s, K, 48);
  SynthesisOptions opt = appearance_options();
  const double w1 = w1_of(*p, synth(*p, opt, 2));
  SynthesisOptions paper;
  paper.seed = opt.seed;
  const double w1_paper = w1_of(*p, synth(*p, paper, 2));
  SynthesisOptions greedy = opt;
  greedy.penalty_base = 1.0;
  const double w1_greedy = w1_of(*p, synth(*p, greedy, 2));
  std::printf("W1: appearance %.2f, paper %.2f, appearance without penalty %.2f\n", w1, w1_paper, w1_greedy);
  EXPECT_LT(w1, w1_paper + 1.5);
  EXPECT_LT(w1, 6.0);
  EXPECT_LT(w1, w1_greedy);
}

TEST(Appearance, BadOptionsAreRefused) {
  int K = 3;
  const Image s = sample_of("burlwood.png", K);
  const auto p = plane_for(s, K, 16);
  for (int dims : {0, 4, 27}) {
    SynthesisOptions opt = appearance_options();
    opt.appearance.dims = dims;
    EXPECT_THROW(synth(*p, opt, 1), InvalidArgument) << dims;
  }
  for (double w : {0.0, -1.0, std::nan("")}) {
    SynthesisOptions opt = appearance_options();
    opt.appearance.weight = w;
    EXPECT_THROW(synth(*p, opt, 1), InvalidArgument) << w;
  }
  EXPECT_EQ(parse_method("appearance"), Method::kAppearance);
  EXPECT_EQ(to_string(Method::kAppearance), "appearance");
}
