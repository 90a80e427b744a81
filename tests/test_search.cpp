// The accelerated searches (search_exact.h, search_approx.h) and the speculative matching pass
// (matching_pass.h) against the reference: BruteForceSearch and the sequential pass. The
// exact-vs-brute tests run once per compiled leaf scan (ExactSearchScan).
#include <gtest/gtest.h>

#include <cstring>
#include <limits>
#include <map>
#include <memory>
#include <omp.h>

#include "surftex/core/error.h"
#include "surftex/core/rng.h"
#include "surftex/eval/metrics.h"
#include "surftex/exemplar/exemplar.h"
#include "surftex/image/image.h"
#include "surftex/mesh/io.h"
#include "surftex/synth/matching_pass.h"
#include "surftex/synth/search_approx.h"
#include "surftex/synth/search_exact.h"
#include "surftex/synth/synthesize.h"
#include "surftex/synth/targets.h"
#include "test_util.h"

using namespace surftex;

namespace {

// A small real sample: the centre 32 x 32 of burlwood (valid for K = 3: 32 = 8 * 2^2).
const Image& small_sample() {
  static const Image img = [] {
    const Image full = load_image(test::data_file("textures/burlwood.png"));
    Image crop(32, 32, RGB{0, 0, 0});
    for (int y = 0; y < 32; ++y)
      for (int x = 0; x < 32; ++x) crop.pixels[y * 32 + x] = full.pixels[(y + 16) * full.width + (x + 16)];
    return crop;
  }();
  return img;
}

const Exemplar& small_exemplar(int levels) {
  static std::map<int, std::unique_ptr<Exemplar>> cache;
  auto& e = cache[levels];
  if (!e) {
    ExemplarOptions eo;
    eo.levels = levels;
    e = std::make_unique<Exemplar>(small_sample(), eo);
  }
  return *e;
}

// The query for base vector v (3 sectors of p positions, 3 channels each) with positions
// `missing` left out, in the three rotations, laid out as synthesize.cpp's build_query does.
Query make_query(const std::vector<float>& v, int n, const std::vector<bool>& missing) {
  const int p = n / 3, dim = 3 * n;
  Query q;
  q.dim = dim;
  q.rotated.assign(3 * dim, 0.f);
  q.weight.assign(3 * dim, 0.f);
  for (int r = 0; r < 3; ++r)
    for (int s = 0; s < 3; ++s)
      for (int i = 0; i < p; ++i) {
        const int from = ((s + r) % 3) * p + i, t = s * p + i;
        if (missing[from]) {
          q.has_wildcards = true;
          continue;
        }
        for (int c = 0; c < 3; ++c) {
          q.rotated[r * dim + 3 * t + c] = v[3 * from + c];
          q.weight[r * dim + 3 * t + c] = 1.f;
        }
      }
  return q;
}

// One OpenMP thread while alive: the reference's per-query threads only slow the direct
// comparisons down (their result does not depend on them).
struct OneThread {
  int saved = omp_get_max_threads();
  OneThread() { omp_set_num_threads(1); }
  ~OneThread() { omp_set_num_threads(saved); }
};

void expect_same(const Match& a, const Match& b, const std::string& what) {
  EXPECT_EQ(a.candidate, b.candidate) << what;
  EXPECT_EQ(a.rotation, b.rotation) << what;
  EXPECT_EQ(a.raw, b.raw) << what;
  EXPECT_EQ(a.penalised, b.penalised) << what;
}

// Random queries near (and some exactly at) candidates, some with wild cards, under random
// counts; the accelerated search must give the reference's match every time.
void check_against_brute(const CandidateSet& C, const NeighbourSearch& fast, std::uint64_t seed, int queries,
                         const std::vector<double>& table) {
  const BruteForceSearch brute(C);
  Rng rng(seed);
  std::vector<std::uint32_t> counts(C.size());
  for (int i = 0; i < queries; ++i) {
    std::vector<float> v(C.dim);
    const float* base = C.feature(rng.below(C.size()));
    const double noise = i % 4 == 0 ? 0.0 : 0.1 * rng.uniform();  // every 4th: an exact copy
    for (int t = 0; t < C.dim; ++t) v[t] = static_cast<float>(base[t] + noise * (rng.uniform() - 0.5));
    std::vector<bool> missing(C.neighbourhood, false);
    if (i % 3 == 1)
      for (int k = 0, m = 1 + static_cast<int>(rng.below(C.neighbourhood / 2)); k < m; ++k)
        missing[rng.below(C.neighbourhood)] = true;
    const Query q = make_query(v, C.neighbourhood, missing);
    const std::uint32_t c_min = static_cast<std::uint32_t>(rng.below(3));
    for (auto& c : counts) c = c_min + static_cast<std::uint32_t>(rng.below(4) == 0 ? rng.below(3) : 0);
    const Penalty p{counts.data(), c_min, &table};
    expect_same(fast.find(q, p), brute.find(q, p), "query " + std::to_string(i));
    expect_same(fast.find(q, Penalty{}), brute.find(q, Penalty{}), "query " + std::to_string(i) + " no penalty");
  }
}

struct Target {
  std::string name;
  FaceHierarchy h;
};

TriMesh icosahedron_once_subdivided() {
  const FaceHierarchy h = FaceHierarchy::from_base(test::icosahedron(), 2, SubdivisionRule::kButterfly);
  return h.finest().mesh;
}

SynthesisResult run(const Exemplar& ex, const FaceHierarchy& target, SearchKind kind, std::uint64_t seed,
                    int threads, double base = 2.0) {
  const int saved = omp_get_max_threads();
  omp_set_num_threads(threads);
  SynthesisOptions opt;
  opt.search = kind;
  opt.seed = seed;
  opt.penalty_base = base;
  const PyramidOps ops(target);
  SynthesisResult r = synthesize(ex, target, ops, opt);
  omp_set_num_threads(saved);
  return r;
}

void expect_identical(const SynthesisResult& a, const SynthesisResult& b, const std::string& what) {
  ASSERT_EQ(a.levels.size(), b.levels.size());
  for (std::size_t k = 0; k < a.levels.size(); ++k) {
    EXPECT_EQ(a.levels[k].choice, b.levels[k].choice) << what << ", level " << k;
    EXPECT_EQ(a.levels[k].counts, b.levels[k].counts) << what << ", level " << k;
  }
  ASSERT_EQ(a.G.back().size(), b.G.back().size());
  EXPECT_EQ(0, std::memcmp(a.G.back().data(), b.G.back().data(), a.G.back().size() * sizeof(RGB))) << what;
}

const std::vector<double>& table_two() {
  static const std::vector<double> t = penalty_table(2.0);
  return t;
}

// Every exact-vs-brute test runs once per leaf scan compiled into this build (the portable
// one always, AVX-512 where the compiler targets it): both must give the reference's matches.
class ExactSearchScan : public ::testing::TestWithParam<LeafScanKind> {
 protected:
  static ExactSearchOptions options() {
    ExactSearchOptions o;
    o.scan = GetParam();
    return o;
  }
};

}  // namespace

