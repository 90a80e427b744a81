// The command-line tool end to end: good runs, determinism, and every kind of bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include <assimp/Importer.hpp>
#include <assimp/scene.h>

#include "surftex/mesh/io.h"
#include "test_util.h"

using namespace surftex;
namespace fs = std::filesystem;

namespace {

struct Outcome {
  int code;
  std::string err;
  std::string out;
};

std::string quote(const std::string& s) { return "'" + s + "'"; }

Outcome run(const std::string& args, const test::TempDir& dir) {
  const std::string out = dir.file("stdout.txt"), err = dir.file("stderr.txt");
  const std::string cmd = std::string(SURFTEX_CLI) + " " + args + " >" + quote(out) + " 2>" + quote(err) + " </dev/null";
  const int status = std::system(cmd.c_str());
  auto slurp = [](const std::string& p) {
    std::ifstream f(p);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
  };
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  Outcome o{code, slurp(err), slurp(out)};
  fs::remove(out);
  fs::remove(err);
  return o;
}

std::size_t files_in(const test::TempDir& d) {
  std::size_t n = 0;
  for (auto& e : fs::directory_iterator(d.path())) n += e.is_regular_file();
  return n;
}

const std::string kSample = test::data_file("textures/granite.png");

// A failed command: non-zero exit, one line on stderr naming the problem, no file written.
void expect_refusal(const std::string& args, const std::string& needle) {
  test::TempDir d;
  const Outcome o = run(args, d);
  EXPECT_NE(o.code, 0) << args;
  EXPECT_LT(o.code, 128) << "crashed: " << args;
  EXPECT_NE(o.err.find("error"), std::string::npos) << o.err;
  EXPECT_NE(o.err.find(needle), std::string::npos) << "expected '" << needle << "' in: " << o.err;
  // Exactly one error line (progress lines may come before it).
  std::istringstream lines(o.err);
  int error_lines = 0;
  for (std::string line; std::getline(lines, line);) error_lines += line.find("error") != std::string::npos;
  EXPECT_EQ(error_lines, 1) << o.err;
  EXPECT_EQ(files_in(d), 0u) << args;
}

}  // namespace

TEST(Cli, HelpAndVersion) {
  test::TempDir d;
  Outcome o = run("--help", d);
  EXPECT_EQ(o.code, 0);
  EXPECT_NE(o.out.find("synth"), std::string::npos);
  o = run("--version", d);
  EXPECT_EQ(o.code, 0);
  EXPECT_NE(o.out.find("surftex "), std::string::npos);
  o = run("synth --help", d);
  EXPECT_EQ(o.code, 0);
  EXPECT_NE(o.out.find("--sample"), std::string::npos);
}

TEST(Cli, PlaneRunWritesEveryOutputDeterministically) {
  test::TempDir d;
  const std::string a = d.file("a.png"), b = d.file("b.png"), ply = d.file("a.ply"), glb = d.file("a.surface.glb"), js = d.file("a.json");
  const std::string common = "synth --sample " + quote(kSample) + " --plane 24 --levels 3 --seed 5 --quiet";
  Outcome o = run(common + " --out " + quote(a) + " --out " + quote(ply) + " --out " + quote(glb) + " --stats " + quote(js), d);
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_TRUE(o.err.empty()) << o.err;  // --quiet
  o = run(common + " --out " + quote(b), d);
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_EQ(test::read_file(a), test::read_file(b));
  o = run("synth --sample " + quote(kSample) + " --plane 24 --levels 3 --seed 6 --quiet --out " + quote(b), d);
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_NE(test::read_file(a), test::read_file(b));
  const auto j = nlohmann::json::parse(test::read_file(js));
  for (const char* key : {"levels", "faces_per_level", "analysis_faces_per_level", "seconds", "histogram_w1", "seed", "method"})
    EXPECT_TRUE(j.contains(key)) << key;
  for (const char* key : {"load", "remesh", "analysis", "synthesis", "write", "total"}) EXPECT_TRUE(j["seconds"].contains(key)) << key;
  EXPECT_EQ(j["levels"], 3);
  EXPECT_EQ(j["seed"], 5);
  EXPECT_EQ(j["method"], "appearance");  // the default (docs/method.md "Defaults")
  EXPECT_EQ(j["passes"], nlohmann::json::array({2, 2, 1}));
  const MeshData m = read_mesh_file(ply);
  EXPECT_EQ(m.mesh.num_faces(), j["faces_per_level"][2].get<int>());
  EXPECT_EQ(m.face_colours.size(), static_cast<std::size_t>(m.mesh.num_faces()));
  // Every face is searched at least once per pass; the speculation searches some again.
  ASSERT_EQ(j["searches_per_level"].size(), 3u);
  std::int64_t again = 0;
  for (int k = 0; k < 3; ++k) {
    const std::int64_t once = j["faces_per_level"][k].get<std::int64_t>() * j["passes"][k].get<std::int64_t>();
    const std::int64_t searches = j["searches_per_level"][k].get<std::int64_t>();
    EXPECT_GE(searches, once) << k;
    again += searches - once;
  }
  EXPECT_GT(again, 0);
  // --render nearest (the default is inverse) changes the PNG only: the same faces (PLY),
  // other pixels; --render inverse is the default's bytes.
  const std::string c = d.file("c.png"), cply = d.file("c.ply"), i = d.file("i.png");
  o = run(common + " --render nearest --out " + quote(c) + " --out " + quote(cply), d);
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_EQ(test::read_file(ply), test::read_file(cply));
  EXPECT_NE(test::read_file(a), test::read_file(c));
  o = run(common + " --render inverse --out " + quote(i), d);
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_EQ(test::read_file(a), test::read_file(i));
}

