// surftex eval: the metrics of docs/metrics.md on exact cases, the transport solver against
// brute force, the PLY hierarchy rebuild, and every method end to end on a plane and a mesh.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "surftex/core/error.h"
#include "surftex/eval/emd.h"
#include "surftex/eval/evaluate.h"
#include "surftex/eval/metrics.h"
#include "surftex/eval/spectrum.h"
#include "surftex/eval/result.h"
#include "surftex/image/image.h"
#include "surftex/mesh/export.h"
#include "surftex/synth/synthesize.h"
#include "test_util.h"

using namespace surftex;

namespace {

Image texture(const std::string& name) { return load_image(test::data_file("textures/" + name)); }

Exemplar exemplar_of(const Image& img, int levels) {
  ExemplarOptions eo;
  eo.levels = levels;
  return Exemplar(img, eo);
}

// The integer optimum of a tiny transport problem by enumerating every integer plan (the LP
// optimum is attained at an integer vertex: the constraint matrix is totally unimodular).
double brute_transport(const std::vector<int>& a, const std::vector<int>& b, const std::vector<double>& cost) {
  const std::size_t n = a.size(), m = b.size();
  std::vector<int> col = b;
  double best = INFINITY;
  std::function<void(std::size_t, std::size_t, int, double)> rec = [&](std::size_t i, std::size_t j, int left, double c) {
    if (i == n) {
      best = std::min(best, c);
      return;
    }
    if (j == m - 1) {  // the row's remainder goes to the last column
      if (left > col[j]) return;
      col[j] -= left;
      rec(i + 1, 0, i + 1 < n ? a[i + 1] : 0, c + left * cost[i * m + j]);
      col[j] += left;
      return;
    }
    for (int x = 0; x <= std::min(left, col[j]); ++x) {
      col[j] -= x;
      rec(i, j + 1, left - x, c + x * cost[i * m + j]);
      col[j] += x;
    }
  };
  rec(0, 0, a[0], 0.0);
  return best;
}

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

int run_cli(const std::string& args) {
  const std::string cmd = std::string(SURFTEX_CLI) + " " + args + " </dev/null";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

}  // namespace

// ---------------------------------------------------------------- transport / EMD

TEST(Transport, MatchesBruteForceOnTinyCases) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 200; ++trial) {
    const std::size_t n = 1 + rng() % 3, m = 1 + rng() % 4;
    const int total = 1 + static_cast<int>(rng() % 6);
    auto split = [&](std::size_t parts) {  // random composition of `total` into `parts` (zeros allowed)
      std::vector<int> v(parts, 0);
      for (int u = 0; u < total; ++u) ++v[rng() % parts];
      return v;
    };
    const std::vector<int> a = split(n), b = split(m);
    std::vector<double> cost(n * m);
    for (double& c : cost) c = (rng() % 1000) / 10.0;
    const double want = brute_transport(a, b, cost) / total;
    const double got = transport_cost(std::vector<double>(a.begin(), a.end()), std::vector<double>(b.begin(), b.end()), cost);
    ASSERT_NEAR(got, want, 2e-6) << "trial " << trial;  // costs rounded to 2^-20 inside the solver
  }
}

TEST(Transport, OnALineEqualsWasserstein1d) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<std::pair<double, double>> A, B;
    for (int i = 0; i < 40; ++i) A.push_back({(rng() % 10000) / 100.0, 0.1 + (rng() % 100) / 10.0});
    for (int i = 0; i < 55; ++i) B.push_back({(rng() % 10000) / 100.0 + 7.0, 0.1 + (rng() % 100) / 10.0});
    std::vector<double> wa, wb, cost;
    for (auto& p : A) wa.push_back(p.second);
    for (auto& p : B) wb.push_back(p.second);
    for (auto& p : A)
      for (auto& q : B) cost.push_back(std::abs(p.first - q.first));
    EXPECT_NEAR(transport_cost(wa, wb, cost), wasserstein_1d(A, B), 2e-6);
  }
}