INSTANTIATE_TEST_SUITE_P(LeafScans, ExactSearchScan, ::testing::ValuesIn(available_leaf_scans()),
                         [](const ::testing::TestParamInfo<LeafScanKind>& i) { return to_string(i.param); });

TEST(ExactSearch, UsesTheLeafScanAskedFor) {
  const CandidateSet& C = small_exemplar(3).candidates(2);
  const std::vector<LeafScanKind> kinds = available_leaf_scans();
  ASSERT_FALSE(kinds.empty());
  EXPECT_EQ(kinds.back(), LeafScanKind::kPortable);
  EXPECT_EQ(ExactSearch(C).leaf_scan(), kinds.front());  // the fastest by default
  for (LeafScanKind k : kinds) {
    ExactSearchOptions o;
    o.scan = k;
    EXPECT_EQ(ExactSearch(C, o).leaf_scan(), k);
  }
  if (kinds.front() != LeafScanKind::kAvx512) {
    ExactSearchOptions o;
    o.scan = LeafScanKind::kAvx512;
    EXPECT_THROW(ExactSearch(C, o), InvalidArgument);  // not in this build
  }
}

TEST_P(ExactSearchScan, MatchesBruteOnEveryQuery) {
  const OneThread one;
  const Exemplar& ex = small_exemplar(3);
  ExactSearchOptions small_leaves = options();  // a deeper tree than the default on these small sets
  small_leaves.leaf_size = 8;
  for (int k : {0, 2}) {  // 12-face (dim 36) and 36-face (dim 108) neighbourhoods
    for (const ExactSearchOptions& o : {options(), small_leaves}) {
      const CandidateSet& C = ex.candidates(k);
      const ExactSearch exact(C, o);
      if (o.leaf_size == 8) EXPECT_GT(exact.num_leaves(), 8);
      check_against_brute(C, exact, 11 + k, 300, penalty_table(2.0));
      check_against_brute(C, exact, 21 + k, 100, {1.0, std::numeric_limits<double>::infinity()});  // no replacement
      const SearchCounters sc = exact.counters();
      EXPECT_GT(sc.masked_queries, 0u);
      // It prunes: far fewer reference evaluations than the brute force's one per candidate.
      EXPECT_LT(sc.exact_evaluations, sc.queries * C.size() / 4) << "level " << k;
    }
  }
}

