// The paper's synthesis (section 5) and its baselines, on planes and meshes.
#include <gtest/gtest.h>

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "surftex/core/error.h"
#include "surftex/eval/metrics.h"
#include "surftex/eval/synth_stats.h"
#include "surftex/exemplar/exemplar.h"
#include "surftex/image/image.h"
#include "surftex/pipeline/job.h"
#include "surftex/synth/synthesize.h"
#include "surftex/synth/targets.h"
#include "test_util.h"

using namespace surftex;

namespace {

struct Run {
  Exemplar ex;
  FaceHierarchy plane;
  SynthesisResult result;
};

Image sample_of(const std::string& name, int& levels) {
  std::vector<std::string> warnings;
  return prepare_sample(load_image(test::data_file("textures/" + name)), levels, warnings);
}

std::unique_ptr<Run> run_plane(const Image& sample, int levels, int n, SynthesisOptions opt) {
  ExemplarOptions eo;
  eo.levels = levels;
  auto r = std::unique_ptr<Run>(new Run{Exemplar(sample, eo), plane_target(n, levels), {}});
  const PyramidOps ops(r->plane);
  r->result = synthesize(r->ex, r->plane, ops, opt);
  return r;
}

double w1_of(const Run& r) {
  return 255.0 * histogram_w1(r.result.G.back(), r.plane.finest().area, r.ex.face_values(r.ex.num_levels() - 1), {});
}

}  // namespace

TEST(Synthesis, ConstantSampleGivesConstantOutput) {
  Image img(24, 24, RGB{0.2f, 0.5f, 0.7f});
  for (Method m : {Method::kPaper, Method::kWeiLevoy, Method::kTriplanar}) {
    SynthesisOptions opt;
    opt.method = m;
    const auto r = run_plane(img, 3, 16, opt);
    for (const FaceSignal& G : r->result.G)
      for (const RGB& v : G)
        for (int c = 0; c < 3; ++c) ASSERT_NEAR(v[c], img.pixels[0][c], 1e-6) << to_string(m);
  }
}

TEST(Synthesis, OutputStaysWithinSampleRange) {
  int K = 3;
  const Image s = sample_of("granite.png", K);
  const auto r = run_plane(s, K, 40, SynthesisOptions{});
  float lo[3] = {1, 1, 1}, hi[3] = {0, 0, 0};
  for (const RGB& p : s.pixels)
    for (int c = 0; c < 3; ++c) lo[c] = std::min(lo[c], p[c]), hi[c] = std::max(hi[c], p[c]);
  for (const RGB& v : r->result.G.back())
    for (int c = 0; c < 3; ++c) {
      ASSERT_GE(v[c], lo[c] - 1e-5f);
      ASSERT_LE(v[c], hi[c] + 1e-5f);
    }
}

TEST(Synthesis, SameSeedSameOutputOtherSeedDifferent) {
  int K = 3;
  const Image s = sample_of("burlwood.png", K);
  SynthesisOptions opt;
  opt.seed = 7;
  const auto a = run_plane(s, K, 32, opt);
  const auto b = run_plane(s, K, 32, opt);
  opt.seed = 8;
  const auto c = run_plane(s, K, 32, opt);
  EXPECT_EQ(a->result.G.back(), b->result.G.back());
  EXPECT_NE(a->result.G.back(), c->result.G.back());
}

TEST(Synthesis, PenaltyKeepsHistogramOnRealTextures) {
  // Paper section 3.2: the count penalty keeps the sample's first-order statistics. It can
  // only do so once the output has more faces than the sample has candidates (c_min > 0):
  // a 64 x 64 plane from a 64 px sample (7,936 faces, 9,936 candidates) gave W1 5.8 on
  // granite, a 128 x 128 one (30,208 faces) 2.9. So the planes here are 128 x 128.
  for (const char* name : {"burlwood.png", "granite.png", "bark.png"}) {
    int K = 4;
    const Image s = sample_of(name, K);
    ASSERT_EQ(K, 4);
    const auto r = run_plane(s, K, 128, SynthesisOptions{});
    ASSERT_GT(static_cast<std::size_t>(r->plane.finest().num_faces()), r->ex.candidates(K - 1).size());
    const double w1 = w1_of(*r);
    EXPECT_LE(w1, 4.0) << name;
    RecordProperty(name, std::to_string(w1));
  }
}