TEST(Transport, KnownCasesAndRefusals) {
  // One point to one point: the distance. Half and half across a unit square's diagonal.
  EXPECT_NEAR(transport_cost({1}, {3}, {5.5}), 5.5, 1e-12);
  EXPECT_NEAR(transport_cost({1, 1}, {1, 1}, {0, 2, 2, 0}), 0.0, 1e-12);
  EXPECT_NEAR(transport_cost({1, 1}, {1, 1}, {3, 1, 1, 3}), 1.0, 1e-12);
  EXPECT_NEAR(transport_cost({3, 1}, {1, 3}, {0, 1, 1, 0}), 0.5, 1e-12);
  EXPECT_THROW(transport_cost({}, {1}, {}), InvalidArgument);
  EXPECT_THROW(transport_cost({1}, {1}, {1, 2}), InvalidArgument);
  EXPECT_THROW(transport_cost({-1, 2}, {1}, {1, 1}), InvalidArgument);
  EXPECT_THROW(transport_cost({0}, {1}, {1}), InvalidArgument);
  EXPECT_THROW(transport_cost({1}, {1}, {NAN}), InvalidArgument);
}

TEST(Transport, HistogramBinsAndCentres) {
  // 8-bit codes 0..15 share bin 0, 16 starts bin 1; 255 is in bin 15 (16 bins).
  const std::vector<RGB> v = {{0.f, 15 / 255.f, 16 / 255.f}, {1.f, 1.f, 1.f}};
  const ColourHistogram h = colour_histogram(v, {}, 16);
  ASSERT_EQ(h.bin.size(), 2u);
  EXPECT_EQ(h.bin[0], (0 * 16 + 0) * 16 + 1);
  EXPECT_EQ(h.bin[1], 16 * 16 * 16 - 1);
  EXPECT_DOUBLE_EQ(h.centre(1)[0], 15.5 * 16 - 0.5);
  // Two single colours one bin apart in R: the EMD is one bin width.
  EXPECT_NEAR(histogram_emd_rgb({{0.f, 0.f, 0.f}}, {}, {{20 / 255.f, 0.f, 0.f}}, {}, 16), 16.0, 1e-9);
  // A bin step in all three channels: 16 sqrt(3).
  EXPECT_NEAR(histogram_emd_rgb({{0.f, 0.f, 0.f}}, {}, {{20 / 255.f, 20 / 255.f, 20 / 255.f}}, {}, 16), 16 * std::sqrt(3.0), 1e-9);
  EXPECT_THROW(colour_histogram(v, {1.0}, 16), InvalidArgument);
  EXPECT_THROW(colour_histogram(v, {}, 0), InvalidArgument);
}

// ---------------------------------------------------------------- metrics on exact cases

TEST(Eval, SampleAgainstItselfIsPerfect) {
  const Image img = texture("burlwood.png");
  const Exemplar ex = exemplar_of(img, 4);
  const EvalReport r = evaluate(ex, result_from_image(img, 4));
  EXPECT_NEAR(r.histogram_w1_grid, 0.0, 1e-9);  // the same values, weights normalised differently
  EXPECT_EQ(r.histogram_w1, 0.0);                // the same pixels
  EXPECT_EQ(r.element_size_error, 0.0);
  EXPECT_EQ(r.histogram_emd_rgb, 0.0);
  ASSERT_EQ(r.per_level.size(), 4u);
  for (const LevelEval& l : r.per_level) {
    EXPECT_EQ(l.neighbourhood_error, 0.0) << "level " << l.level;
    EXPECT_EQ(l.measured, static_cast<std::int64_t>(ex.candidates(l.level).size()));
    if (l.level >= 1) EXPECT_NEAR(l.band_energy_ratio, 1.0, 1e-12);
  }
}

