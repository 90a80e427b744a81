// Texture optimisation (synth/optimise.h; Kwatra et al. 2005) on face hierarchies.
#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>

#include "surftex/core/error.h"
#include "surftex/exemplar/exemplar.h"
#include "surftex/image/image.h"
#include "surftex/pipeline/job.h"
#include "surftex/pyramid/pyramid.h"
#include "surftex/synth/optimise.h"
#include "surftex/synth/synthesize.h"
#include "surftex/synth/targets.h"
#include "test_util.h"

using namespace surftex;

namespace {

// A periodic pattern (period 8 px both ways: bright blobs on a dark ground with a colour
// gradient inside), 32 px, valid for K = 3.
Image periodic_sample() {
  Image img(32, 32, RGB{0, 0, 0});
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 32; ++x) {
      const double u = (x % 8) - 3.5, v = (y % 8) - 3.5;
      const double blob = std::exp(-(u * u + v * v) / 6.0);
      img.pixels[y * 32 + x] = RGB{static_cast<float>(0.1 + 0.8 * blob), static_cast<float>(0.2 + 0.5 * blob * (x % 8) / 7.0),
                                   static_cast<float>(0.6 - 0.4 * blob)};
    }
  return img;
}

const Exemplar& periodic_exemplar() {
  static const Exemplar ex = [] {
    ExemplarOptions eo;
    eo.levels = 3;
    return Exemplar(periodic_sample(), eo);
  }();
  return ex;
}

// The mean over the faces of level k of the raw squared distance of each face's neighbourhood
// to its nearest sample neighbourhood (no penalty, best rotation): the texture energy with
// r = 2 that the E-step measures.
// Level 2 of a 24-pixel plane (K = 3), its neighbourhoods for `ex`, and its first face whose
// neighbourhood is complete.
struct PlaneLevel {
  static constexpr int k = 2;
  FaceHierarchy plane = plane_target(24, 3);
  Neighbourhoods N;
  Index f = 0;
  explicit PlaneLevel(const Exemplar& ex)
      : N(build_neighbourhoods(plane.level(k).conn, plane.level(k).num_faces(), ex.neighbourhood_sizes()[k])) {
    while (!N.complete(f)) ++f;
  }
};

double neighbourhood_error(const Exemplar& ex, const FaceHierarchy& target, const FaceSignal& G, int k) {
  const HierarchyLevel& level = target.level(k);
  const Neighbourhoods N = build_neighbourhoods(level.conn, level.num_faces(), ex.neighbourhood_sizes()[k]);
  const CandidateSet& C = ex.candidates(k);
  const auto search = make_search(SearchKind::kExact, C);
  const int n = N.size, p = n / 3;
  double sum = 0;
  std::int64_t count = 0;
  Query q;
  for (Index f = 0; f < level.num_faces(); ++f) {
    if (!N.complete(f)) continue;
    q.dim = 3 * n;
    q.rotated.assign(3 * q.dim, 0.f);
    q.weight.assign(3 * q.dim, 1.f);
    for (int r = 0; r < 3; ++r)
      for (int s = 0; s < 3; ++s)
        for (int i = 0; i < p; ++i)
          for (int c = 0; c < 3; ++c)
            q.rotated[r * q.dim + 3 * (s * p + i) + c] = G[N.of(f)[((s + r) % 3) * p + i]][c];
    sum += search->find(q, Penalty{}).raw;
    ++count;
  }
  return sum / static_cast<double>(count);
}

SynthesisResult run(const Exemplar& ex, const FaceHierarchy& plane, SynthesisOptions opt, int threads = 0) {
  const int saved = omp_get_max_threads();
  if (threads > 0) omp_set_num_threads(threads);
  const PyramidOps ops(plane);
  SynthesisResult r = synthesize(ex, plane, ops, opt);
  omp_set_num_threads(saved);
  return r;
}

}  // namespace