TEST(Synthesis, PenaltyBeatsGreedyOnHistogram) {
  int K = 3;
  const Image s = sample_of("burlwood.png", K);
  SynthesisOptions paper, greedy;
  greedy.method = Method::kGreedy;
  const double wp = w1_of(*run_plane(s, K, 64, paper));
  const double wg = w1_of(*run_plane(s, K, 64, greedy));
  EXPECT_LT(wp, wg);
}

TEST(Synthesis, EveryMethodGivesTheRequestedSizeAndDiffers) {
  int K = 3;
  const Image s = sample_of("granite.png", K);
  std::map<std::string, FaceSignal> out;
  for (const std::string& name : method_names()) {
    SynthesisOptions opt;
    opt.method = parse_method(name);
    opt.seed = 3;
    const auto r = run_plane(s, K, 32, opt);
    ASSERT_EQ(r->result.G.size(), 3u);
    for (int k = 0; k < K; ++k) ASSERT_EQ(r->result.G[k].size(), static_cast<std::size_t>(r->plane.level(k).num_faces()));
    out[name] = r->result.G.back();
  }
  EXPECT_NE(out["paper"], out["greedy"]);
  EXPECT_NE(out["paper"], out["wei-levoy"]);
  EXPECT_NE(out["paper"], out["random-init"]);
  EXPECT_NE(out["paper"], out["no-replacement"]);
  EXPECT_NE(out["greedy"], out["wei-levoy"]);
}

TEST(Synthesis, NoReplacementUsesEachFaceOnce) {
  int K = 3;
  const Image s = sample_of("granite.png", K);
  SynthesisOptions opt;
  opt.method = Method::kNoReplacement;
  // A 16 px plane has fewer faces at every level than the 64 px sample has candidates.
  const auto r = run_plane(s, K, 16, opt);
  for (int k = 0; k < K; ++k) {
    ASSERT_LE(static_cast<std::size_t>(r->plane.level(k).num_faces()), r->ex.candidates(k).size()) << k;
    const auto& counts = r->result.levels[k].counts;
    EXPECT_LE(*std::max_element(counts.begin(), counts.end()), 1u) << "level " << k;
    std::set<std::int64_t> distinct(r->result.levels[k].choice.begin(), r->result.levels[k].choice.end());
    EXPECT_EQ(distinct.size(), r->result.levels[k].choice.size());
  }
}

TEST(Synthesis, PrepareSampleMakesAnyImageValid) {
  std::vector<std::string> warnings;
  int K = 4;
  const Image odd(100, 70, RGB{0.5f, 0.5f, 0.5f});
  const Image s = prepare_sample(odd, K, warnings);
  EXPECT_EQ(K, 4);
  EXPECT_EQ(s.width, s.height);
  EXPECT_EQ(s.width % 8, 0);
  EXPECT_EQ(s.width, 72);  // 70 rounds to 9 * 8
  EXPECT_EQ(warnings.size(), 2u);
  // Too small for 4 levels: levels lowered, with a warning.
  warnings.clear();
  K = 4;
  const Image small(14, 14, RGB{0, 0, 0});
  const Image t = prepare_sample(small, K, warnings);
  EXPECT_EQ(K, 3);
  EXPECT_EQ(t.width, 16);  // 14 / 4 = 3.5 rounds to r = 4
  // Too small even for one level: refused, naming the smallest size.
  warnings.clear();
  K = 2;
  try {
    prepare_sample(Image(2, 2), K, warnings, 2);
    FAIL() << "expected a refusal";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("6 px"), std::string::npos) << e.what();
  }
}

