// Hostile and odd input files (issue 23, docs/security.md): glTF references that try to leave
// their folder, headers that claim absurd sizes, coordinates in absurd units, and the files
// kept from fuzzing (tests/regress/), through the library and through the command-line tool.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <zlib.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "surftex/core/error.h"
#include "surftex/eval/result.h"
#include "surftex/image/image.h"
#include "surftex/mesh/io.h"
#include "test_util.h"

using namespace surftex;
namespace fs = std::filesystem;

namespace {

void write_all(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

std::string base64(const std::string& in) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  std::size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const unsigned v = (unsigned char)in[i] << 16 | (unsigned char)in[i + 1] << 8 | (unsigned char)in[i + 2];
    for (int k = 3; k >= 0; --k) out.push_back(t[(v >> (6 * k)) & 63]);
  }
  if (i + 1 == in.size()) {
    const unsigned v = (unsigned char)in[i] << 16;
    out += std::string{t[v >> 18], t[(v >> 12) & 63], '=', '='};
  } else if (i + 2 == in.size()) {
    const unsigned v = (unsigned char)in[i] << 16 | (unsigned char)in[i + 1] << 8;
    out += std::string{t[v >> 18], t[(v >> 12) & 63], t[(v >> 6) & 63], '='};
  }
  return out;
}

// 36 bytes: one triangle's three float positions (what a buffer needs to make a mesh).
std::string triangle_bytes(float s = 1.f) {
  const float v[9] = {0, 0, 0, s, 0, 0, 0, s, 0};
  return std::string(reinterpret_cast<const char*>(v), sizeof v);
}

// A glTF 2.0 with one triangle whose positions come from a buffer at `uri`.
std::string gltf_with_buffer(const std::string& uri, std::size_t bytes = 36) {
  return R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],)"
         R"("meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],)"
         R"("accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",)"
         R"("min":[0,0,0],"max":[1,1,0]}],"bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":36}],)"
         R"("buffers":[{"uri":")" +
         uri + R"(","byteLength":)" + std::to_string(bytes) + "}]}";
}

std::string what_of(const std::string& path, const InputLimits& limits = {}) {
  try {
    read_mesh_file(path, limits);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

struct Outcome {
  int code;
  std::string err;
};

std::string quote(const std::string& s) { return "'" + s + "'"; }

Outcome run_cli(const std::string& args, const std::string& dir) {
  const std::string err = dir + "/../stderr.txt";
  const std::string cmd = std::string(SURFTEX_CLI) + " " + args + " >/dev/null 2>" + quote(err) + " </dev/null";
  const int status = std::system(cmd.c_str());
  Outcome o{WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status), test::read_file(err)};
  fs::remove(err);
  return o;
}

std::size_t files_in(const std::string& dir) {
  std::size_t n = 0;
  for (auto& e : fs::directory_iterator(dir)) n += e.is_regular_file();
  return n;
}

// The refusal contract of the tool: exit 1, one line on stderr naming the problem, no file
// left in `out_dir`.
void expect_cli_refusal(const std::string& args, const std::string& needle, const std::string& out_dir) {
  const std::size_t before = files_in(out_dir);
  const Outcome o = run_cli(args, out_dir);
  EXPECT_EQ(o.code, 1) << args << "\n" << o.err;
  EXPECT_NE(o.err.find(needle), std::string::npos) << "expected '" << needle << "' in: " << o.err;
  EXPECT_EQ(std::count(o.err.begin(), o.err.end(), '\n'), 1) << o.err;
  EXPECT_EQ(o.err.rfind("surftex: error: ", 0), 0u) << o.err;
  EXPECT_EQ(files_in(out_dir), before) << args;
}

const std::string kSample = test::data_file("textures/granite.png");

// A folder `inside/` holding the glTF, next to `outside/secret.bin`, a valid triangle buffer:
// were it read, the refusal could not be told from success by its result.
struct Folders {
  test::TempDir root;
  std::string inside = root.file("inside"), outside = root.file("outside"), out = root.file("out");
  Folders() {
    fs::create_directories(inside);
    fs::create_directories(outside);
    fs::create_directories(out);
    write_all(outside + "/secret.bin", triangle_bytes());
  }
  std::string gltf(const std::string& name, const std::string& uri, std::size_t bytes = 36) {
    const std::string p = inside + "/" + name;
    write_all(p, gltf_with_buffer(uri, bytes));
    return p;
  }
};

}  // namespace

// ---- glTF references stay inside the file's folder -----------------------------------------

TEST(GltfContainment, RelativeBufferInsideAndDataUriAreRead) {
  Folders f;
  fs::create_directories(f.inside + "/sub");
  write_all(f.inside + "/sub/tri.bin", triangle_bytes(2.f));
  const MeshData a = read_mesh_file(f.gltf("a.gltf", "sub/tri.bin"));
  ASSERT_EQ(a.mesh.num_faces(), 1);
  EXPECT_EQ(a.mesh.positions[1].x, 2.0);
  const MeshData b = read_mesh_file(f.gltf("b.gltf", "data:application/octet-stream;base64," + base64(triangle_bytes(3.f))));
  ASSERT_EQ(b.mesh.num_faces(), 1);
  EXPECT_EQ(b.mesh.positions[1].x, 3.0);
  // The same secret, copied inside: read. So the refusals below are about where it lies.
  fs::copy_file(f.outside + "/secret.bin", f.inside + "/secret.bin");
  EXPECT_EQ(read_mesh_file(f.gltf("c.gltf", "secret.bin")).mesh.num_faces(), 1);
}