TEST(Cli, MeshRunPlyHasSubdividedFacesWithColours) {
  test::TempDir d;
  const std::string ply = d.file("s.ply"), png = d.file("s.png"), js = d.file("s.json");
  const Outcome o = run("synth --sample " + quote(kSample) + " --mesh " + quote(test::data_file("meshes/sphere.obj")) +
                            " --faces 3000 --levels 3 --out " + quote(ply) + " --out " + quote(png) + " --stats " + quote(js),
                        d);
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_NE(o.err.find("level 3/3"), std::string::npos) << o.err;  // progress, one line per level
  const auto j = nlohmann::json::parse(test::read_file(js));
  const int base = j["faces_per_level"][0].get<int>();
  const MeshData m = read_mesh_file(ply);
  EXPECT_EQ(m.mesh.num_faces(), 16 * base);
  EXPECT_EQ(m.face_colours.size(), static_cast<std::size_t>(m.mesh.num_faces()));
  EXPECT_GT(fs::file_size(png), 10000u);
}

TEST(Cli, TexturedOutputsKeepTheInputMeshAndItsUvs) {
  // A UV sphere with dyadic UVs (exact in float): the .obj and .glb outputs hold its own
  // vertices, faces and UVs (read back with assimp), with the texture next to them.
  test::TempDir d;
  const test::UvSphere s = test::uv_sphere(16, 32, 0.0f, 1.0f, 0.0f, 1.0f);
  const std::string in = test::write_uv_sphere_obj(d.file("in.obj"), s);
  const std::string obj = d.file("t.obj"), glb = d.file("t.glb"), js = d.file("t.json");
  const Outcome o = run("synth --sample " + quote(kSample) + " --mesh " + quote(in) +
                            " --faces 3000 --levels 2 --texture-size 128 --quiet --out " + quote(obj) + " --out " +
                            quote(glb) + " --stats " + quote(js),
                        d);
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_TRUE(fs::exists(d.file("t.mtl")));
  EXPECT_TRUE(fs::exists(d.file("t.png")));
  const auto j = nlohmann::json::parse(test::read_file(js));
  EXPECT_EQ(j["texture"]["size"], 128);
  EXPECT_EQ(j["texture"]["uv_source"], "input");
  EXPECT_EQ(j["texture"]["texels_overlapping"], 0);
  Assimp::Importer ref;
  const aiScene* a = ref.ReadFile(in, 0);
  ASSERT_TRUE(a);
  for (const std::string& out : {obj, glb}) {
    Assimp::Importer imp;
    const aiScene* b = imp.ReadFile(out, 0);
    ASSERT_TRUE(b) << imp.GetErrorString();
    ASSERT_EQ(b->mNumMeshes, 1u);
    const aiMesh &ma = *a->mMeshes[0], &mb = *b->mMeshes[0];
    ASSERT_EQ(mb.mNumFaces, ma.mNumFaces) << out;
    ASSERT_TRUE(mb.HasTextureCoords(0)) << out;
    for (unsigned f = 0; f < ma.mNumFaces; ++f)
      for (int i = 0; i < 3; ++i) {
        const unsigned va = ma.mFaces[f].mIndices[i], vb = mb.mFaces[f].mIndices[i];
        EXPECT_EQ(mb.mTextureCoords[0][vb].x, ma.mTextureCoords[0][va].x) << out << " face " << f;
        EXPECT_EQ(mb.mTextureCoords[0][vb].y, ma.mTextureCoords[0][va].y) << out << " face " << f;
        EXPECT_NEAR(mb.mVertices[vb].x, ma.mVertices[va].x, 1e-6) << out;
        EXPECT_NEAR(mb.mVertices[vb].y, ma.mVertices[va].y, 1e-6) << out;
        EXPECT_NEAR(mb.mVertices[vb].z, ma.mVertices[va].z, 1e-6) << out;
      }
  }
  // A mesh without UVs gets an atlas.
  const Outcome o2 = run("synth --sample " + quote(kSample) + " --mesh " + quote(test::data_file("meshes/sphere.obj")) +
                             " --faces 3000 --levels 2 --quiet --out " + quote(d.file("a.glb")) + " --stats " + quote(js),
                         d);
  ASSERT_EQ(o2.code, 0) << o2.err;
  const auto j2 = nlohmann::json::parse(test::read_file(js));
  EXPECT_EQ(j2["texture"]["uv_source"], "atlas");
  EXPECT_EQ(j2["texture"]["size"], 256);  // the default for 3000 finest faces
  EXPECT_GT(j2["texture"]["atlas"]["charts"].get<int>(), 1);
}