// The grid round trip (docs/metrics.md): the sample rendered from its own plane grid as
// `synth --plane` renders a result. The nearest-face render costs the top octave (spectrum
// error well above 0, `high` negative); the inverse render gives the sample back.
TEST(Eval, GridRoundTripFloorOfEachRender) {
  const Image full = texture("bricks.png");
  Image img(128, 128);
  for (int y = 0; y < 128; ++y)
    for (int x = 0; x < 128; ++x) img.at(x, y) = full.at(x, y);
  Image near_img, inv_img;
  const GridFloor near = grid_round_trip(img, 4, PlaneRender::kNearest, &near_img);
  const GridFloor inv = grid_round_trip(img, 4, PlaneRender::kInverse, &inv_img);
  EXPECT_GT(near.spectrum_error, 0.2);
  EXPECT_LT(near.spectrum_high, -0.3) << "the nearest face is smoother than the pixels";
  EXPECT_GT(near.histogram_w1, 0.5);
  EXPECT_LT(inv.spectrum_error, 0.01);
  EXPECT_LT(inv.element_size_error, 0.01);
  EXPECT_LT(inv.histogram_w1, 0.05);
  // evaluate() reports both, for image results.
  const Exemplar ex = exemplar_of(img, 4);
  EvalOptions few;
  few.max_queries = 50;
  const EvalReport r = evaluate(ex, result_from_image(near_img, 4), few);
  EXPECT_DOUBLE_EQ(r.sample_grid_nearest.spectrum_error, near.spectrum_error);
  EXPECT_DOUBLE_EQ(r.sample_grid_inverse.spectrum_error, inv.spectrum_error);
  EXPECT_DOUBLE_EQ(r.spectrum_error, near.spectrum_error) << "the round trip's PNG scores its own floor";
  const nlohmann::json j = nlohmann::json::parse(eval_json(r));
  EXPECT_DOUBLE_EQ(j["sample_grid"]["nearest"]["element_size_error"].get<double>(), near.element_size_error);
  EXPECT_THROW(grid_round_trip(Image(4, 8), 2, PlaneRender::kNearest), InvalidArgument);
}

TEST(Eval, ShiftByTenGivesTheClippedMeanShift) {
  // Bricks has the most light pixels of the shared textures; its 96 px crop at (160, 96) has
  // the most of all 96 px crops on a 32 px lattice: clipping at 255 matters there.
  const Image full = texture("bricks.png");
  Image img(96, 96);
  for (int y = 0; y < 96; ++y)
    for (int x = 0; x < 96; ++x) img.at(x, y) = full.at(160 + x, 96 + y);
  Image shifted = img;
  double pixel_shift = 0;
  for (RGB& p : shifted.pixels)
    for (int c = 0; c < 3; ++c) {
      const float moved = std::min(1.f, p[c] + 10 / 255.f);
      pixel_shift += 255.0 * (double(moved) - p[c]);
      p[c] = moved;
    }
  pixel_shift /= 3.0 * img.pixels.size();
  ASSERT_LT(pixel_shift, 9.7);  // 9.677: 3 % of the mass clipped
  ASSERT_GT(pixel_shift, 9.6);
  const Exemplar ex = exemplar_of(img, 4);
  const ResultTexture res = result_from_image(shifted, 4);
  EvalOptions few;
  few.max_queries = 200;  // the neighbourhoods are not what this test is about
  const EvalReport r = evaluate(ex, res, few);

  // Every face value of the shifted image is >= the original's at the same face, so the 1-D W1
  // per channel is exactly the difference of the means (F_shifted <= F_original everywhere).
  const std::vector<RGB> orig = ex.face_values(3);
  std::vector<RGB> moved;
  for (const FaceSignal& s : res.signals)
    for (std::size_t f = 0; f < s.size(); ++f)
      if (res.on_image.back()[f]) moved.push_back(s[f]);
  ASSERT_EQ(moved.size(), orig.size());
  double mean_diff = 0;
  for (std::size_t i = 0; i < orig.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      ASSERT_GE(moved[i][c], orig[i][c] - 1e-6f);
      mean_diff += double(moved[i][c]) - orig[i][c];
    }
  mean_diff *= 255.0 / (3.0 * orig.size());
  EXPECT_NEAR(r.histogram_w1_grid, mean_diff, 1e-4);
  // And that is the pixels' clipped shift up to the resampling at face centroids.
  EXPECT_NEAR(r.histogram_w1_grid, pixel_shift, 0.1);
  // Against the sample's own pixels it is the clipped shift itself (every pixel moved up).
  EXPECT_NEAR(r.histogram_w1, pixel_shift, 1e-4);

  // EMD bounds: Jensen (the distance of the bin-centre means) below, the plan that moves each
  // face from its bin to its shifted bin above; bins recomputed here from the documented rule.
  auto bin_centre = [](const RGB& v) {
    std::array<double, 3> c{};
    for (int k = 0; k < 3; ++k) {
      const double x = std::clamp(double(v[k]) * 255.0, 0.0, 255.0);
      c[k] = (std::min(15, static_cast<int>(std::floor(x * 16 / 256))) + 0.5) * 16 - 0.5;
    }
    return c;
  };
  std::array<double, 3> ma{}, mb{};
  double upper = 0;
  for (std::size_t i = 0; i < orig.size(); ++i) {
    const auto a = bin_centre(orig[i]), b = bin_centre(moved[i]);
    double d = 0;
    for (int k = 0; k < 3; ++k) ma[k] += a[k], mb[k] += b[k], d += (a[k] - b[k]) * (a[k] - b[k]);
    upper += std::sqrt(d);
  }
  upper /= orig.size();
  double lower = 0;
  for (int k = 0; k < 3; ++k) lower += (ma[k] - mb[k]) * (ma[k] - mb[k]) / (double(orig.size()) * orig.size());
  lower = std::sqrt(lower);
  EXPECT_GT(lower, 10.0);  // about 10 sqrt(3) less clipping
  EXPECT_GE(r.histogram_emd_rgb, lower - 1e-6);
  EXPECT_LE(r.histogram_emd_rgb, upper + 1e-6);
}