TEST_P(ExactSearchScan, MatchesBruteWithAnyWeights) {
  const OneThread one;
  // Weights the synthesis never makes: single features of a group missing, fractional
  // weights, most of the neighbourhood missing, all of it. The masked bounds keep the groups
  // whose three features have weight 1 and must stay lower bounds whatever the rest is.
  for (int level : {0, 2}) {
    const CandidateSet& C = small_exemplar(3).candidates(level);
    ExactSearchOptions o = options();
    o.leaf_size = 8;
    const ExactSearch exact(C, o);
    const BruteForceSearch brute(C);
    Rng rng(59);
    std::vector<std::uint32_t> counts(C.size());
    for (auto& c : counts) c = static_cast<std::uint32_t>(rng.below(3));
    const Penalty p{counts.data(), 0, &table_two()};
    for (int i = 0; i < 200; ++i) {
      const float* a = C.feature(rng.below(C.size()));
      Query q = make_query(std::vector<float>(a, a + C.dim), C.neighbourhood, std::vector<bool>(C.neighbourhood, false));
      for (float& v : q.rotated) v += static_cast<float>(8.0 * rng.uniform() - 4.0);
      const double missing = i % 4 == 0 ? 0.1 : i % 4 == 1 ? 0.5 : i % 4 == 2 ? 0.9 : 1.0;
      for (float& w : q.weight) {
        const double u = rng.uniform();
        w = u < missing ? 0.f : u < missing + 0.05 ? 0.5f : 1.f;
      }
      q.has_wildcards = true;
      const std::string what = "query " + std::to_string(i) + " level " + std::to_string(level);
      expect_same(exact.find(q, p), brute.find(q, p), what);
      expect_same(exact.find(q, Penalty{}), brute.find(q, Penalty{}), what + " no penalty");
    }
  }
}

TEST_P(ExactSearchScan, MatchesBruteWithCoarseStepsAndClampedQueries) {
  const OneThread one;
  // A few outliers 40 times further out set the integer stages' step, so that the other
  // candidates use a few hundred steps; queries beyond every candidate are clamped. Both must
  // leave the matches the reference's.
  CandidateSet C = small_exemplar(3).candidates(2);
  for (std::size_t c = 0; c < C.size(); c += 97)
    for (int t = 0; t < C.dim; ++t) C.features[c * C.dim + t] = 40.f * C.features[c * C.dim + t] - 3000.f;
  ExactSearchOptions small_leaves = options();
  small_leaves.leaf_size = 8;
  for (const ExactSearchOptions& o : {options(), small_leaves}) {
    const ExactSearch exact(C, o);
    check_against_brute(C, exact, 31, 200, penalty_table(2.0));
    const BruteForceSearch brute(C);
    Rng rng(41);
    std::vector<std::uint32_t> counts(C.size());
    for (auto& c : counts) c = static_cast<std::uint32_t>(rng.below(3));
    const Penalty p{counts.data(), 0, &table_two()};
    for (int i = 0; i < 60; ++i) {
      const float* base = C.feature(rng.below(C.size()));
      std::vector<float> v(C.dim);
      const float scale = i % 2 ? 60.f : -20.f;
      for (int t = 0; t < C.dim; ++t) v[t] = scale * base[t] + static_cast<float>(rng.uniform());
      std::vector<bool> missing(C.neighbourhood, false);
      if (i % 3 == 1) missing[rng.below(C.neighbourhood)] = missing[rng.below(C.neighbourhood)] = true;
      const Query q = make_query(v, C.neighbourhood, missing);
      expect_same(exact.find(q, p), brute.find(q, p), "far query " + std::to_string(i));
      expect_same(exact.find(q, Penalty{}), brute.find(q, Penalty{}), "far query " + std::to_string(i) + " no penalty");
    }
  }
}