TEST(Cli, MirroredUvIslandsWarnAndOnePointWins) {
  // The UV sphere with its u folded at 0.5 (u -> min(u, 1 - u)): the two halves of the
  // sphere are mirrored onto one island. The run succeeds, counts the texels claimed twice
  // and says on stderr what happens to them (issue 20, item 2).
  test::TempDir d;
  test::UvSphere s = test::uv_sphere(16, 32, 0.0f, 1.0f, 0.0f, 1.0f);
  for (auto& f : s.uvs)
    for (UV& uv : f) uv[0] = std::min(uv[0], 1.0f - uv[0]);
  const std::string in = test::write_uv_sphere_obj(d.file("mirrored.obj"), s);
  const std::string js = d.file("m.json");
  const Outcome o = run("synth --sample " + quote(kSample) + " --mesh " + quote(in) +
                            " --faces 3000 --levels 2 --texture-size 128 --out " + quote(d.file("m.glb")) + " --stats " +
                            quote(js),
                        d);
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_NE(o.err.find("overlapping or mirrored islands"), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("lowest-numbered face"), std::string::npos) << o.err;
  const auto j = nlohmann::json::parse(test::read_file(js));
  EXPECT_EQ(j["texture"]["uv_source"], "input");
  // About half of the island's texels: every texel of the folded island but its seams.
  EXPECT_GT(j["texture"]["texels_overlapping"].get<std::int64_t>(), j["texture"]["texels_covered"].get<std::int64_t>() / 3);
}

