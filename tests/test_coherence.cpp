// The coherent candidates of the approximate search (synth/coherence.h) and the search's
// choice among named candidates (NeighbourSearch::find_among, search.h).
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "surftex/core/error.h"
#include "surftex/core/rng.h"
#include "surftex/eval/metrics.h"
#include "surftex/exemplar/exemplar.h"
#include "surftex/image/image.h"
#include "surftex/pyramid/pyramid.h"
#include "surftex/synth/coherence.h"
#include "surftex/synth/search_approx.h"
#include "surftex/synth/search_exact.h"
#include "surftex/synth/synthesize.h"
#include "surftex/synth/targets.h"
#include "test_util.h"

using namespace surftex;

namespace {

// The centre 64 x 64 of walnut_burl (valid for K = 3).
const Exemplar& exemplar() {
  static const Exemplar ex = [] {
    const Image full = load_image(test::data_file("textures/walnut_burl.png"));
    Image crop(64, 64, RGB{0, 0, 0});
    const int x0 = (full.width - 64) / 2, y0 = (full.height - 64) / 2;
    for (int y = 0; y < 64; ++y)
      for (int x = 0; x < 64; ++x) crop.pixels[y * 64 + x] = full.pixels[(y + y0) * full.width + (x + x0)];
    ExemplarOptions eo;
    eo.levels = 3;
    return Exemplar(crop, eo);
  }();
  return ex;
}

SynthesisResult run(const FaceHierarchy& target, SearchKind kind, int threads, int from = 1) {
  const int saved = omp_get_max_threads();
  omp_set_num_threads(threads);
  SynthesisOptions opt;
  opt.search = kind;
  opt.seed = 7;
  opt.coherent_from_level = from;
  const PyramidOps ops(target);
  SynthesisResult r = synthesize(exemplar(), target, ops, opt);
  omp_set_num_threads(saved);
  return r;
}

// Mean distance (0-255) of the finest complete neighbourhoods of G to their nearest
// candidate, no penalty: how well the result's neighbourhoods look like the sample's.
double neighbourhood_error(const FaceHierarchy& target, const FaceSignal& G) {
  const Exemplar& ex = exemplar();
  const int k = target.num_levels() - 1;
  const HierarchyLevel& L = target.level(k);
  const Neighbourhoods N = build_neighbourhoods(L.conn, L.num_faces(), ex.neighbourhood_sizes()[k]);
  const ExactSearch search(ex.candidates(k));
  const int n = N.size, p = n / 3, dim = 3 * n;
  double sum = 0;
  std::int64_t count = 0;
  Query q;
  q.dim = dim;
  q.rotated.assign(3 * dim, 0.f);
  q.weight.assign(3 * dim, 1.f);
  for (Index f = 0; f < L.num_faces(); ++f) {
    if (!N.complete(f)) continue;
    const Index* nb = N.of(f);
    for (int r = 0; r < 3; ++r)
      for (int s = 0; s < 3; ++s)
        for (int i = 0; i < p; ++i)
          for (int c = 0; c < 3; ++c) q.rotated[r * dim + 3 * (s * p + i) + c] = G[nb[((s + r) % 3) * p + i]][c];
    sum += 255.0 * std::sqrt(static_cast<double>(search.find(q, Penalty{}).raw));
    ++count;
  }
  return count ? sum / static_cast<double>(count) : 0.0;
}

}  // namespace

TEST(CoherenceTable, EveryNeighbourOfAnAnalysisFacePredictsIt) {
  // Synthesis on the analysis grid itself, every face standing for itself: each neighbour,
  // at rotation 0, predicts the face (the neighbourhood walks are the same on both sides).
  const Exemplar& ex = exemplar();
  for (int k = 1; k < ex.num_levels(); ++k) {
    const CandidateSet& C = ex.candidates(k);
    const CoherenceTable table(ex, k);
    const Neighbourhoods& N = ex.neighbourhoods(k);
    const Index na = ex.grid().level(k).num_faces();
    for (int g = 0; g < ex.num_grids(); ++g) {
      std::vector<Source> src(na);
      for (Index f = 0; f < na; ++f) src[f] = {g, f};
      std::vector<std::int64_t> out;
      std::size_t checked = 0;
      for (std::size_t c = 0; c < C.size(); ++c) {
        if (C.refs[c].grid != g) continue;
        table.candidates(N, src, C.refs[c].face, out);
        ASSERT_TRUE(std::binary_search(out.begin(), out.end(), static_cast<std::int64_t>(c)))
            << "level " << k << ", grid " << g << ", candidate " << c;
        ASSERT_TRUE(std::is_sorted(out.begin(), out.end()));
        ASSERT_EQ(std::adjacent_find(out.begin(), out.end()), out.end());
        for (std::int64_t x : out) ASSERT_EQ(C.refs[x].grid, g);  // a source predicts on its own grid
        ++checked;
      }
      EXPECT_GT(checked, 100u);
    }
  }
}