TEST(Optimise, KwatraWeightIsTheRobustNormsAndFinite) {
  const int values = 111;
  const double floor = values / (255.0 * 255.0);
  for (double d2 : {0.01, 0.3, 2.0})
    EXPECT_NEAR(kwatra_weight(d2, values), std::pow(std::sqrt(d2), kKwatraExponent - 2), 1e-12);
  EXPECT_TRUE(std::isfinite(kwatra_weight(0, values)));
  EXPECT_EQ(kwatra_weight(0, values), kwatra_weight(floor, values));
  EXPECT_GT(kwatra_weight(0.01, values), kwatra_weight(0.02, values));  // closer matches weigh more
}

// The M-step of a single match writes that match exactly (any weight, any rotation), leaves
// every other face alone, and the match's distance to the written values is then zero.
TEST(Optimise, MStepOfOneMatchReproducesIt) {
  const Exemplar& ex = periodic_exemplar();
  const PlaneLevel L(ex);
  const int k = L.k;
  const HierarchyLevel& level = L.plane.level(k);
  const Neighbourhoods& N = L.N;
  const Index f = L.f;
  const CandidateSet& C = ex.candidates(k);
  const std::size_t c = C.size() / 3;
  const RGB centre = ex.value(k, C.refs[c]);
  const int p = N.size / 3;
  for (int r = 0; r < 3; ++r) {
    FaceSignal G(level.num_faces(), RGB{-1.f, -2.f, -3.f});
    ProposalAverage avg(level.num_faces());
    avg.add(N, f, centre, C.feature(c), r, 0.37);
    avg.write(G);
    EXPECT_EQ(G[f], centre);
    std::vector<char> covered(level.num_faces(), 0);
    covered[f] = 1;
    for (int s = 0; s < 3; ++s)
      for (int i = 0; i < p; ++i) {
        const Index g = N.of(f)[((s + r) % 3) * p + i];
        const float* v = C.feature(c) + 3 * (s * p + i);
        EXPECT_EQ(G[g], (RGB{v[0], v[1], v[2]})) << "rotation " << r << " position " << s * p + i;
        covered[g] = 1;
      }
    for (Index g = 0; g < level.num_faces(); ++g)
      if (!covered[g]) ASSERT_EQ(G[g], (RGB{-1.f, -2.f, -3.f}));
    int values = 0;
    EXPECT_EQ(proposal_distance(N, G, f, centre, C.feature(c), r, &values), 0.0);
    EXPECT_EQ(values, 3 * (N.size + 1));
  }
}

// Two matches covering a face: its value is their weighted mean.
TEST(Optimise, MStepIsTheWeightedMean) {
  const Exemplar& ex = periodic_exemplar();
  const PlaneLevel L(ex);
  const int k = L.k;
  const HierarchyLevel& level = L.plane.level(k);
  const Neighbourhoods& N = L.N;
  const Index f = L.f;
  const Index g = N.of(f)[0];  // covered by f's match at position 0 (rotation 0) and by g's own
  const CandidateSet& C = ex.candidates(k);
  const std::size_t a = 5, b = C.size() - 7;
  FaceSignal G(level.num_faces(), RGB{0, 0, 0});
  ProposalAverage avg(level.num_faces());
  avg.add(N, f, ex.value(k, C.refs[a]), C.feature(a), 0, 1.0);
  avg.add(N, g, ex.value(k, C.refs[b]), C.feature(b), 0, 3.0);
  avg.write(G);
  const RGB& vb = ex.value(k, C.refs[b]);
  for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(G[g][ch], (C.feature(a)[ch] + 3.0 * vb[ch]) / 4.0, 1e-6);
}

// On a periodic sample, the optimised levels' neighbourhoods lie closer to the sample's: the
// mean nearest-neighbour distance (the E-step's energy, r = 2) falls, at the coarse levels
// the M-step writes and at the finest, whose values stay sample values.
TEST(Optimise, LowersTheNeighbourhoodErrorOnAPeriodicSample) {
  const Exemplar& ex = periodic_exemplar();
  const FaceHierarchy plane = plane_target(32, 3);
  for (std::uint64_t seed : {1u, 2u}) {
    SynthesisOptions opt;
    opt.seed = seed;
    const SynthesisResult plain = run(ex, plane, opt);
    opt.optimise = {3};
    const SynthesisResult optimised = run(ex, plane, opt);
    for (int k = 1; k < 3; ++k) {
      const double e0 = neighbourhood_error(ex, plane, plain.G[k], k);
      const double e1 = neighbourhood_error(ex, plane, optimised.G[k], k);
      EXPECT_LT(e1, 0.8 * e0) << "seed " << seed << " level " << k;
    }
  }
}