TEST_P(ExactSearchScan, MatchesBruteWhenCandidatesLieWithinAFewSteps) {
  const OneThread one;
  // One outlier far out sets the steps of the integer stages and rows, so that the other
  // candidates lie within a few steps of each other and rounding errors are a large part of
  // every distance; queries halfway between two candidates make near-ties. The completion's
  // bound must allow for both the member's and the query's rounding (row_bounds).
  for (const float scale : {100.f, 300.f, 1000.f, 3000.f}) {
    CandidateSet C = small_exemplar(3).candidates(2);
    for (int t = 0; t < C.dim; ++t) C.features[t] = scale * (C.features[t] - 0.5f);
    const ExactSearch exact(C, options());
    const BruteForceSearch brute(C);
    Rng rng(5);
    for (int i = 0; i < 200; ++i) {
      const float* a = C.feature(1 + rng.below(C.size() - 1));
      const float* b = C.feature(1 + rng.below(C.size() - 1));
      std::vector<float> v(C.dim);
      for (int t = 0; t < C.dim; ++t) v[t] = 0.5f * (a[t] + b[t]);
      const Query q = make_query(v, C.neighbourhood, std::vector<bool>(C.neighbourhood, false));
      expect_same(exact.find(q, Penalty{}), brute.find(q, Penalty{}), "scale " + std::to_string(scale) + " query " + std::to_string(i));
    }
  }
}

TEST_P(ExactSearchScan, TrackedCountsGiveTheSameMatches) {
  const OneThread one;
  // As in a pass: counts rise (the matches' and random ones, so that c_min rises past the
  // tracked minima too), the tracking is refreshed every 120 queries.
  for (int level : {0, 2}) {
    const CandidateSet& C = small_exemplar(3).candidates(level);
    ExactSearchOptions o = options();
    o.leaf_size = 8;
    ExactSearch exact(C, o);
    const BruteForceSearch brute(C);
    UsageCounter usage(C.size(), penalty_table(2.0));
    Rng rng(17);
    for (int i = 0; i < 700; ++i) {
      if (i % 120 == 0) exact.track_counts(usage.counts().data());
      // Between two candidates: no candidate is much nearer than the others.
      std::vector<float> v(C.dim);
      const float* a = C.feature(rng.below(C.size()));
      const float* b = C.feature(rng.below(C.size()));
      for (int t = 0; t < C.dim; ++t) v[t] = 0.5f * (a[t] + b[t]);
      const Query q = make_query(v, C.neighbourhood, std::vector<bool>(C.neighbourhood, false));
      const Match m = exact.find(q, usage.penalty());
      expect_same(m, brute.find(q, usage.penalty()), "query " + std::to_string(i));
      usage.add(static_cast<std::size_t>(m.candidate));
      for (int k = 0; k < 3; ++k) usage.add(rng.below(C.size()));
      if (i % 120 == 1) {  // c_min rises between two refreshes, past the tracked minima
        const std::uint32_t low = usage.c_min();
        for (std::size_t c = 0; c < C.size(); ++c)
          if (usage.counts()[c] == low) usage.add(c);
      }
    }
    EXPECT_GT(usage.c_min(), 0u);
    exact.track_counts(nullptr);
  }
}

