// The outputs in the programs people open them with: every kind of GLB the tool writes passes
// the Khronos glTF validator (npm gltf-validator) with 0 errors and 0 warnings, and the viewer
// page (tools/web/make_viewer.mjs, as `make demo` writes it) shows the textured model with the
// sample's colours in headless Chromium. Skipped, with the reason, where node, the npm
// packages (scripts/install-deps.sh) or Chromium are missing.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "surftex/image/image.h"
#include "test_util.h"

using namespace surftex;
namespace fs = std::filesystem;

namespace {

const std::string kRoot = fs::path(SURFTEX_REPO_DATA).parent_path().string();
const std::string kWeb = kRoot + "/tools/web";

std::string quote(const std::string& s) { return "'" + s + "'"; }

bool have(const std::string& program) {
  return std::system(("command -v " + program + " >/dev/null 2>&1").c_str()) == 0;
}

/// Runs a command; returns its exit status and its output (stdout and stderr).
int run(const std::string& cmd, std::string* output, const test::TempDir& d) {
  const std::string log = d.file("log.txt");
  const int status = std::system((cmd + " >" + quote(log) + " 2>&1").c_str());
  if (output) *output = test::read_file(log);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

#define SKIP_WITHOUT_NODE()                                                                          \
  do {                                                                                             \
    if (!have("node")) GTEST_SKIP() << "node is not installed (scripts/install-deps.sh installs it)"; \
    if (!fs::exists(kWeb + "/node_modules/gltf-validator") || !fs::exists(kWeb + "/node_modules/three")) \
      GTEST_SKIP() << "tools/web/node_modules is missing: run scripts/install-deps.sh (npm ci)";   \
  } while (0)

}  // namespace

TEST(Web, EveryKindOfGlbPassesTheKhronosValidator) {
  SKIP_WITHOUT_NODE();
  test::TempDir d;
  const std::string cli = SURFTEX_CLI, sample = quote(test::data_file("textures/granite.png"));
  std::string out;
  // The input mesh with a new atlas, the synthesis surface, then a mesh with its own UVs
  // (the first run's OBJ) and a JPEG texture, and a plane's surface.
  ASSERT_EQ(run(cli + " synth --quiet --sample " + sample + " --mesh " + quote(test::data_file("meshes/mech_holes.obj")) +
                    " --faces 4000 --levels 2 --out " + quote(d.file("atlas.glb")) + " --out " + quote(d.file("atlas.obj")) +
                    " --out " + quote(d.file("holes.surface.glb")),
                &out, d),
            0)
      << out;
  ASSERT_EQ(run(cli + " synth --quiet --sample " + sample + " --mesh " + quote(d.file("atlas.obj")) +
                    " --faces 2000 --levels 2 --texture-jpeg 90 --out " + quote(d.file("own_uvs.glb")),
                &out, d),
            0)
      << out;
  ASSERT_EQ(run(cli + " synth --quiet --sample " + sample + " --plane 24 --levels 2 --out " + quote(d.file("plane.surface.glb")),
                &out, d),
            0)
      << out;
  const int code = run("node " + quote(kWeb + "/validate.mjs") + " " + quote(d.file("atlas.glb")) + " " +
                           quote(d.file("own_uvs.glb")) + " " + quote(d.file("holes.surface.glb")) + " " +
                           quote(d.file("plane.surface.glb")),
                       &out, d);
  EXPECT_EQ(code, 0) << out;
  std::istringstream lines(out);
  int files = 0;
  for (std::string line; std::getline(lines, line);)
    if (line.find(".glb: ") != std::string::npos) {
      ++files;
      EXPECT_NE(line.find(": 0 errors, 0 warnings"), std::string::npos) << line;
    }
  EXPECT_EQ(files, 4) << out;
}

TEST(Web, ViewerPageShowsTheModelWithTheSamplesColours) {
  SKIP_WITHOUT_NODE();
  std::string browser;
  for (const char* b : {"chromium", "chromium-browser", "google-chrome"})
    if (have(b)) {
      browser = b;
      break;
    }
  if (browser.empty()) GTEST_SKIP() << "Chromium is not installed (scripts/install-deps.sh installs Debian's chromium)";
  test::TempDir d;
  const std::string sample = test::data_file("textures/walnut_burl.png");
  std::string out;
  ASSERT_EQ(run(std::string(SURFTEX_CLI) + " synth --quiet --sample " + quote(sample) + " --mesh " +
                    quote(test::data_file("meshes/bunny.obj")) + " --faces 6000 --levels 3 --texture-size 1024 --out " +
                    quote(d.file("bunny.glb")),
                &out, d),
            0)
      << out;
  ASSERT_EQ(run("node " + quote(kWeb + "/make_viewer.mjs") + " " + quote(d.file("bunny.glb")) + " " + quote(d.file("index.html")),
                &out, d),
            0)
      << out;
  // The screenshot: the page's first frame as the canvas drew it, fetched by
  // tools/web/snapshot.mjs over Chromium's DevTools pipe once the page says it is ready
  // (Chromium's own --screenshot with a virtual-time budget sometimes fired before the texture
  // was decoded, giving an empty grey picture of a page that did draw its model).
  const std::string shot = d.file("shot.png");
  const int code = run("node " + quote(kWeb + "/snapshot.mjs") + " " + browser + " " + quote(d.file("index.html")) + " " +
                           quote(shot) + " 300",
                       &out, d);
  ASSERT_EQ(code, 0) << out;
  ASSERT_TRUE(fs::exists(shot)) << out;
  const Image img = load_image(shot);
  ASSERT_GE(img.width, 200);
  ASSERT_GE(img.height, 200);
  // The model: pixels away from the #d9d9d9 background.
  const RGB bg = img.at(2, 2);
  double n = 0, r = 0, g = 0, b = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const RGB& p = img.at(x, y);
      if (std::fabs(p[0] - bg[0]) + std::fabs(p[1] - bg[1]) + std::fabs(p[2] - bg[2]) < 0.08) continue;
      ++n, r += p[0], g += p[1], b += p[2];
    }
  const double covered = n / (static_cast<double>(img.width) * img.height);
  EXPECT_GT(covered, 0.1) << "the model covers too little of the screenshot";
  ASSERT_GT(n, 0);
  // Its colours: the chromaticity of the rendered model against the sample's (lighting
  // scales the brightness, not the hue, much).
  const Image s = load_image(sample);
  double sr = 0, sg = 0, sb = 0;
  for (const RGB& p : s.pixels) sr += p[0], sg += p[1], sb += p[2];
  const double ss = sr + sg + sb, ms = r + g + b;
  EXPECT_NEAR(r / ms, sr / ss, 0.05) << "red share";
  EXPECT_NEAR(g / ms, sg / ss, 0.05) << "green share";
  std::printf("[ viewer   ] model covers %.1f %% of the screenshot; r, g, b shares %.3f %.3f %.3f (sample %.3f %.3f %.3f)\n",
              100 * covered, r / ms, g / ms, b / ms, sr / ss, sg / ss, sb / ss);
}