TEST(Eval, BlurAndNoiseMoveTheBandEnergies) {
  EvalOptions few;
  few.max_queries = 1000;
  {
    const Image sample = resize_bilinear(texture("gravel.png"), 96, 96);
    const Exemplar ex = exemplar_of(sample, 4);
    // Blurred: 2:1 down and back up takes most of the finest band, less of each coarser one.
    const Image blurred = resize_bilinear(resize_bilinear(sample, 48, 48), 96, 96);
    const EvalReport r = evaluate(ex, result_from_image(blurred, 4), few);
    EXPECT_LT(r.per_level[3].band_energy_ratio, 0.6);
    EXPECT_LT(r.per_level[3].band_energy_ratio, r.per_level[2].band_energy_ratio);
    EXPECT_LT(r.per_level[2].band_energy_ratio, r.per_level[1].band_energy_ratio);
    EXPECT_GT(r.per_level[3].neighbourhood_error, 1.0);
  }
  {
    // Noisy: white noise of +-20 codes adds energy, most in the finest band.
    const Image sample = resize_bilinear(texture("marble_pink.png"), 96, 96);
    const Exemplar ex = exemplar_of(sample, 4);
    Image noisy = sample;
    std::mt19937 rng(1);
    for (RGB& p : noisy.pixels)
      for (int c = 0; c < 3; ++c) p[c] = std::clamp(p[c] + ((rng() % 41) - 20.f) / 255.f, 0.f, 1.f);
    const EvalReport r = evaluate(ex, result_from_image(noisy, 4), few);
    EXPECT_GT(r.per_level[3].band_energy_ratio, 1.5);
    EXPECT_GT(r.per_level[3].band_energy_ratio, r.per_level[1].band_energy_ratio);
    EXPECT_GT(r.per_level[3].neighbourhood_error, 10.0);
  }
}

TEST(Eval, QueriesSubsetIsEvenAndBounded) {
  const Image img = texture("granite.png");
  const Exemplar ex = exemplar_of(img, 3);
  Image other = texture("burlwood.png");
  EvalOptions all, some;
  some.max_queries = 500;
  const ResultTexture res = result_from_image(other, 3);
  const EvalReport ra = evaluate(ex, res, all), rs = evaluate(ex, res, some);
  for (std::size_t k = 0; k < ra.per_level.size(); ++k) {
    EXPECT_EQ(rs.per_level[k].measured, std::min<std::int64_t>(500, ra.per_level[k].complete));
    EXPECT_NEAR(rs.per_level[k].neighbourhood_error, ra.per_level[k].neighbourhood_error,
                0.1 * ra.per_level[k].neighbourhood_error);
  }
}

// ---------------------------------------------------------------- PLY hierarchy rebuild

