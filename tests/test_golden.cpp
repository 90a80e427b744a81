// Golden outputs: small end-to-end jobs whose output bytes are pinned by their FNV-1a hash, so
// that an unintended change of output fails `make test` (the benchmarks' hashes cover the large
// cases). When a change of output is intended (a new method default, a geometry fix), run this
// test, check the new result by eye and with `surftex eval`, paste the hash it prints, and say
// in the commit why the output changed. Never update a hash only to make the test pass.
//
// The hashes hold for this project's Release build on x86-64 (any thread count: the outputs
// do not depend on it). Another compiler or -ffast-math may round differently.
#include <gtest/gtest.h>

#include <omp.h>

#include <string>

#include "surftex/core/hash.h"
#include "surftex/pipeline/job.h"
#include "test_util.h"

using namespace surftex;

namespace {

struct Golden {
  const char* name;
  const char* sample;
  const char* mesh;  // nullptr: a plane
  int plane;
  std::int64_t faces;
  int levels;
  SearchKind search;
  const char* out_ext;
  const char* hash;
  /// false: the paper's method and the nearest render, pinned (--method paper stays byte for
  /// byte, issue 21); true: whatever the job's defaults are (this hash moves when they do).
  bool job_defaults = false;
};

void PrintTo(const Golden& g, std::ostream* os) { *os << g.name; }

std::string run_job(const Golden& g, const test::TempDir& d, int threads) {
  const int saved = omp_get_max_threads();
  omp_set_num_threads(threads);
  SynthJob job;
  job.sample = test::data_file(std::string("textures/") + g.sample);
  if (g.mesh) job.mesh = test::data_file(std::string("meshes/") + g.mesh);
  if (g.plane > 0) job.plane = g.plane;
  if (g.faces > 0) job.faces = g.faces;
  job.levels = g.levels;
  job.synthesis.seed = 11;
  job.synthesis.search = g.search;
  if (!g.job_defaults) {
    job.synthesis.method = Method::kPaper;
    if (g.plane > 0) job.plane_render = PlaneRender::kNearest;
  }
  const std::string out = d.file(std::string(g.name) + "_" + std::to_string(threads) + g.out_ext);
  job.outputs = {out};
  run_synth_job(job);
  omp_set_num_threads(saved);
  return test::read_file(out);
}

class GoldenOutput : public ::testing::TestWithParam<Golden> {};

}  // namespace

TEST_P(GoldenOutput, BytesMatchThePinnedHash) {
  const Golden& g = GetParam();
  test::TempDir d;
  const std::string bytes = run_job(g, d, 2);
  ASSERT_FALSE(bytes.empty());
  EXPECT_EQ(hash_hex(bytes), g.hash) << g.name << ": the output changed (see the comment at the top of this file)";
}

// The exact search is the brute-force reference's choice: the same bytes on one thread.
TEST(GoldenOutput, ExactPlaneEqualsBruteForceOnOneThread) {
  const Golden exact{"p", "burlwood.png", nullptr, 32, 0, 3, SearchKind::kExact, ".png", ""};
  Golden brute = exact;
  brute.search = SearchKind::kBrute;
  test::TempDir d;
  EXPECT_EQ(run_job(exact, d, 1), run_job(brute, d, 1));
}

INSTANTIATE_TEST_SUITE_P(
    Jobs, GoldenOutput,
    ::testing::Values(
        Golden{"plane_exact", "burlwood.png", nullptr, 48, 0, 3, SearchKind::kExact, ".png", "31cee87f7ce3f270"},
        Golden{"plane_approx", "marble_pink.png", nullptr, 64, 0, 3, SearchKind::kApprox, ".png", "0c0be342834f3a54"},
        Golden{"sphere", "granite.png", "sphere.obj", 0, 3000, 3, SearchKind::kExact, ".ply", "de60bfb05ce6e78c"},
        Golden{"bunny", "walnut_burl.png", "bunny.obj", 0, 4000, 3, SearchKind::kExact, ".ply", "91aa5e4428e4ed36"},
        Golden{"plane_defaults", "bricks.png", nullptr, 48, 0, 3, SearchKind::kExact, ".png", "89de9d3e037a6bbf", true}),
    [](const ::testing::TestParamInfo<Golden>& i) { return std::string(i.param.name); });