TEST(GltfContainment, EscapesAbsolutePathsAndSchemesAreRefused) {
  Folders f;
  const std::string secret = fs::canonical(f.outside + "/secret.bin").string();
  const std::pair<std::string, std::string> cases[] = {
      {"../outside/secret.bin", "climbs out"},
      {"sub/../../outside/secret.bin", "climbs out"},
      {"..\\\\outside\\\\secret.bin", "climbs out"},
      {"%2E%2E/outside/secret.bin", "climbs out"},
      {"../../../../../../../../etc/passwd", "climbs out"},
      {secret, "absolute path"},
      {"/etc/passwd", "absolute path"},
      {"file://" + secret, "scheme 'file:'"},
      {"FILE:" + secret, "scheme 'FILE:'"},
      {"http://example.com/secret.bin", "scheme 'http:'"},
  };
  int k = 0;
  for (const auto& [uri, needle] : cases) {
    const std::string p = f.gltf("e" + std::to_string(k++) + ".gltf", uri);
    const std::string msg = what_of(p);
    EXPECT_NE(msg.find(needle), std::string::npos) << uri << ": " << msg;
    EXPECT_NE(msg.find("buffer 0"), std::string::npos) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  }
  // A symbolic link inside the folder that leads out of it.
  fs::create_symlink(secret, f.inside + "/link.bin");
  EXPECT_NE(what_of(f.gltf("link.gltf", "link.bin")).find("leads outside"), std::string::npos);
  // Image URIs obey the same rule.
  std::string j = gltf_with_buffer("data:application/octet-stream;base64," + base64(triangle_bytes()));
  j.insert(j.size() - 1, R"(,"images":[{"uri":"../outside/secret.png"}])");
  write_all(f.inside + "/img.gltf", j);
  EXPECT_NE(what_of(f.inside + "/img.gltf").find("image 0"), std::string::npos);
}

TEST(GltfContainment, GlbWithExternalEscapeIsRefused) {
  Folders f;
  const std::string json = gltf_with_buffer("../outside/secret.bin");
  std::string chunk = json + std::string((4 - json.size() % 4) % 4, ' ');
  std::string glb = "glTF";
  auto u32 = [&](std::uint32_t v) { glb.append(reinterpret_cast<const char*>(&v), 4); };
  u32(2);
  u32(static_cast<std::uint32_t>(20 + chunk.size()));
  u32(static_cast<std::uint32_t>(chunk.size()));
  u32(0x4E4F534Au);
  glb += chunk;
  write_all(f.inside + "/m.glb", glb);
  EXPECT_NE(what_of(f.inside + "/m.glb").find("climbs out"), std::string::npos);
  // The same bytes named .gltf are read as GLB, and checked the same.
  write_all(f.inside + "/m2.gltf", glb);
  EXPECT_NE(what_of(f.inside + "/m2.gltf").find("climbs out"), std::string::npos);
}

TEST(GltfContainment, DataUrisAreBoundedAndBufferLengthsChecked) {
  Folders f;
  const std::string p = f.gltf("d.gltf", "data:application/octet-stream;base64," + base64(triangle_bytes()));
  InputLimits tight;
  tight.max_data_uri_bytes = 16;
  const std::string msg = what_of(p, tight);
  EXPECT_NE(msg.find("over the limit of 16"), std::string::npos) << msg;
  EXPECT_NO_THROW(read_mesh_file(p));
  // A buffer that claims more bytes than its file holds.
  fs::copy_file(f.outside + "/secret.bin", f.inside + "/tri.bin");
  EXPECT_NE(what_of(f.gltf("long.gltf", "tri.bin", 1u << 30)).find("claims 1073741824 bytes"), std::string::npos);
  EXPECT_NE(what_of(f.gltf("missing.gltf", "nothere.bin")).find("missing"), std::string::npos);
}

TEST(GltfContainment, ObjMaterialLibraryOutsideIsNotReadButTheMeshIs) {
  // assimp opens an OBJ's mtllib through the confined IOSystem: outside the folder it is
  // treated as missing (a warning inside assimp), and the geometry still loads.
  Folders f;
  write_all(f.outside + "/evil.mtl", "newmtl x\nKd 1 0 0\n");
  write_all(f.inside + "/m.obj", "mtllib ../outside/evil.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl x\nf 1 2 3\n");
  EXPECT_EQ(read_mesh_file(f.inside + "/m.obj").mesh.num_faces(), 1);
}

TEST(GltfContainment, CliRefusesWithOneLineAndNoOutput) {
  Folders f;
  const std::string out = " --faces 200 --levels 2 --out " + quote(f.out + "/r.ply") + " --out " + quote(f.out + "/r.png");
  const std::string secret = fs::canonical(f.outside + "/secret.bin").string();
  for (const auto& [uri, needle] : std::vector<std::pair<std::string, std::string>>{
           {"../outside/secret.bin", "climbs out"}, {"../../../../../../../../../etc/passwd", "climbs out"},
           {secret, "absolute path"}, {"file://" + secret, "scheme"}})
    expect_cli_refusal("synth -q --sample " + quote(kSample) + " --mesh " + quote(f.gltf("m.gltf", uri)) + out, needle, f.out);
  // A data URI over the default limit (16 MiB): a ~22 MB file.
  const std::string big = f.gltf("big.gltf", "data:application/octet-stream;base64," +
                                                 std::string((std::size_t(17) << 20) / 3 * 4, 'A'));
  expect_cli_refusal("synth -q --sample " + quote(kSample) + " --mesh " + quote(big) + out, "data: URI", f.out);
  fs::remove(big);
  expect_cli_refusal("info " + quote(f.gltf("i.gltf", "../outside/secret.bin")), "climbs out", f.out);
}