TEST(Eval, PlyRebuildReproducesTheLevels) {
  test::TempDir dir;
  for (const bool planar : {false, true}) {
    const FaceHierarchy H = planar ? FaceHierarchy::planar_grid(3, 0, 0, 24, 24, 3)
                                   : FaceHierarchy::from_base(test::icosahedron(), 3, SubdivisionRule::kButterfly);
    FaceColours cols(H.finest().num_faces());
    for (std::size_t f = 0; f < cols.size(); ++f) cols[f] = {std::uint8_t(f % 251), std::uint8_t(f * 7 % 256), 200};
    const std::string path = dir.file(planar ? "plane.ply" : "ico.ply");
    write_ply(path, H.finest().mesh, cols);

    const ResultTexture r = load_result(path, 3);
    ASSERT_TRUE(r.multilevel) << r.note;
    ASSERT_EQ(r.hierarchy.num_levels(), 3);
    for (int k = 0; k < 3; ++k) {
      const TriMesh& a = H.level(k).mesh;
      const TriMesh& b = r.hierarchy.level(k).mesh;
      ASSERT_EQ(a.faces, b.faces) << "level " << k;
      ASSERT_EQ(a.num_vertices(), b.num_vertices());
      for (Index v = 0; v < a.num_vertices(); ++v) ASSERT_LT(distance(a.positions[v], b.positions[v]), 1e-5);
      EXPECT_EQ(H.level(k).colour, r.hierarchy.level(k).colour) << "level " << k;
    }
    ASSERT_EQ(r.signals.size(), 1u);
    for (std::size_t f = 0; f < cols.size(); ++f)
      for (int c = 0; c < 3; ++c) ASSERT_EQ(std::lround(r.signals[0][f][c] * 255), cols[f][c]);

    // More levels than the file has: the contract fails below the base, finest level only.
    const ResultTexture deeper = load_result(path, 4);
    EXPECT_FALSE(deeper.multilevel);
    EXPECT_NE(deeper.note.find("finest level only"), std::string::npos);
    EXPECT_EQ(deeper.hierarchy.finest().mesh.faces, H.finest().mesh.faces);
  }
}

TEST(Eval, PlyNotInSurftexOrderFallsBackToFinestLevel) {
  test::TempDir dir;
  const FaceHierarchy H = FaceHierarchy::from_base(test::octahedron(), 3, SubdivisionRule::kButterfly);
  TriMesh m = H.finest().mesh;
  std::rotate(m.faces.begin(), m.faces.begin() + 1, m.faces.end());  // a reordered export
  const std::string path = dir.file("shuffled.ply");
  write_ply(path, m, FaceColours(m.faces.size(), {10, 20, 30}));
  const ResultTexture r = load_result(path, 3);
  EXPECT_FALSE(r.multilevel);
  EXPECT_EQ(r.hierarchy.num_levels(), 1);

  const Image img = texture("granite.png");
  const EvalReport rep = evaluate(exemplar_of(img, 3), r);
  ASSERT_EQ(rep.per_level.size(), 1u);  // the finest level's neighbourhoods only
  EXPECT_EQ(rep.per_level[0].level, 2);
  EXPECT_TRUE(std::isnan(rep.per_level[0].band_energy_ratio));
  EXPECT_GT(rep.histogram_w1, 0.0);
  EXPECT_NE(eval_json(rep).find("finest level only"), std::string::npos);
}

TEST(Eval, RefusesBadInput) {
  test::TempDir dir;
  const Image img = texture("granite.png");
  EXPECT_THROW(result_from_image(Image(20, 20), 4), InvalidArgument);  // needs 24 px for K = 4
  EXPECT_THROW(load_result(dir.file("none.ply"), 3), IoError);
  EXPECT_THROW(load_result(test::data_file("meshes/sphere.obj"), 3), FormatError);
  const Exemplar ex = exemplar_of(img, 3);
  EXPECT_THROW(evaluate(ex, result_from_image(img, 4)), InvalidArgument);  // levels disagree
  EvalReport r;
  EXPECT_THROW(add_synth_stats(r, "{"), FormatError);
  EXPECT_THROW(add_synth_stats(r, "{\"levels\": 3}"), FormatError);
  EXPECT_THROW(add_synth_stats(r, "{\"reuse\": [], \"levels\": \"three\"}"), FormatError);
}