// prepare_searches (what the job builds while it remeshes) gives the same output as the
// structures synthesize builds itself, with one and two passes (the second reuses the first's
// structure, whose count tracking the first pass ended), also when used a second time, and is
// refused for another exemplar or search kind.
TEST(Synthesis, PreparedSearchesGiveTheSameOutput) {
  int K = 3;
  const Image s = sample_of("burlwood.png", K);
  ExemplarOptions eo;
  eo.levels = K;
  const Exemplar ex(s, eo);
  const FaceHierarchy plane = plane_target(24, K);
  const PyramidOps ops(plane);
  for (SearchKind kind : {SearchKind::kExact, SearchKind::kApprox}) {  // (the brute force holds no state)
    for (int passes : {1, 2}) {
      SynthesisOptions opt;
      opt.seed = 3;
      opt.search = kind;
      opt.passes = {passes};
      const PreparedSearches prepared = prepare_searches(ex, kind);
      ASSERT_EQ(prepared.level.size(), static_cast<std::size_t>(K));
      const SynthesisResult a = synthesize(ex, plane, ops, opt);
      const SynthesisResult b = synthesize(ex, plane, ops, opt, &prepared);
      const SynthesisResult c = synthesize(ex, plane, ops, opt, &prepared);  // used again
      for (int k = 0; k < K; ++k) {
        EXPECT_EQ(a.levels[k].choice, b.levels[k].choice) << to_string(kind) << " passes " << passes << " level " << k;
        EXPECT_EQ(a.levels[k].choice, c.levels[k].choice) << to_string(kind) << " passes " << passes << " level " << k;
        EXPECT_EQ(a.levels[k].searches, b.levels[k].searches);
      }
      EXPECT_EQ(a.G.back(), b.G.back());
    }
  }
  SynthesisOptions opt;
  const PreparedSearches approx = prepare_searches(ex, SearchKind::kApprox);
  EXPECT_THROW(synthesize(ex, plane, ops, opt, &approx), InvalidArgument);  // opt.search is exact
  const Exemplar other(s, eo);
  const PreparedSearches elsewhere = prepare_searches(other, SearchKind::kExact);
  EXPECT_THROW(synthesize(ex, plane, ops, opt, &elsewhere), InvalidArgument);
}

// Passes per level: {2, 2, 1} runs the levels below the last exactly as two passes
// everywhere does (same choices, same signal), and one pass at the last: as many searches as
// faces (plus the re-searched speculations), fewer than with two. A list of the wrong length
// or a zero is refused.
TEST(Synthesis, PassesPerLevel) {
  int K = 3;  // (sample_of may lower it)
  const Image s = sample_of("burlwood.png", K);
  SynthesisOptions two;
  two.seed = 5;
  two.passes = {2};
  SynthesisOptions mixed = two;
  mixed.passes = {2, 2, 1};
  const auto ra = run_plane(s, K, 24, two), rb = run_plane(s, K, 24, mixed);
  const SynthesisResult &a = ra->result, &b = rb->result;
  for (int k = 0; k + 1 < K; ++k) {
    EXPECT_EQ(a.levels[k].choice, b.levels[k].choice) << "level " << k;
    EXPECT_EQ(a.G[k], b.G[k]) << "level " << k;
    EXPECT_EQ(a.levels[k].searches, b.levels[k].searches) << "level " << k;
  }
  const std::int64_t nf = ra->plane.level(K - 1).num_faces();
  EXPECT_GE(b.levels[K - 1].searches, nf);
  EXPECT_LT(b.levels[K - 1].searches, a.levels[K - 1].searches);
  EXPECT_GE(a.levels[K - 1].searches, 2 * nf);
  EXPECT_NE(a.G.back(), b.G.back());
  for (const std::vector<int>& bad : {std::vector<int>{1, 1}, std::vector<int>{0}, std::vector<int>{1, 0, 1}}) {
    SynthesisOptions o;
    o.passes = bad;
    EXPECT_THROW(run_plane(s, K, 24, o), InvalidArgument);
  }
}

// The methods' defaults (issue 21): the paper's values for the paper, the measured structure
// setting for appearance; set options are kept.
TEST(Synthesis, MethodDefaults) {
  const MethodDefaults paper = method_defaults(Method::kPaper, 4, 16);
  EXPECT_EQ(paper.passes, (std::vector<int>{1, 1, 1, 1}));
  EXPECT_EQ(paper.neighbourhood, (std::vector<int>{12, 36, 36, 36}));
  EXPECT_EQ(paper.neighbourhood, resolve_neighbourhood_sizes({}, 4));
  EXPECT_EQ(paper.coherence, 0);
  EXPECT_EQ(paper.coherence_slope, 1);
  const MethodDefaults app = method_defaults(Method::kAppearance, 4, 16);
  EXPECT_EQ(app.passes, (std::vector<int>{2, 2, 1, 1}));
  EXPECT_EQ(app.neighbourhood, (std::vector<int>{72, 72, 36, 36}));
  EXPECT_EQ(app.coherence, 0.25);
  EXPECT_EQ(app.coherence_slope, 0);
  // A sample grid too small for three rings at its coarsest level gets the paper's sizes.
  EXPECT_EQ(method_defaults(Method::kAppearance, 4, kMinRowsForThreeRings - 1).neighbourhood, paper.neighbourhood);
  EXPECT_EQ(method_defaults(Method::kAppearance, 1, 16).passes, std::vector<int>{2});
  SynthesisOptions o;
  o.method = Method::kAppearance;
  o.coherence = 1.0;
  const SynthesisOptions r = with_method_defaults(o, 3);
  EXPECT_EQ(r.passes, (std::vector<int>{2, 2, 1}));
  EXPECT_EQ(*r.coherence, 1.0);
  EXPECT_EQ(*r.coherence_slope, 0);
  const SynthesisOptions p = with_method_defaults(SynthesisOptions{}, 3);
  EXPECT_EQ(*p.coherence, 0);
  EXPECT_EQ(p.passes, std::vector<int>{1});
  EXPECT_EQ(SynthJob{}.synthesis.method, Method::kAppearance);
}