// ---- glTF 1.0: the same range checks (assimp reads it with its own importer) ----------------

namespace {

// A tetrahedron's 72 buffer bytes: 4 float positions (48), then 12 uint16 indices (24).
std::string tetra_bytes() {
  const float v[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
  const std::uint16_t i[12] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
  return std::string(reinterpret_cast<const char*>(v), sizeof v) + std::string(reinterpret_cast<const char*>(i), sizeof i);
}

struct Gltf1 {
  std::string buffer_id = "b", uri, pos_count = "4", idx_offset = "48", idx_view_length = "24", idx_count = "12";
  std::string acc_offset = "0", buffer_length = "72";
};

// A glTF 1.0 file (objects keyed by id) whose accessors read the tetrahedron from buffer `uri`.
std::string gltf1(const Gltf1& g) {
  return R"({"asset":{"version":"1.0"},"scene":"s","scenes":{"s":{"nodes":["n"]}},"nodes":{"n":{"meshes":["m"]}},)"
         R"("meshes":{"m":{"primitives":[{"attributes":{"POSITION":"pos"},"indices":"idx","mode":4}]}},)"
         R"("accessors":{"pos":{"bufferView":"vp","byteOffset":0,"byteStride":12,"componentType":5126,"count":)" +
         g.pos_count + R"(,"type":"VEC3"},"idx":{"bufferView":"vi","byteOffset":)" + g.acc_offset +
         R"(,"componentType":5123,"count":)" + g.idx_count + R"(,"type":"SCALAR"}},)"
         R"("bufferViews":{"vp":{"buffer":")" + g.buffer_id + R"(","byteOffset":0,"byteLength":48,"target":34962},)"
         R"("vi":{"buffer":")" + g.buffer_id + R"(","byteOffset":)" + g.idx_offset + R"(,"byteLength":)" +
         g.idx_view_length + R"(,"target":34963}},"buffers":{")" + g.buffer_id + R"(":{"byteLength":)" + g.buffer_length +
         R"(,"type":"arraybuffer","uri":")" + g.uri + R"("}}})";
}

std::string le32(std::uint32_t v) { return std::string{char(v), char(v >> 8), char(v >> 16), char(v >> 24)}; }

}  // namespace

TEST(Gltf1Ranges, ValidFilesAreReadAsTextAndAsBinary) {
  test::TempDir d;
  Gltf1 g;
  g.uri = "data:application/octet-stream;base64," + base64(tetra_bytes());
  write_all(d.file("t.gltf"), gltf1(g));
  EXPECT_EQ(read_mesh_file(d.file("t.gltf")).mesh.num_faces(), 4) << what_of(d.file("t.gltf"));
  write_all(d.file("t.bin"), tetra_bytes());
  g.uri = "t.bin";
  write_all(d.file("f.gltf"), gltf1(g));
  EXPECT_EQ(read_mesh_file(d.file("f.gltf")).mesh.num_faces(), 4) << what_of(d.file("f.gltf"));
  // KHR_binary_glTF: header, JSON content, then the body, the buffer "binary_glTF".
  g.buffer_id = "binary_glTF";
  g.uri = "data:,";
  std::string json = gltf1(g);
  json.insert(1, R"("extensionsUsed":["KHR_binary_glTF"],)");
  while (json.size() % 4) json += ' ';
  const std::string body = tetra_bytes();
  const std::string glb = "glTF" + le32(1) + le32(static_cast<std::uint32_t>(20 + json.size() + body.size())) +
                          le32(static_cast<std::uint32_t>(json.size())) + le32(0) + json + body;
  write_all(d.file("t.glb"), glb);
  EXPECT_EQ(read_mesh_file(d.file("t.glb")).mesh.num_faces(), 4) << what_of(d.file("t.glb"));
  // The body is what backs the views: one cut short is refused.
  write_all(d.file("cut.glb"), glb.substr(0, glb.size() - 8).replace(8, 4, le32(static_cast<std::uint32_t>(glb.size() - 8))));
  EXPECT_NE(what_of(d.file("cut.glb")).find("reaches past the end of buffer binary_glTF"), std::string::npos)
      << what_of(d.file("cut.glb"));
}

TEST(Gltf1Ranges, AccessorsAndViewsOutsideTheirBuffersAreRefused) {
  test::TempDir d;
  const auto refusal = [&](Gltf1 g) {
    g.uri = "data:application/octet-stream;base64," + base64(tetra_bytes());
    write_all(d.file("x.gltf"), gltf1(g));
    return what_of(d.file("x.gltf"));
  };
  Gltf1 g;
  g.pos_count = "5";  // 60 bytes from a 48-byte view
  EXPECT_NE(refusal(g).find("accessor pos (5 items) reads past the end of bufferView vp (48 bytes)"), std::string::npos)
      << refusal(g);
  g = Gltf1{};
  g.acc_offset = "4000000000";
  EXPECT_NE(refusal(g).find("accessor idx (12 items) reads past the end of bufferView vi"), std::string::npos) << refusal(g);
  g = Gltf1{};
  g.idx_offset = "60";  // 60 + 24 > 72
  EXPECT_NE(refusal(g).find("bufferView vi (bytes 60 + 24) reaches past the end of buffer b (72 bytes)"), std::string::npos)
      << refusal(g);
  g = Gltf1{};
  g.idx_view_length = "2400";
  EXPECT_NE(refusal(g).find("reaches past the end of buffer b"), std::string::npos) << refusal(g);
  g = Gltf1{};
  g.buffer_length = "7200";  // more than the data: URI holds
  EXPECT_NE(refusal(g).find("claims 7200 bytes but its data holds 72"), std::string::npos) << refusal(g);
  // A header-only claim of 2^31 triangles: refused by the face limit, before assimp allocates.
  g = Gltf1{};
  g.idx_count = "6442450944";
  EXPECT_NE(refusal(g).find("over the limit"), std::string::npos) << refusal(g);
  EXPECT_NE(refusal(g).find("--max-faces-in"), std::string::npos) << refusal(g);
  // Index values are read (assimp's 1.0 importer aborts on one out of range, found by fuzzing):
  // with 3 positions, index 3 is refused.
  g = Gltf1{};
  g.pos_count = "3";
  EXPECT_NE(refusal(g).find("index 3 is out of range (3 vertices)"), std::string::npos) << refusal(g);
  // The tetrahedron's file with its primitive in `mode`, of `corners` indices (or none).
  const auto strip_file = [&](const char* name, const char* mode, const std::string& corners, bool indexed) {
    Gltf1 s;
    s.idx_count = corners;
    s.uri = "data:application/octet-stream;base64," + base64(tetra_bytes());
    std::string json = gltf1(s);
    json.replace(json.find(R"("mode":4)"), 8, mode);
    if (!indexed) json.erase(json.find(R"(,"indices":"idx")"), 16);
    write_all(d.file(name), json);
    return d.file(name);
  };
  // A triangle strip of 2 corners (assimp writes face 0 of an empty array).
  const std::string two = strip_file("strip.gltf", R"("mode":5)", "2", true);
  EXPECT_NE(what_of(two).find("fewer than 3 corners"), std::string::npos) << what_of(two);
  // Strips and fans of more than one triangle, valid files all: assimp 5.2.5's 1.0 importer reads
  // a face it has not built yet (a null dereference with indices, an ai_assert without; found by
  // fuzzing), so they are refused with what to do. One triangle still reads.
  for (const char* mode : {R"("mode":5)", R"("mode":6)"})
    for (const bool indexed : {true, false}) {
      const std::string f = strip_file("strips.gltf", mode, "12", indexed);
      EXPECT_NE(what_of(f).find("triangle strip or fan"), std::string::npos) << mode << indexed << what_of(f);
      EXPECT_NE(what_of(f).find("convert the file to glTF 2.0"), std::string::npos);
    }
  const std::string one = strip_file("one.gltf", R"("mode":5)", "3", true);
  EXPECT_EQ(read_mesh_file(one).mesh.num_faces(), 1) << what_of(one);
  // A view without byteLength has 0 bytes in 1.0, as assimp reads it (its ai_assert then aborted).
  g = Gltf1{};
  g.uri = "data:application/octet-stream;base64," + base64(tetra_bytes());
  std::string json = gltf1(g);
  const std::string cut = R"(,"byteLength":24)";
  json.erase(json.find(cut), cut.size());
  write_all(d.file("nolength.gltf"), json);
  EXPECT_NE(what_of(d.file("nolength.gltf")).find("reads past the end of bufferView vi (0 bytes)"), std::string::npos)
      << what_of(d.file("nolength.gltf"));
  // A stride that makes count * stride exceed the view (assimp asserts that) is refused too.
  json = gltf1(g);
  json.replace(json.find(R"("byteStride":12)"), 15, R"("byteStride":13)");
  write_all(d.file("stride.gltf"), json);
  EXPECT_NE(what_of(d.file("stride.gltf")).find("accessor pos (4 items) reads past the end of bufferView vp"), std::string::npos)
      << what_of(d.file("stride.gltf"));
}

// ---- limits before allocation --------------------------------------------------------------

namespace {

std::string be32(std::uint32_t v) {
  return std::string{char(v >> 24), char(v >> 16), char(v >> 8), char(v)};
}

std::string png_chunk(const std::string& type, const std::string& data) {
  const std::string td = type + data;
  return be32(static_cast<std::uint32_t>(data.size())) + td +
         be32(static_cast<std::uint32_t>(crc32(0, reinterpret_cast<const Bytef*>(td.data()), static_cast<uInt>(td.size()))));
}

// A complete, well-formed PNG (valid CRCs, IEND) whose IHDR claims w x h RGB pixels, with one
// tiny IDAT: the header is all it takes to ask a decoder for w * h * 3 bytes.
std::string png_claiming(std::uint32_t w, std::uint32_t h) {
  const std::string ihdr = be32(w) + be32(h) + std::string{8, 2, 0, 0, 0};
  const unsigned char z[] = {0x78, 0x9c, 0x63, 0x00, 0x00, 0x00, 0x01, 0x00, 0x01};
  return std::string("\x89PNG\r\n\x1a\n", 8) + png_chunk("IHDR", ihdr) +
         png_chunk("IDAT", std::string(reinterpret_cast<const char*>(z), sizeof z)) + png_chunk("IEND", "");
}

// A baseline JPEG header (SOI, SOF0 for w x h with 3 components, EOI): enough for stbi_info.
std::string jpeg_claiming(std::uint16_t w, std::uint16_t h) {
  std::string s = "\xFF\xD8";
  s += std::string("\xFF\xC0\x00\x11\x08", 5) + char(h >> 8) + char(h) + char(w >> 8) + char(w) + '\x03';
  for (int c = 1; c <= 3; ++c) s += std::string{char(c), '\x11', '\x00'};
  return s + "\xFF\xD9";
}

}  // namespace

TEST(InputLimits, ImageHeadersClaimingHugeSizesAreRefusedBeforeDecoding) {
  test::TempDir d;
  write_all(d.file("huge.png"), png_claiming(100000, 100000));
  write_all(d.file("huge.jpg"), jpeg_claiming(60000, 60000));
  for (const char* name : {"huge.png", "huge.jpg"}) {
    try {
      load_image(d.file(name));
      ADD_FAILURE() << name << " was accepted";
    } catch (const FormatError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("over the limit of 33554432 pixels"), std::string::npos) << m;
      EXPECT_NE(m.find("--max-pixels"), std::string::npos) << m;
    }
  }
  // The limit is an option: a real texture is refused under a small one, read under the default.
  InputLimits small;
  small.max_pixels = 1000;
  EXPECT_THROW(load_image(kSample, small), FormatError);
  EXPECT_FALSE(load_image(kSample).empty());
}