TEST_P(ExactSearchScan, CountRaisedGivesTheSameMatches) {
  const OneThread one;
  // As in run_matching_pass: tracked once, told of every rise (the match's and random ones,
  // and whole count levels so that c_min rises and leaves' minima empty).
  for (int level : {0, 2}) {
    const CandidateSet& C = small_exemplar(3).candidates(level);
    ExactSearchOptions o = options();
    o.leaf_size = 8;
    ExactSearch exact(C, o);
    const BruteForceSearch brute(C);
    UsageCounter usage(C.size(), penalty_table(2.0));
    exact.track_counts(usage.counts().data());
    const auto add = [&](std::size_t c) {
      usage.add(c);
      exact.count_raised(c);
    };
    Rng rng(23);
    for (int i = 0; i < 700; ++i) {
      std::vector<float> v(C.dim);
      const float* a = C.feature(rng.below(C.size()));
      const float* b = C.feature(rng.below(C.size()));
      for (int t = 0; t < C.dim; ++t) v[t] = 0.5f * (a[t] + b[t]);
      const Query q = make_query(v, C.neighbourhood, std::vector<bool>(C.neighbourhood, false));
      const Match m = exact.find(q, usage.penalty());
      expect_same(m, brute.find(q, usage.penalty()), "query " + std::to_string(i));
      add(static_cast<std::size_t>(m.candidate));
      for (int k = 0; k < 3; ++k) add(rng.below(C.size()));
      if (i % 150 == 1) {
        const std::uint32_t low = usage.c_min();
        for (std::size_t c = 0; c < C.size(); ++c)
          if (usage.counts()[c] == low) add(c);
      }
    }
    EXPECT_GT(usage.c_min(), 0u);
    exact.track_counts(nullptr);
    exact.count_raised(0);  // not tracking: nothing to do
  }
}

TEST_P(ExactSearchScan, TiesGoToTheLowestIndex) {
  const OneThread one;
  // Every candidate twice (rows i and i + n equal): the reference picks the lower copy, and
  // with counts on the lower copy the upper one.
  const CandidateSet& C0 = small_exemplar(3).candidates(2);
  CandidateSet C = C0;
  C.refs.insert(C.refs.end(), C0.refs.begin(), C0.refs.end());
  C.features.insert(C.features.end(), C0.features.begin(), C0.features.end());
  const ExactSearch exact(C, options());
  const BruteForceSearch brute(C);
  const std::vector<double> table = penalty_table(2.0);
  std::vector<std::uint32_t> counts(C.size(), 0);
  Rng rng(3);
  for (std::size_t i = 0; i < C0.size(); i += 97) {
    std::vector<float> v(C.feature(i), C.feature(i) + C.dim);
    const Query q0 = make_query(v, C.neighbourhood, std::vector<bool>(C.neighbourhood, false));
    EXPECT_EQ(exact.find(q0, Penalty{}).candidate, static_cast<std::int64_t>(i));  // distance 0: a tie
    for (float& x : v) x += static_cast<float>(0.05 * (rng.uniform() - 0.5));
    const Query q = make_query(v, C.neighbourhood, std::vector<bool>(C.neighbourhood, false));
    const Match m = exact.find(q, Penalty{counts.data(), 0, &table});
    expect_same(m, brute.find(q, Penalty{counts.data(), 0, &table}), "tie " + std::to_string(i));
    if (m.candidate != static_cast<std::int64_t>(i)) continue;  // the noise made another one nearer
    counts[i] = 1;
    const Match m2 = exact.find(q, Penalty{counts.data(), 0, &table});
    EXPECT_EQ(m2.candidate, static_cast<std::int64_t>(i + C0.size()));
    expect_same(m2, brute.find(q, Penalty{counts.data(), 0, &table}), "tie " + std::to_string(i));
    counts[i] = 0;
  }
}

TEST(ExactSearch, RejectsMismatchedQueries) {
  const ExactSearch exact(small_exemplar(3).candidates(2));
  Query q;
  q.dim = 36;
  q.rotated.assign(108, 0.f);
  EXPECT_THROW(exact.find(q, Penalty{}), InvalidArgument);
  EXPECT_THROW(ExactSearch(CandidateSet{}), InvalidArgument);
}