// A job left at its defaults is the appearance method with those defaults spelt out: the same
// bytes, and its stats say what it used. A sample too small for three rings still works.
TEST(Synthesis, DefaultJobIsAppearanceWithItsDefaults) {
  test::TempDir d;
  auto run = [&](const std::string& name, const std::string& sample, auto&& set) {
    SynthJob job;
    job.sample = test::data_file("textures/" + sample);
    job.plane = 32;
    job.levels = 3;
    job.synthesis.seed = 2;
    set(job);
    job.outputs = {d.file(name + ".png")};
    job.stats = d.file(name + ".json");
    run_synth_job(job);
    return test::read_file(d.file(name + ".png"));
  };
  const std::string dflt = run("default", "bricks.png", [](SynthJob&) {});
  const std::string spelt = run("spelt", "bricks.png", [](SynthJob& j) {
    j.synthesis.method = Method::kAppearance;
    j.synthesis.passes = {2, 2, 1};
    j.synthesis.coherence = 0.25;
    j.synthesis.coherence_slope = 0;
    j.neighbourhood_sizes = {72, 72, 36};
  });
  const std::string paper = run("paper", "bricks.png", [](SynthJob& j) { j.synthesis.method = Method::kPaper; });
  EXPECT_EQ(dflt, spelt);
  EXPECT_NE(dflt, paper);
  const SynthStats st = parse_synth_stats(test::read_file(d.file("default.json")));
  EXPECT_EQ(st.method, "appearance");
  EXPECT_EQ(st.passes, (std::vector<int>{2, 2, 1}));
  EXPECT_EQ(st.coherence, 0.25);
  EXPECT_EQ(st.coherence_slope, 0);
  // 32 px with K = 4: 4 rows at level 0, too few for three rings; the paper's sizes are used.
  const std::string small_png = d.file("small_sample.png");
  save_png(resize_bilinear(load_image(test::data_file("textures/burlwood.png")), 32, 32), small_png);
  SynthJob job;
  job.sample = small_png;
  job.plane = 24;
  job.levels = 4;
  job.outputs = {d.file("small.png")};
  EXPECT_NO_THROW(run_synth_job(job));
  job.neighbourhood_sizes = {72};
  EXPECT_THROW(run_synth_job(job), InvalidArgument);
}

// The job builds the exemplar and its search structures on a second thread while it remeshes
// (with the caller's OpenMP thread count); the output is the same on 1 and 2 threads, with the
// exact and the approximate search.
TEST(Synthesis, JobOutputDoesNotDependOnThreads) {
  test::TempDir d;
  auto run = [&](int threads, SearchKind kind) {
    const int saved = omp_get_max_threads();
    omp_set_num_threads(threads);
    SynthJob job;
    job.sample = test::data_file("textures/burlwood.png");
    job.mesh = test::data_file("meshes/sphere.obj");
    job.faces = 3000;
    job.levels = 3;
    job.synthesis.search = kind;
    job.synthesis.seed = 4;
    const std::string out = d.file(std::to_string(threads) + to_string(kind) + ".ply");
    job.outputs = {out};
    run_synth_job(job);
    omp_set_num_threads(saved);
    return test::read_file(out);
  };
  for (SearchKind kind : {SearchKind::kExact, SearchKind::kApprox}) {
    const std::string one = run(1, kind), two = run(2, kind);
    EXPECT_FALSE(one.empty());
    EXPECT_EQ(one, two) << to_string(kind);
  }
}

// ---------------------------------------------------------------- the coherence bias