TEST(InputLimits, SamplesOverTheSampleLimitAreRefusedFromTheHeader) {
  test::TempDir d;
  // 1024 x 1024 is within --max-pixels but its exemplar would take ~7 GB: refused before decoding.
  write_all(d.file("big.png"), png_claiming(1024, 1024));
  try {
    load_sample(d.file("big.png"));
    ADD_FAILURE() << "accepted";
  } catch (const FormatError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("1024 x 1024 = 1048576 pixels (after cropping to a square), over the limit of 262144"),
              std::string::npos) << m;
    EXPECT_NE(m.find("--max-sample-pixels"), std::string::npos) << m;
  }
  // What counts is the centre square: 2000 x 300 is cropped to 300 x 300, under the limit (this
  // header-only file then fails to decode, with another message).
  write_all(d.file("wide.png"), png_claiming(2000, 300));
  try {
    load_sample(d.file("wide.png"));
  } catch (const FormatError& e) {
    EXPECT_EQ(std::string(e.what()).find("--max-sample-pixels"), std::string::npos) << e.what();
  }
  // The limit is an option; load_image (meshes' textures, results) does not apply it.
  InputLimits small;
  small.max_sample_pixels = 1000;
  EXPECT_THROW(load_sample(kSample, small), FormatError);
  EXPECT_NO_THROW(load_image(kSample, small));
  EXPECT_FALSE(load_sample(kSample).empty());
  const std::string out = d.file("out");
  fs::create_directories(out);
  expect_cli_refusal("synth -q --sample " + quote(d.file("big.png")) + " --plane 16 --out " + quote(out + "/t.png"),
                     "--max-sample-pixels", out);
  expect_cli_refusal("synth -q --sample " + quote(kSample) + " --plane 16 --max-sample-pixels 100 --out " +
                         quote(out + "/t.png"),
                     "over the limit of 100 sample pixels", out);
}