TEST(Cli, BadInputIsRefusedCleanly) {
  test::TempDir d;
  const std::string out = " --out " + quote(d.file("x.png"));
  const std::string plane = " --plane 16 --levels 2";
  expect_refusal("synth --sample /nonexistent/sample.png" + plane + out, "/nonexistent/sample.png");
  const std::string garbage = d.file("garbage.png");
  std::ofstream(garbage) << "this is not an image";
  expect_refusal("synth --sample " + quote(garbage) + plane + out, "garbage.png");
  expect_refusal("synth --sample " + quote(kSample) + " --mesh /nonexistent/m.obj" + out, "/nonexistent/m.obj");
  const std::string bad_mesh = d.file("bad.obj");
  std::ofstream(bad_mesh) << "v 0 0 0\nv 1 0\nf 1 2 9\n";
  expect_refusal("synth --sample " + quote(kSample) + " --mesh " + quote(bad_mesh) + out, "bad.obj");
  expect_refusal("synth --sample " + quote(kSample) + " --mesh " + quote(bad_mesh) + plane + out, "excludes");
  expect_refusal("synth --sample " + quote(kSample) + out, "--mesh");
  expect_refusal("synth --sample " + quote(kSample) + plane + " --out " + quote(d.file("x.xyz")), "x.xyz");
  expect_refusal("synth --sample " + quote(kSample) + plane + " --out /nonexistent/dir/x.png", "/nonexistent/dir");
  expect_refusal("synth --sample " + quote(kSample) + " --plane 16 --levels 0" + out, "levels");
  expect_refusal("synth --sample " + quote(kSample) + " --plane 16 --levels abc" + out, "levels");
  expect_refusal("synth --sample " + quote(kSample) + " --plane -5" + out, "plane");
  expect_refusal("synth --sample " + quote(kSample) + " --mesh " + quote(test::data_file("meshes/sphere.obj")) + " --faces -3" + out, "faces");
  expect_refusal("synth --sample " + quote(kSample) + plane + " --method magic" + out, "magic");
  expect_refusal("synth --sample " + quote(kSample) + plane + " --search psychic" + out, "psychic");
  expect_refusal("synth --sample " + quote(kSample) + plane + " --render blurry" + out, "blurry");
  // The default method (appearance) gives way to the paper's with --direction; asked for, it is refused.
  expect_refusal("synth --sample " + quote(kSample) + plane + " --method appearance --direction 30" + out, "--method paper");
  EXPECT_EQ(run("synth --sample " + quote(kSample) + plane + " --direction 30 --quiet" + out, d).code, 0);
  expect_refusal("synth --sample " + quote(kSample) + " --mesh " + quote(test::data_file("meshes/sphere.obj")) +
                     " --faces 500 --levels 2 --render inverse" + out,
                 "--render applies to --plane");
  expect_refusal("synth --sample " + quote(kSample) + plane + out + " --stats " + quote(d.file("s.txt")), "json");
  const std::string sphere = " --mesh " + quote(test::data_file("meshes/sphere.obj")) + " --faces 500 --levels 2";
  expect_refusal("synth --sample " + quote(kSample) + sphere + " --texture-size 1000 --out " + quote(d.file("x.glb")),
                 "power of two");
  expect_refusal("synth --sample " + quote(kSample) + sphere + " --texture-size 16384 --out " + quote(d.file("x.glb")),
                 "16384");
  expect_refusal("synth --sample " + quote(kSample) + plane + " --out " + quote(d.file("x.glb")), "--mesh");
  expect_refusal("synth --sample " + quote(kSample) + sphere + " --out " + quote(d.file("x.obj")) + " --out " +
                     quote(d.file("x.png")),
                 "x.png");
  expect_refusal("frobnicate", "frobnicate");
  expect_refusal("info /nonexistent/m.obj", "/nonexistent/m.obj");
  // Every range is the library's (core/limits.h): the same message whatever the caller.
  const std::string sphere_mesh = quote(test::data_file("meshes/sphere.obj"));
  expect_refusal("synth --sample " + quote(kSample) + " --mesh " + sphere_mesh + " --faces 0" + out, "--faces must be positive");
  expect_refusal("synth --sample " + quote(kSample) + " --plane 0" + out, "--plane needs a positive size");
  expect_refusal("synth --sample " + quote(kSample) + " --plane 16 --levels 9" + out, "--levels must be between 1 and 8");
  expect_refusal("synth --sample " + quote(kSample) + " --plane 16 --penalty 0.5" + out, "--penalty must be a number in [1, 1e6]");
  expect_refusal("synth --sample " + quote(kSample) + " --plane 16 --passes 17" + out, "--passes must be between 1 and 16");
  expect_refusal("synth --sample " + quote(kSample) + " --plane 16 --search approx --approx-from 0" + out, "--approx-from");
  expect_refusal("info " + sphere_mesh + " --faces 1000 --levels 9", "--levels must be between 1 and 8");
  expect_refusal("info " + sphere_mesh + " --faces -1", "--faces must be positive");
  expect_refusal("eval --sample " + quote(kSample) + " --result " + quote(kSample) + " --levels 0", "--levels must be between 1 and 8");
  expect_refusal("eval --sample " + quote(kSample) + " --result " + quote(kSample) + " --bins 0", "bins");
}

TEST(Cli, FailedRunKeepsExistingOutput) {
  test::TempDir d;
  const std::string target = d.file("keep.png");
  std::ofstream(target) << "precious";
  const std::string garbage = d.file("garbage.jpg");
  std::ofstream(garbage) << "\xff\xd8\xff not really";
  const Outcome o = run("synth --sample " + quote(garbage) + " --plane 16 --levels 2 --out " + quote(target), d);
  EXPECT_NE(o.code, 0);
  EXPECT_EQ(test::read_file(target), "precious");
  EXPECT_EQ(files_in(d), 2u);  // the two files made above, no temporaries
}

TEST(Cli, InfoJsonHasTheIssueKeys) {
  test::TempDir d;
  const Outcome o = run("info " + quote(test::data_file("meshes/torus_knot.obj")) + " --faces 8000 --levels 2 --json", d);
  ASSERT_EQ(o.code, 0) << o.err;
  const auto j = nlohmann::json::parse(o.out);
  for (const char* part : {"input", "remeshed"}) {
    ASSERT_TRUE(j.contains(part)) << part;
    for (const char* key : {"vertices", "faces", "components", "boundary_loops", "genus", "manifold", "valence_histogram",
                            "odd_valence", "coloring_conflicts", "min_angle_deg", "edge_length_cv", "area_cv", "seconds"})
      EXPECT_TRUE(j[part].contains(key)) << part << "." << key;
  }
  EXPECT_EQ(j["input"]["genus"], 1);
  EXPECT_EQ(j["remeshed"]["genus"], 1);
  const int f = j["remeshed"]["faces"].get<int>();
  EXPECT_NEAR(f, 2000, 200);  // 8000 / 4^(2-1)
}