TEST_P(ExactSearchScan, ApproxSlackOneIsExactAndTheBoundHolds) {
  const OneThread one;
  const CandidateSet& C = small_exemplar(3).candidates(2);
  ApproxSearchOptions o;
  o.index = options();
  o.slack = 1.0;
  check_against_brute(C, ApproxSearch(C, o), 31, 100, penalty_table(2.0));
  ApproxSearchOptions defaults;
  defaults.index = options();
  const ApproxSearch approx(C, defaults);  // the default slack
  ApproxSearchOptions capped;
  capped.index = options();
  capped.index.leaf_size = 8;
  capped.max_leaves = 1;
  const ApproxSearch one_leaf(C, capped);
  const BruteForceSearch brute(C);
  const std::vector<double> table = penalty_table(2.0);
  std::vector<std::uint32_t> counts(C.size());
  Rng rng(5);
  int same = 0;
  for (int i = 0; i < 200; ++i) {
    std::vector<float> v(C.dim);
    const float* base = C.feature(rng.below(C.size()));
    for (int t = 0; t < C.dim; ++t) v[t] = static_cast<float>(base[t] + 0.1 * (rng.uniform() - 0.5));
    const Query q = make_query(v, C.neighbourhood, std::vector<bool>(C.neighbourhood, false));
    for (auto& c : counts) c = static_cast<std::uint32_t>(rng.below(3));
    const Penalty p{counts.data(), 0, &table};
    const Match b = brute.find(q, p);
    for (const ApproxSearch* s : {&approx, &one_leaf}) {
      const Match a = s->find(q, p);
      ASSERT_GE(a.candidate, 0);
      ASSERT_LT(a.candidate, static_cast<std::int64_t>(C.size()));
      float d;
      int r;
      best_rotation(q, C.feature(a.candidate), d, r);
      EXPECT_EQ(d, a.raw);  // the reported distance is the candidate's true distance
      EXPECT_EQ(a.penalised, static_cast<double>(d) * p.factor(a.candidate));
      EXPECT_GE(a.penalised, b.penalised);
      if (s == &approx) {
        // The (1 + e) guarantee, with the search's own float margin.
        EXPECT_LE(a.penalised, b.penalised / 0.7 * 1.001 + 1e-6);
        same += a.candidate == b.candidate;
      }
    }
  }
  EXPECT_GT(one_leaf.index().counters().probe_limited, 0u);
  EXPECT_GT(same, 60);  // often the exact answer
  for (double bad : {0.0, 1.5}) {
    ApproxSearchOptions o2;
    o2.slack = bad;
    EXPECT_THROW(ApproxSearch(C, o2), InvalidArgument);
  }
}

TEST(SearchSynthesis, ExactEqualsBruteOnPlanesAndMeshes) {
  const Exemplar& ex = small_exemplar(3);
  TriMesh holed = test::icosahedron();
  holed.faces.erase(holed.faces.begin());  // one face removed: a boundary loop (wild cards)
  std::vector<Target> targets;
  targets.push_back({"plane", plane_target(20, 3)});
  targets.push_back({"icosahedron", FaceHierarchy::from_base(icosahedron_once_subdivided(), 3, SubdivisionRule::kButterfly)});
  targets.push_back({"icosahedron with a hole", FaceHierarchy::from_base(holed, 3, SubdivisionRule::kButterfly)});
  for (const Target& t : targets)
    for (std::uint64_t seed : {1u, 2u}) {
      const SynthesisResult b = run(ex, t.h, SearchKind::kBrute, seed, 1);
      const SynthesisResult e = run(ex, t.h, SearchKind::kExact, seed, 2);
      expect_identical(b, e, t.name + ", seed " + std::to_string(seed));
    }
}

TEST(SearchSynthesis, ExactEqualsBruteOnARealMeshWithHoles) {
  // mech_holes.obj at one level: 10k faces, many on its boundary loops.
  ExemplarOptions eo;
  eo.levels = 1;
  const Exemplar ex(small_sample(), eo);
  const FaceHierarchy h =
      FaceHierarchy::from_base(load_mesh(test::data_file("meshes/mech_holes.obj")), 1, SubdivisionRule::kButterfly);
  ASSERT_GT(h.finest().conn.num_boundary_loops(), 0);
  expect_identical(run(ex, h, SearchKind::kBrute, 3, 2), run(ex, h, SearchKind::kExact, 3, 2), "mech_holes");
}

TEST(SearchSynthesis, OutputDoesNotDependOnThreads) {
  const Exemplar& ex = small_exemplar(3);
  const FaceHierarchy plane = plane_target(40, 3);
  for (SearchKind kind : {SearchKind::kExact, SearchKind::kApprox}) {
    const SynthesisResult one = run(ex, plane, kind, 4, 1);
    const SynthesisResult two = run(ex, plane, kind, 4, 2);
    expect_identical(one, two, to_string(kind));
  }
  // The reference too, and with the penalty off (sampling with replacement: many equal picks).
  const FaceHierarchy small = plane_target(20, 3);
  const SynthesisResult brute1 = run(ex, small, SearchKind::kBrute, 5, 1, 1.0);
  expect_identical(brute1, run(ex, small, SearchKind::kBrute, 5, 2, 1.0), "brute, base 1");
  expect_identical(brute1, run(ex, small, SearchKind::kExact, 5, 2, 1.0), "exact vs brute, base 1");
}