TEST(InputLimits, MeshHeadersClaimingHugeCountsAreRefused) {
  test::TempDir d;
  const std::string faces = "2147483648";
  write_all(d.file("huge.ply"), "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
                                "property float y\nproperty float z\nelement face " + faces +
                                    "\nproperty list uchar int vertex_indices\nend_header\n" + std::string(36, '\0'));
  write_all(d.file("huge.off"), "OFF\n3 2000000000 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  std::string glb_json = R"({"asset":{"version":"2.0"},"meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1}]}],)"
                         R"("accessors":[{"componentType":5126,"count":3,"type":"VEC3"},)"
                         R"({"componentType":5125,"count":6442450944,"type":"SCALAR"}]})";
  write_all(d.file("huge.gltf"), glb_json);
  // Each claims more than the limit.
  EXPECT_NE(what_of(d.file("huge.ply")).find("claims " + faces + " faces, over the limit of 5000000"), std::string::npos)
      << what_of(d.file("huge.ply"));
  EXPECT_NE(what_of(d.file("huge.ply")).find("--max-faces-in"), std::string::npos);
  EXPECT_NE(what_of(d.file("huge.off")).find("claims 2000000000 faces, over the limit"), std::string::npos)
      << what_of(d.file("huge.off"));
  EXPECT_NE(what_of(d.file("huge.gltf")).find("over the limit"), std::string::npos) << what_of(d.file("huge.gltf"));
  // A binary STL whose count claims 2^31 triangles (107 GB): refused from its 84-byte header.
  write_all(d.file("huge.stl"), std::string(80, ' ') + std::string("\0\0\0\x80", 4) + std::string(50, '\0'));
  EXPECT_NE(what_of(d.file("huge.stl")).find("announces " + faces + " triangles"), std::string::npos)
      << what_of(d.file("huge.stl"));
  // A PLY element of empty items claiming 2^60 of them (nothing to allocate, but a loop).
  write_all(d.file("loop.ply"), "ply\nformat ascii 1.0\nelement junk 1125899906842624\nelement vertex 3\n"
                                "property float x\nproperty float y\nproperty float z\nelement face 1\n"
                                "property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  EXPECT_NE(what_of(d.file("loop.ply")).find("more items"), std::string::npos) << what_of(d.file("loop.ply"));
}

TEST(InputLimits, RealMeshesObeyTheFaceLimitInEveryFormat) {
  // sphere.obj has 1620 faces; each reader refuses it under a limit of 1000 and reads it under 2000.
  const std::string obj = test::data_file("meshes/sphere.obj");
  InputLimits small, enough;
  small.max_faces = 1000;
  enough.max_faces = 2000;
  EXPECT_NE(what_of(obj, small).find("over the limit of 1000"), std::string::npos) << what_of(obj, small);
  EXPECT_EQ(what_of(obj, enough), "");
  // The PLY and OFF copies written from it.
  test::TempDir d;
  const MeshData m = read_mesh_file(obj);
  {
    std::ofstream off(d.file("s.off"));
    off << "OFF\n" << m.mesh.num_vertices() << " " << m.mesh.num_faces() << " 0\n";
    for (const Vec3& p : m.mesh.positions) off << p.x << " " << p.y << " " << p.z << "\n";
    for (const auto& t : m.mesh.faces) off << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
  }
  EXPECT_NE(what_of(d.file("s.off"), small).find("over the limit of 1000"), std::string::npos);
  EXPECT_EQ(what_of(d.file("s.off"), enough), "");
  // The eval result reader passes the limits on.
  EXPECT_THROW(load_result(d.file("s.off"), 1, small), FormatError);
}

TEST(InputLimits, CliFlagsRaiseAndLowerTheLimits) {
  test::TempDir d;
  const std::string out_dir = d.file("out");
  fs::create_directories(out_dir);
  write_all(d.file("huge.png"), png_claiming(100000, 100000));
  const std::string out = " --out " + quote(out_dir + "/r.png");
  expect_cli_refusal("synth -q --sample " + quote(d.file("huge.png")) + " --plane 16 --levels 2" + out, "--max-pixels", out_dir);
  expect_cli_refusal("synth -q --sample " + quote(kSample) + " --max-pixels 100 --plane 16 --levels 2" + out, "--max-pixels",
                     out_dir);
  expect_cli_refusal("info --max-faces-in 1000 " + quote(test::data_file("meshes/sphere.obj")), "--max-faces-in", out_dir);
  const Outcome ok = run_cli("info --max-faces-in 2000 " + quote(test::data_file("meshes/sphere.obj")), out_dir);
  EXPECT_EQ(ok.code, 0) << ok.err;
}

// ---- coordinates in any unit ---------------------------------------------------------------

#include "surftex/mesh/units.h"
#include "surftex/pipeline/job.h"

namespace {

void write_obj(const std::string& path, const TriMesh& m) {
  std::ofstream out(path);
  out.precision(17);
  for (const Vec3& p : m.positions) out << "v " << p.x << " " << p.y << " " << p.z << "\n";
  for (const auto& f : m.faces) out << "f " << f[0] + 1 << " " << f[1] + 1 << " " << f[2] + 1 << "\n";
}

TriMesh scaled(TriMesh m, double s) {
  for (Vec3& p : m.positions) p = {p.x * s, p.y * s, p.z * s};
  return m;
}

SynthJob small_job(const std::string& mesh, const std::string& out) {
  SynthJob job;
  job.sample = kSample;
  job.mesh = mesh;
  job.faces = 2000;
  job.levels = 2;
  job.outputs = {out};
  return job;
}

}  // namespace

TEST(AnyUnit, PowerOfTwoRescalingIsExactAndLeavesOrdinaryMeshesAlone) {
  const TriMesh oct = test::octahedron();  // largest side 2
  EXPECT_EQ(unit_exponent(oct), 0);
  EXPECT_EQ(unit_exponent(scaled(oct, 1e5)), 0);
  EXPECT_EQ(unit_exponent(scaled(oct, std::ldexp(1.0, 100))), 101);
  EXPECT_EQ(unit_exponent(scaled(oct, std::ldexp(1.0, -100))), -99);
  TriMesh m = scaled(oct, 1e30 / 3);
  const int e = unit_exponent(m);
  TriMesh back = m;
  scale_by_power_of_two(back, -e);
  scale_by_power_of_two(back, e);
  EXPECT_EQ(back.positions, m.positions);  // exact, bit for bit
}

TEST(AnyUnit, HugeAndTinyMeshesSynthesiseAndComeBackInTheirUnits) {
  // The issue's two files: a triangle around 1e31 (segfaulted in synthesis) and an octahedron
  // 1e30 units across (a CGAL assertion in the remesher); and one 1e-25 across.
  test::TempDir d;
  TriMesh tri;
  tri.positions = {{0, 0, 0}, {1e31, 0, 0}, {0, 1e31, 0}};
  tri.faces = {{0, 1, 2}};
  write_obj(d.file("tri.obj"), tri);
  write_obj(d.file("oct.obj"), scaled(test::octahedron(), 5e29));
  write_obj(d.file("tiny.obj"), scaled(test::octahedron(), 5e-26));
  for (const auto& [name, half] : std::vector<std::pair<std::string, double>>{{"tri", 1e31}, {"oct", 5e29}, {"tiny", 5e-26}}) {
    const std::string out = d.file(name + ".ply");
    ASSERT_NO_THROW(run_synth_job(small_job(d.file(name + ".obj"), out))) << name;
    const MeshData r = read_mesh_file(out);
    EXPECT_GT(r.mesh.num_faces(), 1000) << name;
    double hi = 0;
    for (const Vec3& p : r.mesh.positions) hi = std::max({hi, std::abs(p.x), std::abs(p.y), std::abs(p.z)});
    // In the file's units (the remeshed triangle's boundary cuts its corners a little).
    EXPECT_NEAR(hi / half, 1.0, 0.15) << name;
  }
}

TEST(AnyUnit, ScalingByAPowerOfTwoScalesTheOutputExactly) {
  // The octahedron with largest side 1 is ordinary (not rescaled); times 2^100 it is rescaled by
  // 2^-100 inside, so the method sees the same numbers: the same colours, positions x 2^100.
  test::TempDir d;
  const TriMesh unit = scaled(test::octahedron(), 0.5);
  write_obj(d.file("a.obj"), unit);
  write_obj(d.file("b.obj"), scaled(unit, std::ldexp(1.0, 100)));
  run_synth_job(small_job(d.file("a.obj"), d.file("a.ply")));
  run_synth_job(small_job(d.file("b.obj"), d.file("b.ply")));
  const MeshData a = read_mesh_file(d.file("a.ply")), b = read_mesh_file(d.file("b.ply"));
  ASSERT_EQ(a.mesh.faces, b.mesh.faces);
  EXPECT_EQ(a.face_colours, b.face_colours);
  EXPECT_EQ(scaled(a.mesh, std::ldexp(1.0, 100)).positions, b.mesh.positions);
}

TEST(AnyUnit, CoordinatesBeyondFloatRangeAreRefusedClearly) {
  test::TempDir d;
  write_obj(d.file("big.obj"), scaled(test::octahedron(), 1e39));
  write_obj(d.file("small.obj"), scaled(test::octahedron(), 1e-33));
  // assimp reads OBJ coordinates as 32-bit floats (1e39 becomes inf); PLY doubles are read as such.
  EXPECT_NE(what_of(d.file("big.obj")).find("infinite"), std::string::npos) << what_of(d.file("big.obj"));
  write_all(d.file("big.ply"), "ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\n"
                               "property double z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
                               "0 0 0\n1e39 0 0\n0 1e39 0\n3 0 1 2\n");
  EXPECT_NE(what_of(d.file("big.ply")).find("beyond +-1e38"), std::string::npos) << what_of(d.file("big.ply"));
  EXPECT_NE(what_of(d.file("small.obj")).find("below 1e-30"), std::string::npos) << what_of(d.file("small.obj"));
  const std::string out_dir = d.file("out");
  fs::create_directories(out_dir);
  expect_cli_refusal("synth -q --sample " + quote(kSample) + " --mesh " + quote(d.file("big.obj")) + " --faces 500 --out " +
                         quote(out_dir + "/x.ply"),
                     "rescale the model", out_dir);
}

// ---- images that make decoders work or allocate far beyond their size ----------------------

TEST(ImageBombs, PngWhoseDataInflatesFarBeyondItsPixelsIsRefused) {
  // A 16 x 16 RGB PNG whose IDAT inflates to 64 MiB (stb would grow its buffer to hold it all).
  test::TempDir d;
  const std::string zeros(std::size_t(64) << 20, '\0');
  uLongf clen = compressBound(static_cast<uLong>(zeros.size()));
  std::string z(clen, '\0');
  ASSERT_EQ(compress2(reinterpret_cast<Bytef*>(z.data()), &clen, reinterpret_cast<const Bytef*>(zeros.data()),
                      static_cast<uLong>(zeros.size()), 9),
            Z_OK);
  z.resize(clen);
  const std::string ihdr = be32(16) + be32(16) + std::string{8, 2, 0, 0, 0};
  write_all(d.file("bomb.png"), std::string("\x89PNG\r\n\x1a\n", 8) + png_chunk("IHDR", ihdr) + png_chunk("IDAT", z) +
                                    png_chunk("IEND", ""));
  EXPECT_LT(fs::file_size(d.file("bomb.png")), 200000u);
  try {
    load_image(d.file("bomb.png"));
    ADD_FAILURE() << "accepted";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("decompression bomb"), std::string::npos) << e.what();
  }
  // The same pixels, exactly as much data as they need: read.
  std::string raw;
  for (int y = 0; y < 16; ++y) raw += std::string(1, '\0') + std::string(48, char(y * 16));
  clen = compressBound(static_cast<uLong>(raw.size()));
  z.assign(clen, '\0');
  ASSERT_EQ(compress2(reinterpret_cast<Bytef*>(z.data()), &clen, reinterpret_cast<const Bytef*>(raw.data()),
                      static_cast<uLong>(raw.size()), 9),
            Z_OK);
  z.resize(clen);
  write_all(d.file("ok.png"), std::string("\x89PNG\r\n\x1a\n", 8) + png_chunk("IHDR", ihdr) + png_chunk("IDAT", z) +
                                  png_chunk("IEND", ""));
  const Image ok = load_image(d.file("ok.png"));
  ASSERT_EQ(ok.width, 16);
  EXPECT_FLOAT_EQ(ok.at(3, 15)[1], 240.f / 255.f);
}

TEST(ImageBombs, JpegWithHundredsOfScansIsRefusedBeforeDecoding) {
  test::TempDir d;
  std::string s = "\xFF\xD8";
  s += std::string("\xFF\xC2\x00\x11\x08\x00\x10\x00\x10\x03", 10);
  for (int c = 1; c <= 3; ++c) s += std::string{char(c), '\x11', '\x00'};
  for (int k = 0; k < 101; ++k) s += std::string("\xFF\xDA\x00\x08\x01\x01\x00\x00\x3F\x00\x00", 11);
  s += "\xFF\xD9";
  write_all(d.file("scans.jpg"), s);
  try {
    load_image(d.file("scans.jpg"));
    ADD_FAILURE() << "accepted";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("101 scans"), std::string::npos) << e.what();
  }
}

// ---- inputs kept from fuzzing ---------------------------------------------------------------

#include "../fuzz/fuzz_checks.h"

TEST(FuzzRegressions, EveryKeptInputIsAnsweredCleanly) {
  // Each file of tests/regress/<target>/ through that target's reader and contract (a crash
  // kills the test; an exception other than surftex::Error fails it).
  test::TempDir d;
  int files = 0;
  for (const auto& target : fs::directory_iterator(SURFTEX_REGRESS_DIR)) {
    if (!target.is_directory()) continue;
    const std::string name = target.path().filename().string();
    for (const auto& input : fs::directory_iterator(target.path())) {
      ++files;
      const std::string bytes = test::read_file(input.path().string());
      std::string why;
      if (name.rfind("mesh_", 0) == 0) {
        const std::string p = d.file("input." + name.substr(5));
        write_all(p, bytes);
        why = fuzz::check_mesh_file(p);
      } else if (name == "image_png" || name == "image_jpeg") {
        const std::string p = d.file(name == "image_png" ? "input.png" : "input.jpg");
        write_all(p, bytes);
        why = fuzz::check_image_file(p);
      } else if (name == "eval_result") {
        const std::string p = d.file(bytes.rfind("\x89PNG", 0) == 0 ? "input.png" : "input.ply");
        write_all(p, bytes);
        why = fuzz::check_result_file(p);
      } else {
        ADD_FAILURE() << "unknown target folder " << name;
      }
      EXPECT_EQ(why, "") << input.path();
    }
  }
  EXPECT_GE(files, 3);
  // The issue's hostile glTF (a buffer at ../../../etc/passwd) is refused, not read.
  fs::create_directories(d.file("in"));
  fs::copy_file(std::string(SURFTEX_REGRESS_DIR) + "/mesh_gltf/issue23_buffer_etc_passwd.gltf", d.file("in/p.gltf"));
  EXPECT_NE(what_of(d.file("in/p.gltf")).find("climbs out"), std::string::npos);
}

// ---- odd but valid inputs keep working --------------------------------------------------------

TEST(OddButValid, ObjRelativeIndicesGiveTheSameMeshAsAbsoluteOnes) {
  // A cube of quads, once with absolute indices and once with negative (relative) ones, each face
  // written right after its own four vertices; plus a pentagon cap read as three triangles.
  test::TempDir d;
  const double c[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  const int quads[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4}, {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};
  std::ostringstream abs, rel;
  int n = 0;
  for (const auto& q : quads) {
    for (int k = 0; k < 4; ++k) {
      const std::string v = "v " + std::to_string(c[q[k]][0]) + " " + std::to_string(c[q[k]][1]) + " " +
                            std::to_string(c[q[k]][2]) + "\n";
      abs << v;
      rel << v;
    }
    abs << "f " << n + 1 << " " << n + 2 << " " << n + 3 << " " << n + 4 << "\n";
    rel << "f -4 -3 -2 -1\n";
    n += 4;
  }
  write_all(d.file("abs.obj"), abs.str());
  write_all(d.file("rel.obj"), rel.str());
  const TriMesh a = load_mesh(d.file("abs.obj")), r = load_mesh(d.file("rel.obj"));
  EXPECT_EQ(a.num_faces(), 12);
  EXPECT_EQ(a.num_vertices(), 8);  // welded
  EXPECT_EQ(a.faces, r.faces);
  EXPECT_EQ(a.positions, r.positions);
  write_all(d.file("ngon.obj"), "v 0 0 0\nv 2 0 0\nv 3 1 0\nv 1 2 0\nv -1 1 0\nf -5 -4 -3 -2 -1\n");
  EXPECT_EQ(read_mesh_file(d.file("ngon.obj")).mesh.num_faces(), 3);
}

TEST(OddButValid, MeshOfManySmallComponentsSynthesises) {
  // 60 separate tetrahedra: every component is remeshed and textured.
  test::TempDir d;
  std::ostringstream obj;
  for (int c = 0; c < 60; ++c) {
    const int ox = 3 * (c % 8), oy = 3 * (c / 8);
    obj << "v " << ox << " " << oy << " 0\nv " << ox + 1 << " " << oy << " 0\nv " << ox << " " << oy + 1 << " 0\nv " << ox
        << " " << oy << " 1\n";
    const int b = 4 * c + 1;
    obj << "f " << b << " " << b + 2 << " " << b + 1 << "\nf " << b << " " << b + 1 << " " << b + 3 << "\nf " << b << " "
        << b + 3 << " " << b + 2 << "\nf " << b + 1 << " " << b + 2 << " " << b + 3 << "\n";
  }
  write_all(d.file("many.obj"), obj.str());
  SynthJob job = small_job(d.file("many.obj"), d.file("many.ply"));
  job.faces = 6000;
  ASSERT_NO_THROW(run_synth_job(job));
  const MeshData m = read_mesh_file(d.file("many.ply"));
  Index count = 0;
  Connectivity(m.mesh).face_components(&count);
  EXPECT_EQ(count, 60);
  EXPECT_EQ(m.face_colours.size(), m.mesh.faces.size());
}