// synth writes its --stats with to_json and eval reads them with parse_synth_stats: one record.
TEST(Eval, SynthStatsRoundTrip) {
  SynthStats s;
  s.levels = 3;
  s.faces_per_level = {10, 40, 160};
  s.analysis_faces_per_level = {5, 20, 80};
  s.seconds = {0.5, 1.25, 2.0, 3.5, 0.25, 7.5};
  s.histogram_w1 = 4.75;
  s.seed = 18446744073709551615ull;
  s.method = "paper";
  s.search = "approx";
  s.approx_from_level = 2;
  s.penalty_base = 2;
  s.passes = {2};
  s.sample = {"a.png", 64, 48, 48};
  s.mesh = "m.obj";
  s.reuse = {{1, 3, 1.5, 0.25}, {2, 7, 2.5, 0.125}};
  s.seconds_per_level = {0.1, 0.2, 0.3};
  s.searches_per_level = {10, 45, 170};
  s.warnings = {"w"};
  const std::string text = to_json(s);
  const SynthStats t = parse_synth_stats(text);
  EXPECT_EQ(to_json(t), text);
  EXPECT_EQ(t.seed, s.seed);
  ASSERT_EQ(t.reuse.size(), 2u);
  EXPECT_EQ(t.reuse[1].never_used, 0.125);
  EXPECT_EQ(t.approx_from_level, 2);
  EXPECT_EQ(t.mesh, std::optional<std::string>("m.obj"));
  s.mesh.reset();
  s.plane = 96;
  EXPECT_EQ(parse_synth_stats(to_json(s)).plane, 96);
  EXPECT_EQ(t.passes, std::vector<int>{2});
  s.passes = {2, 2, 1};  // per level: written and read back as a list
  EXPECT_EQ(parse_synth_stats(to_json(s)).passes, (std::vector<int>{2, 2, 1}));
}

// ---------------------------------------------------------------- every method end to end

TEST(Eval, EveryMethodOnAMeshAndAPlaneThroughTheCli) {
  test::TempDir dir;
  // A 24 px sample (K = 3) keeps the runs short.
  const std::string sample = dir.file("sample.png");
  save_png(resize_bilinear(texture("walnut_burl.png"), 24, 24), sample);
  const std::string sphere = test::data_file("meshes/sphere.obj");
  // Every method on the mesh; the plane (whose methods test_synth covers) with the paper's only.
  for (const std::string& m : method_names()) {
    for (const bool mesh : {true, false}) {
      if (!mesh && m != "paper") continue;
      const std::string base = dir.file(m + (mesh ? "_mesh" : "_plane"));
      const std::string target = mesh ? "--mesh '" + sphere + "' --faces 3000" : "--plane 40";
      ASSERT_EQ(run_cli("synth --sample '" + sample + "' " + target + " --levels 3 --seed 5 --method " + m + " --out '" +
                        base + ".ply' --out '" + base + ".png' --stats '" + base + ".json' --quiet"),
                0)
          << m;
      ASSERT_EQ(run_cli("eval --sample '" + sample + "' --result '" + base + ".ply' --stats '" + base + ".json' --json > '" +
                        base + ".eval.json'"),
                0)
          << m;
      const auto stats = nlohmann::json::parse(slurp(base + ".json"));
      const auto ev = nlohmann::json::parse(slurp(base + ".eval.json"));
      // The requested size: a plane of 40 x 40 px, a mesh of about 3000 faces, in 3 levels.
      const Image png = load_image(base + ".png");
      if (!mesh) {
        EXPECT_EQ(png.width, 40);
        EXPECT_EQ(png.height, 40);
      } else {
        EXPECT_NEAR(stats["faces_per_level"].back().get<double>(), 3000, 600) << m;
      }
      EXPECT_EQ(ev["levels"], 3);
      EXPECT_TRUE(ev["multilevel"].get<bool>()) << m << ": " << ev.value("note", "");
      EXPECT_EQ(ev["result_faces"], stats["faces_per_level"].back()) << m;
      EXPECT_EQ(ev["method"], m);
      EXPECT_EQ(ev["reuse"].size(), stats["reuse"].size());
      for (std::size_t k = 0; k < stats["reuse"].size(); ++k)
        EXPECT_EQ(ev["reuse"][k]["max"].get<double>(), stats["reuse"][k]["max"].get<double>());
      EXPECT_EQ(ev["band_energy_ratio"].size(), 2u);
      EXPECT_EQ(ev["neighbourhood_error"].size(), 3u);
      const double w1 = ev["histogram_w1"].get<double>();
      EXPECT_GT(w1, 0.0);
      EXPECT_LT(w1, 60.0) << m;
      // The PLY holds 8-bit colours, the stats the float ones: at most half a code apart on
      // average, plus what the 8-bit rounding moves in the 1-D distance.
      EXPECT_NEAR(ev["histogram_w1_grid"].get<double>(), stats["histogram_w1"].get<double>(), 0.6) << m;
    }
  }
}