// The bias is a rule between two exact minima, so the exact search and the brute-force
// reference make the same choice for every face: the same bytes, on one thread and on two.
TEST(CoherenceBias, ExactEqualsBruteForceAndThreads) {
  int K = 3;
  const Image s = sample_of("burlwood.png", K);
  auto synth = [&](SearchKind kind, int threads) {
    const int saved = omp_get_max_threads();
    omp_set_num_threads(threads);
    SynthesisOptions opt;
    opt.search = kind;
    opt.coherence = 1.0;
    opt.passes = {2};
    opt.seed = 5;
    const auto r = run_plane(s, K, 32, opt);
    omp_set_num_threads(saved);
    return r->result.G.back();
  };
  const FaceSignal exact = synth(SearchKind::kExact, 2);
  EXPECT_EQ(exact, synth(SearchKind::kBrute, 1));
  EXPECT_EQ(exact, synth(SearchKind::kExact, 1));
  SynthesisOptions paper;
  paper.passes = {2};
  paper.seed = 5;
  EXPECT_NE(exact, run_plane(s, K, 32, paper)->result.G.back());  // the bias changes choices
  SynthesisOptions bad;
  bad.coherence = -1;
  EXPECT_THROW(run_plane(s, K, 32, bad), InvalidArgument);
}

// The slope of kappa over the levels: 1 is the default's bytes, 0 (the same kappa at every
// level) changes the coarse levels' choices, and the range is checked.
TEST(CoherenceBias, SlopeOverTheLevels) {
  int K = 3;
  const Image s = sample_of("burlwood.png", K);
  SynthesisOptions opt;
  opt.coherence = 1.0;
  opt.passes = {2};
  opt.seed = 5;
  const FaceSignal base = run_plane(s, K, 32, opt)->result.G.back();
  opt.coherence_slope = 1.0;
  EXPECT_EQ(base, run_plane(s, K, 32, opt)->result.G.back());
  opt.coherence_slope = 0.0;
  const FaceSignal flat = run_plane(s, K, 32, opt)->result.G.back();
  EXPECT_NE(base, flat);
  EXPECT_EQ(flat, run_plane(s, K, 32, opt)->result.G.back());  // deterministic
  for (double bad : {-2.5, 2.5, std::nan("")}) {
    opt.coherence_slope = bad;
    EXPECT_THROW(run_plane(s, K, 32, opt), InvalidArgument) << bad;
  }
}

// find_coherent on one query: factor 1 keeps the best overall (unless the coherent best ties
// it), a huge factor takes the coherent best, an empty list is find.
TEST(CoherenceBias, TheRuleOnOneQuery) {
  int K = 3;
  const Image s = sample_of("burlwood.png", K);
  const Exemplar ex(s, ExemplarOptions{.levels = K});
  const CandidateSet& C = ex.candidates(K - 1);
  const auto search = make_search(SearchKind::kExact, C);
  Query q;
  q.dim = C.dim;
  q.rotated.assign(3 * static_cast<std::size_t>(C.dim), 0.f);
  q.weight.assign(3 * static_cast<std::size_t>(C.dim), 1.f);
  const float* a = C.feature(7);
  for (int r = 0; r < 3; ++r) std::copy_n(a, C.dim, q.rotated.data() + r * C.dim);  // candidate 7 itself
  const Penalty none{};
  const Match all = search->find(q, none);
  EXPECT_EQ(all.raw, 0.f);
  const std::vector<std::int64_t> among = {3, 100, 2000};
  Match coherent;
  for (std::int64_t c : among) {
    const Match m = measure(q, C, none, c);
    if (m.penalised < coherent.penalised) coherent = m;
  }
  ASSERT_GT(coherent.penalised, 0.0);
  EXPECT_EQ(search->find_coherent(q, none, among, 1.0).candidate, all.candidate);
  EXPECT_EQ(search->find_coherent(q, none, among, 1e30).candidate, all.candidate);  // 0 * factor < coherent
  EXPECT_EQ(search->find_coherent(q, none, {}, 4.0).candidate, all.candidate);
  // A query halfway between two candidates: the coherent one wins within the factor.
  const float* b = C.feature(2000);
  for (int r = 0; r < 3; ++r)
    for (int t = 0; t < C.dim; ++t) q.rotated[r * C.dim + t] = 0.5f * (a[t] + b[t]);
  const Match mid = search->find(q, none);
  const Match m2000 = measure(q, C, none, 2000);
  if (mid.candidate != 2000) {
    const double need = m2000.penalised / mid.penalised;
    EXPECT_EQ(search->find_coherent(q, none, {2000}, need * 1.001).candidate, 2000);
    EXPECT_EQ(search->find_coherent(q, none, {2000}, need * 0.999).candidate, mid.candidate);
  }
}