// --optimise 0 (or nothing) is today's synthesis; any other count changes it.
TEST(Optimise, ZeroIterationsIsNoOptimisation) {
  const Exemplar& ex = periodic_exemplar();
  const FaceHierarchy plane = plane_target(24, 3);
  SynthesisOptions opt;
  opt.seed = 5;
  const SynthesisResult a = run(ex, plane, opt);
  for (std::vector<int> zero : {std::vector<int>{0}, std::vector<int>{0, 0, 0}}) {
    opt.optimise = zero;
    const SynthesisResult b = run(ex, plane, opt);
    EXPECT_EQ(a.G, b.G);
    for (int k = 0; k < 3; ++k) EXPECT_EQ(a.levels[k].choice, b.levels[k].choice);
  }
  opt.optimise = {0, 1, 0};
  const SynthesisResult c = run(ex, plane, opt);
  EXPECT_EQ(a.G[0], c.G[0]);  // level 0 untouched
  EXPECT_NE(a.G[1], c.G[1]);
  EXPECT_GT(c.levels[1].searches, a.levels[1].searches);
}

TEST(Optimise, BadCountsAreRefused) {
  const Exemplar& ex = periodic_exemplar();
  const FaceHierarchy plane = plane_target(16, 3);
  SynthesisOptions opt;
  for (std::vector<int> bad : {std::vector<int>{-1}, std::vector<int>{1, 1}, std::vector<int>{1, 1, 1, 1},
                               std::vector<int>{0, 99, 0}}) {
    opt.optimise = bad;
    EXPECT_THROW(run(ex, plane, opt), InvalidArgument);
  }
  opt.optimise = {1};
  opt.direction.kind = DirectionKind::kAngle;  // not with oriented synthesis
  EXPECT_THROW(run(ex, plane, opt), InvalidArgument);
}

// The E-step is a speculative matching pass against a fixed state, the M-step a serial sum in
// face order: the same bytes on 1 and 2 threads, with the paper's options and with appearance
// space and the coherence bias.
TEST(Optimise, SameOutputOnOneAndTwoThreads) {
  const Exemplar& ex = periodic_exemplar();
  const FaceHierarchy plane = plane_target(32, 3);
  SynthesisOptions opt;
  opt.seed = 9;
  opt.optimise = {2};
  for (bool fancy : {false, true}) {
    if (fancy) {
      opt.method = Method::kAppearance;
      opt.coherence = 1;
      opt.passes = {2};
    }
    const SynthesisResult one = run(ex, plane, opt, 1), two = run(ex, plane, opt, 2);
    EXPECT_EQ(one.G, two.G) << (fancy ? "appearance" : "paper");
    for (int k = 0; k < 3; ++k) EXPECT_EQ(one.levels[k].choice, two.levels[k].choice);
  }
}

// On a surface (a remeshed sphere) as on the plane: the job's bytes do not depend on the
// threads, and differ from the job without optimisation.
TEST(Optimise, WorksOnASurface) {
  test::TempDir d;
  auto job_bytes = [&](int threads, std::vector<int> optimise) {
    const int saved = omp_get_max_threads();
    omp_set_num_threads(threads);
    SynthJob job;
    job.sample = test::data_file("textures/burlwood.png");
    job.mesh = test::data_file("meshes/sphere.obj");
    job.faces = 3000;
    job.levels = 3;
    job.synthesis.seed = 4;
    job.synthesis.optimise = optimise;
    const std::string out = d.file(std::to_string(threads) + "_" + std::to_string(optimise.size()) + ".ply");
    job.outputs = {out};
    run_synth_job(job);
    omp_set_num_threads(saved);
    return test::read_file(out);
  };
  const std::string one = job_bytes(1, {2}), two = job_bytes(2, {2}), off = job_bytes(2, {});
  EXPECT_FALSE(one.empty());
  EXPECT_EQ(one, two);
  EXPECT_NE(one, off);
}