// ---------------------------------------------------------------- element-size error

namespace {
// Squares of `block` px, alternately grey levels lo and hi (a checkerboard), n x n px.
Image checkerboard(int n, int block, float lo = 0.2f, float hi = 0.8f) {
  Image img(n, n);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const float v = ((x / block + y / block) % 2) ? hi : lo;
      img.at(x, y) = RGB{v, v, v};
    }
  return img;
}
}  // namespace

TEST(Elements, OtsuSplitsTwoModes) {
  const float t = otsu_threshold(checkerboard(32, 4, 0.2f, 0.8f));
  EXPECT_GT(t, 0.2f);
  EXPECT_LT(t, 0.8f);
}

TEST(Elements, BlurKeepsAConstantAndIsSymmetric) {
  const Image c = blurred_grey(Image(9, 7, RGB{0.25f, 0.5f, 0.75f}));
  for (const RGB& p : c.pixels) EXPECT_NEAR(p[0], 0.5f, 1e-6f);
  Image dot(9, 9, RGB{0, 0, 0});
  dot.at(4, 4) = RGB{1, 1, 1};
  const Image b = blurred_grey(dot);
  EXPECT_FLOAT_EQ(b.at(3, 4)[0], b.at(5, 4)[0]);
  EXPECT_FLOAT_EQ(b.at(4, 3)[0], b.at(3, 4)[0]);
}

// Squares twice as wide have four times the area: log2 sizes 2 apart in both phases.
TEST(Elements, TwiceTheElementWidthScoresTwo) {
  const ElementReport r = element_size_error(checkerboard(64, 8), checkerboard(128, 16));
  EXPECT_NEAR(r.sample.bright, 6.0, 0.05);  // 64-pixel squares (the blur moves no border pixel)
  EXPECT_NEAR(r.sample.dark, 6.0, 0.05);
  EXPECT_NEAR(r.result.bright, 8.0, 0.05);
  EXPECT_NEAR(r.error, 2.0, 0.05);
}

// Windows of the sample's size: a verbatim 2 x 2 tiling of the sample scores 0, though its
// regions run across the tiles' borders.
TEST(Elements, TilingTheSampleScoresZero) {
  const Image s = texture("gravel.png");
  Image crop(64, 64), tiled(128, 128);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) crop.at(x, y) = s.at(x + 40, y + 40);
  for (int y = 0; y < 128; ++y)
    for (int x = 0; x < 128; ++x) tiled.at(x, y) = crop.at(x % 64, y % 64);
  const ElementReport r = element_size_error(crop, crop);
  EXPECT_EQ(r.error, 0.0);
  // (The blur of the tiling differs from the crop's only within 3 px of the tile borders.)
  EXPECT_LT(element_size_error(crop, tiled).error, 0.15);
  EXPECT_THROW(element_size_error(tiled, crop), InvalidArgument);  // result smaller than the sample
  // Noise instead of gravel: far smaller elements.
  Image noise(128, 128);
  std::mt19937 rng(3);
  for (RGB& p : noise.pixels) {
    const float v = static_cast<float>(rng() % 256) / 255.f;
    p = RGB{v, v, v};
  }
  EXPECT_GT(element_size_error(crop, noise).error, 1.0);
}