TEST(SearchSynthesis, ApproxGivesAValidTexture) {
  const Exemplar& ex = small_exemplar(3);
  const FaceHierarchy plane = plane_target(40, 3);
  const SynthesisResult a = run(ex, plane, SearchKind::kApprox, 6, 2);
  const SynthesisResult e = run(ex, plane, SearchKind::kExact, 6, 2);
  const int K = 3;
  for (int k = 0; k < K; ++k)
    for (std::int64_t c : a.levels[k].choice) {
      ASSERT_GE(c, 0);
      ASSERT_LT(c, static_cast<std::int64_t>(ex.candidates(k).size()));
    }
  const std::vector<RGB> vals = ex.face_values(K - 1);
  const double w1a = 255 * histogram_w1(a.G.back(), plane.finest().area, vals, {});
  const double w1e = 255 * histogram_w1(e.G.back(), plane.finest().area, vals, {});
  EXPECT_LT(w1a, 2 * w1e + 3) << "approx W1 " << w1a << ", exact " << w1e;
}

TEST_P(ExactSearchScan, SpeculationMatchesTheSequentialPass) {
  // A pass with a tiny search set (many conflicts and equal counts): 2 threads, batches of
  // 32, against the same on one thread and against the definition (no read sets: the
  // sequential loop, one face after the other).
  const Exemplar& ex = small_exemplar(3);
  const CandidateSet& C = ex.candidates(0);
  const FaceHierarchy plane = plane_target(96, 1);
  const HierarchyLevel& L = plane.level(0);
  const Neighbourhoods N = build_neighbourhoods(L.conn, L.num_faces(), 12);
  EXPECT_EQ(speculative_batch_size(L.num_faces()), 32);
  auto pass = [&](int threads, PassStats* st, bool sequential = false, std::int64_t max_batch = 0) {
    FaceSignal G(L.num_faces());
    Rng rng(9);
    for (RGB& v : G) v = C.refs.empty() ? RGB{} : ex.value(0, C.refs[rng.below(C.size())]);
    std::vector<std::int64_t> choice(L.num_faces(), -1);
    MatchingPass mp;
    mp.reads = sequential ? nullptr : &N;
    mp.max_batch = max_batch;
    mp.build_query = [&](Index f, Query& q) {
      std::vector<float> v(C.dim, 0.f);
      std::vector<bool> missing(12, false);
      const Index* nb = N.of(f);
      for (int t = 0; t < 12; ++t) {
        if (nb[t] == kNone) {
          missing[t] = true;
          continue;
        }
        for (int c = 0; c < 3; ++c) v[3 * t + c] = G[nb[t]][c];
      }
      q = make_query(v, 12, missing);
    };
    mp.commit = [&](Index f, const Match& m) {
      G[f] = ex.value(0, C.refs[m.candidate]);
      choice[f] = m.candidate;
    };
    ExactSearchOptions o = options();  // a deep tree on this small set
    o.leaf_size = 8;
    ExactSearch search(C, o);
    UsageCounter usage(C.size(), penalty_table(2.0));
    const int saved = omp_get_max_threads();
    omp_set_num_threads(threads);
    run_matching_pass(mp, Rng(10).permutation(L.num_faces()), search, usage, st);
    omp_set_num_threads(saved);
    return choice;
  };
  PassStats st;
  const auto two = pass(2, &st);
  EXPECT_EQ(pass(1, nullptr), two);
  EXPECT_EQ(pass(1, nullptr, true), two);
  EXPECT_EQ(st.faces, L.num_faces());
  EXPECT_GT(st.researched, 0);  // some speculation failed and was redone,
  EXPECT_GT(st.ahead, 0);       // some of it ahead of its turn,
  EXPECT_GT(st.ahead_kept, 0);  // and some of that kept
  EXPECT_LE(st.ahead_kept, st.ahead);
  EXPECT_LT(st.ahead, st.researched);
  // Batches of up to 512 here: many results fail, so the batches shrink (to 32 at least).
  PassStats big;
  EXPECT_EQ(pass(2, &big, false, 512), two);
  EXPECT_GT(big.batches, L.num_faces() / 512);
  EXPECT_LT(big.min_batch, 512);
  EXPECT_GE(big.min_batch, 32);
}