TEST(CoherenceTable, NoSourcesNoCandidates) {
  const Exemplar& ex = exemplar();
  const CoherenceTable table(ex, 1);
  const Neighbourhoods& N = ex.neighbourhoods(1);
  std::vector<Source> src(ex.grid().level(1).num_faces());  // all grid -1
  std::vector<std::int64_t> out{1, 2, 3};
  table.candidates(N, src, 0, out);
  EXPECT_TRUE(out.empty());
  EXPECT_THROW(CoherenceTable(ex, 3), InvalidArgument);  // the sample has levels 0..2
  EXPECT_THROW(CoherenceTable(ex, -1), InvalidArgument);
}

TEST(ApproxSearch, ChoosesTheReferenceBestAmongNamedCandidates) {
  const Exemplar& ex = exemplar();
  const CandidateSet& C = ex.candidates(2);
  const ApproxSearch approx(C);
  const std::vector<double> table = penalty_table(2.0);
  Rng rng(3);
  std::vector<std::uint32_t> counts(C.size());
  for (int i = 0; i < 50; ++i) {
    for (auto& c : counts) c = static_cast<std::uint32_t>(rng.below(3));
    const Penalty p{counts.data(), 0, &table};
    Query q;
    std::vector<std::int64_t> among;
    q.dim = C.dim;
    q.rotated.resize(3 * C.dim);
    q.weight.assign(3 * C.dim, 1.f);
    const float* base = C.feature(rng.below(C.size()));
    for (int r = 0; r < 3; ++r)
      for (int t = 0; t < C.dim; ++t) q.rotated[r * C.dim + t] = base[(t + r * C.dim / 3) % C.dim];
    for (int j = 0; j < 40; ++j) among.push_back(static_cast<std::int64_t>(rng.below(C.size())));
    if (i % 5 == 0) among.push_back(among.front());  // equal distances: lowest index
    std::sort(among.begin(), among.end());
    among.erase(std::unique(among.begin(), among.end()), among.end());
    Match want;
    for (std::int64_t c : among) {
      float d;
      int r;
      best_rotation(q, C.feature(c), d, r);
      const double pd = p.apply(d, c);
      if (pd < want.penalised || (pd == want.penalised && c < want.candidate)) want = {c, r, pd, d};
    }
    const Match got = approx.find_among(q, p, among);
    EXPECT_EQ(got.candidate, want.candidate) << "query " << i;
    EXPECT_EQ(got.rotation, want.rotation) << "query " << i;
    EXPECT_EQ(got.penalised, want.penalised) << "query " << i;
  }
  Query bad;
  bad.dim = C.dim;
  bad.rotated.assign(3 * C.dim, 0.f);
  bad.weight.assign(3 * C.dim, 1.f);
  EXPECT_THROW(approx.find_among(bad, Penalty{}, {static_cast<std::int64_t>(C.size())}), InvalidArgument);
}

TEST(CoherentSynthesis, SameBytesOnOneAndTwoThreadsAndCloseToExact) {
  const FaceHierarchy plane = plane_target(72, 3);  // 72 x 72 x 2 finest faces from 64 px
  const SynthesisResult a1 = run(plane, SearchKind::kApprox, 1);
  const SynthesisResult a2 = run(plane, SearchKind::kApprox, 2);
  for (std::size_t k = 0; k < a1.levels.size(); ++k) EXPECT_EQ(a1.levels[k].choice, a2.levels[k].choice) << k;
  ASSERT_EQ(a1.G.back().size(), a2.G.back().size());
  EXPECT_EQ(0, std::memcmp(a1.G.back().data(), a2.G.back().data(), a1.G.back().size() * sizeof(RGB)));

  // Quality against the exact search (measured: W1 and neighbourhood error within a few per
  // cent; bench/history/approx_quality_036451f.tsv has the figures on every texture of data/).
  const SynthesisResult e = run(plane, SearchKind::kExact, 2);
  const std::vector<RGB> vals = exemplar().face_values(2);
  const double w1a = 255 * histogram_w1(a1.G.back(), plane.finest().area, vals, {});
  const double w1e = 255 * histogram_w1(e.G.back(), plane.finest().area, vals, {});
  EXPECT_LT(w1a, 1.5 * w1e + 1.0) << "approx W1 " << w1a << ", exact " << w1e;
  const double na = neighbourhood_error(plane, a1.G.back()), ne = neighbourhood_error(plane, e.G.back());
  EXPECT_LT(na, 1.25 * ne) << "approx neighbourhood error " << na << ", exact " << ne;
  // Not a copy of the exact result: the coherent choice differs on part of the finest level.
  std::size_t differ = 0;
  for (std::size_t f = 0; f < e.levels.back().choice.size(); ++f) differ += e.levels.back().choice[f] != a1.levels.back().choice[f];
  EXPECT_GT(differ, e.levels.back().choice.size() / 20);
}

TEST(CoherentSynthesis, RejectsANegativeLevel) {
  const FaceHierarchy plane = plane_target(24, 3);
  SynthesisOptions opt;
  opt.search = SearchKind::kApprox;
  opt.coherent_from_level = -1;
  const PyramidOps ops(plane);
  EXPECT_THROW(synthesize(exemplar(), plane, ops, opt), InvalidArgument);
}