// ---------------------------------------------------------------- spectrum error

namespace {
Image crop_of(const Image& s, int n, int x0, int y0) {
  Image c(n, n);
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) c.at(x, y) = s.at(x + x0, y + y0);
  return c;
}
// Blurred (Gaussian, sigma px) and grey: the spectrum is of the grey image, and the blur is
// linear, so blurring the grey image is blurring the colours.
Image blurred(const Image& img, double sigma) { return blurred_grey(img, sigma); }
}  // namespace

// White noise of variance s^2 has power s^2 on every ring (the Hann window's normalisation).
TEST(Spectrum, WhiteNoiseIsFlatAtItsVariance) {
  Image noise(128, 128);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  for (RGB& p : noise.pixels) {
    const float v = u(rng);
    p = RGB{v, v, v};
  }
  const std::vector<double> p = radial_power_spectrum(noise, 0, 0, 128, 128);
  ASSERT_EQ(p.size(), 64u);
  for (std::size_t r = 4; r < p.size(); ++r) EXPECT_NEAR(p[r], 1.0 / 12.0, 0.5 / 12.0) << "ring " << r + 1;
  EXPECT_THROW(radial_power_spectrum(noise, 100, 0, 64, 64), InvalidArgument);  // outside the image
  EXPECT_THROW(radial_power_spectrum(noise, 0, 0, 3, 64), InvalidArgument);
}

TEST(Spectrum, IdenticalContrastOtherCropBlurAndNoise) {
  const Image g = texture("gravel.png");
  const Image crop = crop_of(g, 96, 40, 40);
  const SpectrumReport same = spectrum_error(crop, crop);
  EXPECT_EQ(same.error, 0.0);
  ASSERT_EQ(same.sample.size(), 24u);  // Welch: sub-windows of 48 px, rings 1 .. 24
  // Half the contrast: the same shape of spectrum (the level is the histogram's business).
  Image flat = crop;
  for (RGB& p : flat.pixels)
    for (float& c : p) c = 0.5f + 0.5f * (c - 0.5f);
  EXPECT_LT(spectrum_error(crop, flat).error, 1e-4);
  // Another crop of the same texture: the same spectrum up to the sampling noise.
  EXPECT_LT(spectrum_error(crop, crop_of(g, 96, 140, 150)).error, 0.3);
  // Blur takes power off the high rings, the more the wider; it scores clearly worse.
  const SpectrumReport b1 = spectrum_error(crop, blurred(crop, 1.0)), b2 = spectrum_error(crop, blurred(crop, 2.0));
  EXPECT_GT(b1.error, 1.0);
  EXPECT_GT(b2.error, b1.error + 1.0);
  EXPECT_LT(b1.high, -1.0);                        // the result has less power at the top
  EXPECT_LT(std::abs(b1.low), std::abs(b1.high));  // and nearly the same share at the bottom
  // White noise of the sample's variance: too much power at the top, too little at the
  // bottom.
  auto grey = [](const RGB& p) { return (double(p[0]) + p[1] + p[2]) / 3.0; };
  double mean = 0, var = 0;
  for (const RGB& p : crop.pixels) mean += grey(p);
  mean /= static_cast<double>(crop.pixels.size());
  for (const RGB& p : crop.pixels) var += (grey(p) - mean) * (grey(p) - mean);
  var /= static_cast<double>(crop.pixels.size());
  Image noise(96, 96);
  std::mt19937 rng(3);
  std::normal_distribution<double> n(mean, std::sqrt(var));
  for (RGB& p : noise.pixels) {
    const float v = static_cast<float>(n(rng));
    p = RGB{v, v, v};
  }
  const SpectrumReport wn = spectrum_error(crop, noise);
  EXPECT_GT(wn.error, 1.0);
  EXPECT_GT(wn.high, 0.5);
  EXPECT_LT(wn.low, -0.5);
  Image big(192, 192);
  EXPECT_THROW(spectrum_error(big, crop), InvalidArgument);  // result smaller than the sample
  EXPECT_THROW(spectrum_error(Image(), crop), InvalidArgument);
}
