// Outputs people open: binary PLY with face colours, GLB, the headless preview render, and the
// atomic write under all of them. Files are read back here byte by byte (PLY) or chunk by chunk
// with nlohmann::json (GLB), independently of the writers' own code.
#include <assimp/Importer.hpp>
#include <assimp/scene.h>
#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>

#include "surftex/core/atomic_file.h"
#include "surftex/core/error.h"
#include "surftex/mesh/export.h"
#include "surftex/mesh/io.h"
#include "surftex/render/render.h"
#include "test_util.h"

using namespace surftex;
namespace fs = std::filesystem;

namespace {

std::string data_mesh(const std::string& name) { return std::string(SURFTEX_REPO_DATA) + "/meshes/" + name; }

// The OBJ files of data/meshes hold only "v x y z" and "f i j k" (1-based triangles): data/SOURCES.md.
TriMesh read_obj(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("test: cannot open " + path);
  TriMesh m;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string tag;
    ls >> tag;
    if (tag == "v") {
      Vec3 p;
      ls >> p.x >> p.y >> p.z;
      m.positions.push_back(p);
    } else if (tag == "f") {
      std::array<Index, 3> f{};
      ls >> f[0] >> f[1] >> f[2];
      for (auto& v : f) v -= 1;
      m.faces.push_back(f);
    }
  }
  return m;
}

class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = fs::temp_directory_path() / ("surftex-export-" + std::to_string(rd()) + std::to_string(rd()));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  std::size_t count_entries() const { return std::distance(fs::directory_iterator(path_), fs::directory_iterator()); }

 private:
  fs::path path_;
};

std::uint32_t u32_at(const std::string& s, std::size_t off) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | static_cast<std::uint8_t>(s[off + i]);
  return v;
}
float f32_at(const std::string& s, std::size_t off) {
  const std::uint32_t u = u32_at(s, off);
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}

// A colour per face that varies over the surface and uses many distinct values.
FaceColours varied_colours(const TriMesh& m) {
  FaceColours c(m.faces.size());
  std::mt19937 rng(7);
  for (std::size_t f = 0; f < c.size(); ++f) {
    const Vec3 p = face_centroid(m, static_cast<Index>(f));
    c[f] = {static_cast<std::uint8_t>(128 + 100 * std::sin(p.x * 1.3)), static_cast<std::uint8_t>(rng() % 256),
            static_cast<std::uint8_t>(f % 251)};
  }
  return c;
}

double linear_to_srgb(double v) { return v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1 / 2.4) - 0.055; }

}  // namespace

// ---------------------------------------------------------------------------------------------
// PLY

TEST(Ply, BunnyReadsBackExactly) {
  const TriMesh mesh = read_obj(data_mesh("bunny.obj"));
  ASSERT_EQ(mesh.num_faces(), 3674);
  const FaceColours colours = varied_colours(mesh);
  TempDir dir;
  const std::string path = dir.file("bunny.ply");
  write_ply(path, mesh, colours);
  const std::string bytes = test::read_file(path);

  const std::size_t end = bytes.find("end_header\n");
  ASSERT_NE(end, std::string::npos);
  std::istringstream header(bytes.substr(0, end));
  std::vector<std::string> lines;
  for (std::string l; std::getline(header, l);) {
    if (l.rfind("comment", 0) != 0) lines.push_back(l);
  }
  const std::vector<std::string> expected = {"ply",
                                             "format binary_little_endian 1.0",
                                             "element vertex 1839",
                                             "property float x",
                                             "property float y",
                                             "property float z",
                                             "property uchar red",
                                             "property uchar green",
                                             "property uchar blue",
                                             "element face 3674",
                                             "property list uchar int vertex_indices",
                                             "property uchar red",
                                             "property uchar green",
                                             "property uchar blue"};
  EXPECT_EQ(lines, expected);

  std::size_t at = end + std::strlen("end_header\n");
  ASSERT_EQ(bytes.size() - at, 15u * 1839 + 16u * 3674) << "body size";
  // Vertex colours: the area-weighted mean of the faces' colours, computed here independently.
  std::vector<std::array<double, 4>> acc(mesh.positions.size(), {0, 0, 0, 0});
  for (Index f = 0; f < mesh.num_faces(); ++f) {
    const Vec3 &a = mesh.positions[mesh.faces[f][0]], &b = mesh.positions[mesh.faces[f][1]],
               &c = mesh.positions[mesh.faces[f][2]];
    const double area = 0.5 * norm(cross(b - a, c - a));
    for (const Index v : mesh.faces[f]) {
      for (int k = 0; k < 3; ++k) acc[v][k] += area * colours[f][k];
      acc[v][3] += area;
    }
  }
  for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
    for (int k = 0; k < 3; ++k, at += 4) ASSERT_EQ(f32_at(bytes, at), static_cast<float>(mesh.positions[v][k]));
    for (int k = 0; k < 3; ++k) {
      const double want = acc[v][3] > 0 ? acc[v][k] / acc[v][3] : 0;
      ASSERT_NEAR(static_cast<std::uint8_t>(bytes[at++]), want, 0.5 + 1e-9) << "vertex " << v;
    }
  }
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    ASSERT_EQ(static_cast<std::uint8_t>(bytes[at++]), 3);
    for (int i = 0; i < 3; ++i, at += 4) ASSERT_EQ(static_cast<Index>(u32_at(bytes, at)), mesh.faces[f][i]);
    for (int k = 0; k < 3; ++k) ASSERT_EQ(static_cast<std::uint8_t>(bytes[at++]), colours[f][k]) << "face " << f;
  }
}

TEST(Ply, ProjectReaderGetsTheColoursBack) {
  // mesh/io.cpp reads PLY through CGAL's soup reader, another implementation of the format.
  const TriMesh mesh = read_obj(data_mesh("torus_knot.obj"));
  const FaceColours colours = varied_colours(mesh);
  TempDir dir;
  write_ply(dir.file("k.ply"), mesh, colours);
  const MeshData back = read_mesh_file(dir.file("k.ply"));
  ASSERT_EQ(back.mesh.num_vertices(), mesh.num_vertices());
  ASSERT_EQ(back.mesh.faces, mesh.faces);
  EXPECT_EQ(back.face_colours, colours);
  for (Index v = 0; v < mesh.num_vertices(); ++v) {
    for (int k = 0; k < 3; ++k) ASSERT_EQ(back.mesh.positions[v][k], static_cast<float>(mesh.positions[v][k]));
  }
}

TEST(Ply, RejectsBadInputBeforeWriting) {
  const TriMesh mesh = read_obj(data_mesh("sphere.obj"));
  TempDir dir;
  const std::string path = dir.file("x.ply");
  EXPECT_THROW(write_ply(path, mesh, FaceColours(mesh.faces.size() - 1)), InvalidArgument);
  TriMesh bad = mesh;
  bad.faces[5][1] = bad.num_vertices();
  EXPECT_THROW(write_ply(path, bad, FaceColours(bad.faces.size())), InvalidArgument);
  bad = mesh;
  bad.positions[3].y = std::nan("");
  EXPECT_THROW(write_ply(path, bad, FaceColours(bad.faces.size())), InvalidArgument);
  EXPECT_EQ(dir.count_entries(), 0u);
}

// ---------------------------------------------------------------------------------------------
// GLB

TEST(Glb, StructureAccessorsAndColours) {
  const TriMesh mesh = read_obj(data_mesh("bunny.obj"));
  const FaceColours colours = varied_colours(mesh);
  TempDir dir;
  const std::string path = dir.file("bunny.glb");
  write_glb(path, mesh, colours);
  const std::string b = test::read_file(path);

  // Header: magic, version 2, total length = file size.
  ASSERT_GE(b.size(), 28u);
  EXPECT_EQ(b.substr(0, 4), "glTF");
  EXPECT_EQ(u32_at(b, 4), 2u);
  EXPECT_EQ(u32_at(b, 8), b.size());
  // JSON chunk, then BIN chunk, both 4-byte multiples, filling the file exactly.
  const std::uint32_t json_len = u32_at(b, 12);
  EXPECT_EQ(u32_at(b, 16), 0x4E4F534Au);
  EXPECT_EQ(json_len % 4, 0u);
  ASSERT_LE(20u + json_len + 8u, b.size());
  const std::size_t bin_at = 20 + json_len;
  const std::uint32_t bin_len = u32_at(b, bin_at);
  EXPECT_EQ(u32_at(b, bin_at + 4), 0x004E4942u);
  EXPECT_EQ(bin_len % 4, 0u);
  EXPECT_EQ(bin_at + 8 + bin_len, b.size());
  const std::size_t bin0 = bin_at + 8;

  const nlohmann::json j = nlohmann::json::parse(b.substr(20, json_len));  // trailing spaces are padding
  EXPECT_EQ(j["asset"]["version"], "2.0");
  ASSERT_EQ(j["buffers"].size(), 1u);
  EXPECT_FALSE(j["buffers"][0].contains("uri"));
  const std::size_t buffer_len = j["buffers"][0]["byteLength"];
  EXPECT_LE(buffer_len, bin_len);
  EXPECT_GT(buffer_len + 4, bin_len);  // at most 3 bytes of padding
  ASSERT_EQ(j["meshes"].size(), 1u);
  ASSERT_EQ(j["nodes"].size(), 1u);
  EXPECT_EQ(j["nodes"][0]["mesh"], 0);
  EXPECT_EQ(j["scenes"][j["scene"].get<int>()]["nodes"][0], 0);
  const auto& material = j["materials"][0];
  EXPECT_EQ(material.value("doubleSided", false), false);  // closed: only its outside shows
  EXPECT_DOUBLE_EQ(material["pbrMetallicRoughness"]["metallicFactor"].get<double>(), 0.0);
  EXPECT_NEAR(material["pbrMetallicRoughness"]["roughnessFactor"].get<double>(), 0.8, 1e-9);

  const auto& prim = j["meshes"][0]["primitives"][0];
  EXPECT_EQ(prim.value("mode", 4), 4);
  EXPECT_EQ(prim["material"], 0);
  const std::size_t corners = 3 * mesh.faces.size();
  // Every accessor fits its buffer view, and every view fits the buffer.
  std::map<std::string, std::size_t> attr_offset;
  for (const char* name : {"POSITION", "NORMAL", "COLOR_0"}) {
    ASSERT_TRUE(prim["attributes"].contains(name)) << name;
    const auto& acc = j["accessors"][prim["attributes"][name].get<int>()];
    EXPECT_EQ(acc["count"], corners) << name;
    EXPECT_EQ(acc["componentType"], 5126) << name;  // FLOAT
    EXPECT_EQ(acc["type"], "VEC3") << name;
    const auto& view = j["bufferViews"][acc["bufferView"].get<int>()];
    const std::size_t view_off = view.value("byteOffset", 0), view_len = view["byteLength"];
    const std::size_t acc_off = acc.value("byteOffset", 0);
    const std::size_t stride = view.value("byteStride", 12);
    EXPECT_LE(acc_off + stride * (corners - 1) + 12, view_len) << name;
    EXPECT_LE(view_off + view_len, buffer_len) << name;
    EXPECT_EQ((view_off + acc_off) % 4, 0u) << name;
    attr_offset[name] = bin0 + view_off + acc_off;
  }

  // POSITION: the corners of each face in order, and min/max equal to the data's bounds.
  const auto& pacc = j["accessors"][prim["attributes"]["POSITION"].get<int>()];
  std::array<float, 3> lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
  for (std::size_t c = 0; c < corners; ++c) {
    const Vec3& p = mesh.positions[mesh.faces[c / 3][c % 3]];
    for (int k = 0; k < 3; ++k) {
      const float v = f32_at(b, attr_offset["POSITION"] + 12 * c + 4 * k);
      ASSERT_EQ(v, static_cast<float>(p[k]));
      lo[k] = std::min(lo[k], v);
      hi[k] = std::max(hi[k], v);
    }
  }
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(static_cast<float>(pacc["min"][k].get<double>()), lo[k]);
    EXPECT_EQ(static_cast<float>(pacc["max"][k].get<double>()), hi[k]);
  }
  // NORMAL: unit, the face's own; COLOR_0: linear, and re-encoding to sRGB gives the bytes back.
  for (std::size_t c = 0; c < corners; ++c) {
    const Index f = static_cast<Index>(c / 3);
    const Vec3 n = face_normal(mesh, f);
    double len2 = 0;
    for (int k = 0; k < 3; ++k) {
      const float v = f32_at(b, attr_offset["NORMAL"] + 12 * c + 4 * k);
      len2 += double(v) * v;
      ASSERT_NEAR(v, n[k], 1e-6);
      const float lin = f32_at(b, attr_offset["COLOR_0"] + 12 * c + 4 * k);
      ASSERT_GE(lin, 0.f);
      ASSERT_LE(lin, 1.f);
      ASSERT_EQ(static_cast<int>(std::lround(linear_to_srgb(lin) * 255)), colours[f][k]) << "corner " << c;
    }
    ASSERT_NEAR(len2, 1.0, 1e-5);
  }

  // And the library itself loads it without complaint.
  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  std::string err, warn;
  ASSERT_TRUE(loader.LoadBinaryFromMemory(&model, &err, &warn, reinterpret_cast<const unsigned char*>(b.data()),
                                          static_cast<unsigned>(b.size())))
      << err;
  EXPECT_TRUE(err.empty()) << err;
  EXPECT_TRUE(warn.empty()) << warn;
  ASSERT_EQ(model.meshes.size(), 1u);
}

TEST(Glb, OpenSurfacesAreDoubleSided) {
  // Through the 4 holes of the CAD part its inside shows: culling it would leave gaps.
  const TriMesh open = read_obj(data_mesh("mech_holes.obj"));
  TempDir dir;
  const std::string path = dir.file("holes.glb");
  write_glb(path, open, varied_colours(open));
  const std::string b = test::read_file(path);
  const nlohmann::json j = nlohmann::json::parse(b.substr(20, u32_at(b, 12)));
  EXPECT_EQ(j["materials"][0].value("doubleSided", false), true);
}

TEST(Glb, MidGreyIsDecodedToLinear) {
  // sRGB 128 is linear 0.2158605 (IEC 61966-2-1): a viewer that treats COLOR_0 as linear shows 128.
  TriMesh tri;
  tri.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  tri.faces = {{0, 1, 2}};
  TempDir dir;
  write_glb(dir.file("t.glb"), tri, {{128, 0, 255}});
  const std::string b = test::read_file(dir.file("t.glb"));
  const nlohmann::json j = nlohmann::json::parse(b.substr(20, u32_at(b, 12)));
  const auto& acc = j["accessors"][j["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"].get<int>()];
  const std::size_t off = 20 + u32_at(b, 12) + 8 + j["bufferViews"][acc["bufferView"].get<int>()].value("byteOffset", 0);
  EXPECT_NEAR(f32_at(b, off), 0.2158605, 1e-6);
  EXPECT_EQ(f32_at(b, off + 4), 0.f);
  EXPECT_EQ(f32_at(b, off + 8), 1.f);
  EXPECT_EQ(j["accessors"][0]["min"], nlohmann::json::array({0.0, 0.0, 0.0}));
  EXPECT_EQ(j["accessors"][0]["max"], nlohmann::json::array({1.0, 1.0, 0.0}));
}

TEST(Glb, RejectsEmptyMeshAndWrongColourCount) {
  TempDir dir;
  EXPECT_THROW(write_glb(dir.file("e.glb"), TriMesh{}, {}), InvalidArgument);
  const TriMesh mesh = read_obj(data_mesh("sphere.obj"));
  EXPECT_THROW(write_glb(dir.file("e.glb"), mesh, FaceColours(3)), InvalidArgument);
  EXPECT_EQ(dir.count_entries(), 0u);
}

TEST(Export, AssimpReadsBothFiles) {
  // A second, independent reader (assimp drops PLY face colours; it keeps the GLB's COLOR_0).
  const TriMesh mesh = read_obj(data_mesh("mech_holes.obj"));  // open mesh, 4 holes
  const FaceColours colours = varied_colours(mesh);
  TempDir dir;
  write_ply(dir.file("m.ply"), mesh, colours);
  write_glb(dir.file("m.glb"), mesh, colours);
  Assimp::Importer ply_reader, glb_reader;
  const aiScene* ply = ply_reader.ReadFile(dir.file("m.ply"), 0);
  ASSERT_TRUE(ply) << ply_reader.GetErrorString();
  ASSERT_EQ(ply->mNumMeshes, 1u);
  EXPECT_EQ(ply->mMeshes[0]->mNumFaces, 10192u);
  const aiScene* glb = glb_reader.ReadFile(dir.file("m.glb"), 0);
  ASSERT_TRUE(glb) << glb_reader.GetErrorString();
  ASSERT_EQ(glb->mNumMeshes, 1u);
  const aiMesh& gm = *glb->mMeshes[0];
  ASSERT_EQ(gm.mNumFaces, 10192u);
  ASSERT_EQ(gm.mNumVertices, 3u * 10192u);
  ASSERT_TRUE(gm.HasVertexColors(0));
  for (unsigned f = 0; f < gm.mNumFaces; f += 97) {
    const aiColor4D& c = gm.mColors[0][gm.mFaces[f].mIndices[0]];
    EXPECT_EQ(std::lround(linear_to_srgb(c.r) * 255), colours[f][0]) << "face " << f;
    EXPECT_EQ(std::lround(linear_to_srgb(c.b) * 255), colours[f][2]) << "face " << f;
    const aiVector3D& p = gm.mVertices[gm.mFaces[f].mIndices[1]];
    EXPECT_EQ(p.y, static_cast<float>(mesh.positions[mesh.faces[f][1]].y));
  }
}

// ---------------------------------------------------------------------------------------------
// Atomic writes

TEST(AtomicWrite, MissingDirectoryThrowsIoErrorAndLeavesNoFile) {
  const TriMesh mesh = read_obj(data_mesh("sphere.obj"));
  const FaceColours colours(mesh.faces.size(), {{200, 100, 50}});
  TempDir dir;
  const std::string ply = dir.file("missing/out.ply");
  const std::string glb = dir.file("missing/out.glb");
  try {
    write_ply(ply, mesh, colours);
    FAIL() << "no exception";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(ply), std::string::npos) << "message names the path: " << e.what();
  }
  EXPECT_THROW(write_glb(glb, mesh, colours), IoError);
  EXPECT_FALSE(fs::exists(dir.file("missing")));
  EXPECT_EQ(dir.count_entries(), 0u);
  EXPECT_THROW(write_ply(dir.file(""), mesh, colours), IoError) << "a directory as target";
  EXPECT_EQ(dir.count_entries(), 0u);
}

TEST(AtomicWrite, FailedWriteKeepsTheGoodFile) {
  const TriMesh mesh = read_obj(data_mesh("sphere.obj"));
  const FaceColours colours(mesh.faces.size(), {{10, 20, 30}});
  TempDir dir;
  const std::string path = dir.file("good.ply");
  write_ply(path, mesh, colours);
  const std::string good = test::read_file(path);
  ASSERT_GT(good.size(), 1000u);

  // A write that fails half-way (after bytes went out) must not touch the target.
  EXPECT_THROW(write_file_atomically(path,
                                     [](std::ostream& out) {
                                       out << "partial garbage";
                                       throw IoError("simulated failure");
                                     }),
               IoError);
  EXPECT_EQ(test::read_file(path), good);
  EXPECT_EQ(dir.count_entries(), 1u) << "the temporary file was removed";
  // A stream that goes bad during the write is reported as IoError, target untouched.
  EXPECT_THROW(write_file_atomically(path, [](std::ostream& out) { out.setstate(std::ios::badbit); }), IoError);
  EXPECT_EQ(test::read_file(path), good);
  EXPECT_EQ(dir.count_entries(), 1u);
  // Invalid input is refused before anything is written.
  EXPECT_THROW(write_glb(path, mesh, FaceColours(1)), InvalidArgument);
  EXPECT_EQ(test::read_file(path), good);

  // A successful write does replace it.
  write_file_atomically(path, std::string_view("new"));
  EXPECT_EQ(test::read_file(path), "new");
  EXPECT_EQ(dir.count_entries(), 1u);
}

// ---------------------------------------------------------------------------------------------
// Preview render

namespace {
struct PixelStats {
  std::size_t distinct = 0;
  double covered = 0;  // fraction of pixels that differ from the background
  int min_x = 1 << 30, max_x = -1, min_y = 1 << 30, max_y = -1;
};
// The renderer's samples are 8-bit: the background as it comes out.
RGB quantised(const RGB& c) {
  return {std::round(c[0] * 255) / 255, std::round(c[1] * 255) / 255, std::round(c[2] * 255) / 255};
}
PixelStats stats(const Image& img, const RGB& bg) {
  PixelStats s;
  std::set<std::uint32_t> values;
  std::size_t covered = 0;
  for (int y = 0; y < img.height; ++y) {
    for (int x = 0; x < img.width; ++x) {
      const RGB& p = img.pixels[static_cast<std::size_t>(y) * img.width + x];
      std::uint32_t key = 0;
      for (float c : p) key = key * 256 + static_cast<std::uint32_t>(std::lround(c * 255));
      values.insert(key);
      if (std::abs(p[0] - bg[0]) + std::abs(p[1] - bg[1]) + std::abs(p[2] - bg[2]) > 1e-4f) {
        ++covered;
        s.min_x = std::min(s.min_x, x), s.max_x = std::max(s.max_x, x);
        s.min_y = std::min(s.min_y, y), s.max_y = std::max(s.max_y, y);
      }
    }
  }
  s.distinct = values.size();
  s.covered = static_cast<double>(covered) / img.pixels.size();
  return s;
}
}  // namespace

TEST(Render, BunnyIsFramedVariedAndDeterministic) {
  const TriMesh mesh = read_obj(data_mesh("bunny.obj"));
  const FaceColours colours = varied_colours(mesh);
  const RenderOptions options;  // 1024 x 1024, three-quarter view
  testing::internal::CaptureStderr();
  testing::internal::CaptureStdout();
  const Image a = render_preview(mesh, colours, options);
  const std::string err = testing::internal::GetCapturedStderr();
  const std::string out = testing::internal::GetCapturedStdout();
  EXPECT_EQ(err, "") << "the renderer must not print";
  EXPECT_EQ(out, "");
  ASSERT_EQ(a.width, 1024);
  ASSERT_EQ(a.height, 1024);
  ASSERT_EQ(a.pixels.size(), 1024u * 1024u);

  const RGB bg = quantised(options.background);
  const PixelStats s = stats(a, bg);
  EXPECT_GT(s.distinct, 2000u) << "varied face colours give many pixel values";
  EXPECT_GT(s.covered, 0.15) << "the mesh fills a sensible part of the frame";
  EXPECT_LT(s.covered, 0.85);
  for (const auto& [x, y] : {std::pair{0, 0}, {1023, 0}, {0, 1023}, {1023, 1023}}) {
    EXPECT_EQ(a.pixels[y * 1024 + x], bg) << "corner " << x << "," << y;
  }
  // Framed: inside the image with a margin, spanning a good part of it.
  EXPECT_GT(s.min_x, 5);
  EXPECT_GT(s.min_y, 5);
  EXPECT_LT(s.max_x, 1018);
  EXPECT_LT(s.max_y, 1018);
  EXPECT_GT(s.max_x - s.min_x, 400);
  EXPECT_GT(s.max_y - s.min_y, 400);

  const Image b = render_preview(mesh, colours, options);
  EXPECT_TRUE(a.pixels == b.pixels) << "same input, same pixels";
}

TEST(Render, OrientationAndLighting) {
  // Sphere seen head-on (camera on +Z, +Y up): red where x > 0, green where y > 0. The image's
  // right half must be red and its top half green (row 0 is the top).
  const TriMesh mesh = read_obj(data_mesh("sphere.obj"));
  FaceSignal signal(mesh.faces.size());
  for (Index f = 0; f < mesh.num_faces(); ++f) {
    const Vec3 c = face_centroid(mesh, f);
    signal[f] = {c.x > 0 ? 1.f : 0.f, c.y > 0 ? 1.f : 0.f, 0.f};
  }
  RenderOptions o;
  o.width = 200;
  o.height = 160;  // not square: the smaller side frames the sphere
  o.azimuth_deg = 0;
  o.elevation_deg = 0;
  const Image img = render_preview(mesh, signal, o);
  ASSERT_EQ(img.width, 200);
  ASSERT_EQ(img.height, 160);
  auto at = [&](double fx, double fy) { return img.pixels[int(fy * 160) * 200 + int(fx * 200)]; };
  const RGB tr = at(0.62, 0.3), tl = at(0.38, 0.3), br = at(0.62, 0.7), bl = at(0.38, 0.7);
  EXPECT_GT(tr[0], 0.3f); EXPECT_GT(tr[1], 0.3f);
  EXPECT_LT(tl[0], 0.01f); EXPECT_GT(tl[1], 0.3f);
  EXPECT_GT(br[0], 0.3f); EXPECT_LT(br[1], 0.01f);
  EXPECT_LT(bl[0], 0.01f); EXPECT_LT(bl[1], 0.01f);
  // The sphere fills about `fill` of the height: background at the top centre row 2, mesh at
  // the middle of rows 12 and 148 (fill 0.9 of 160 -> about rows 8..152).
  const RGB bg = quantised(o.background);
  EXPECT_EQ(at(0.5, 0.0125), bg);
  EXPECT_NE(at(0.5, 0.075), bg);
  EXPECT_NE(at(0.5, 0.925), bg);

  // White sphere: a grey ramp between ambient (turned away from the key light) and full white.
  const Image white = render_preview(mesh, FaceSignal(mesh.faces.size(), RGB{1, 1, 1}), o);
  float lo = 2, hi = -1;
  for (int y = 40; y < 120; ++y) {
    for (int x = 60; x < 140; ++x) {
      const RGB& p = white.pixels[y * 200 + x];
      ASSERT_EQ(p[0], p[1]);
      ASSERT_EQ(p[1], p[2]);
      lo = std::min(lo, p[0]);
      hi = std::max(hi, p[0]);
    }
  }
  EXPECT_GT(hi, 0.95f) << "faces towards the key light are lit fully";
  EXPECT_LT(lo, 0.7f) << "faces turned away are darker";
  EXPECT_GE(lo, o.ambient - 0.01f) << "never below the ambient level";
}

TEST(Render, BackFacesAreLitFromTheirOwnSide) {
  // Two-sided lighting: a square seen from behind (normal away from the camera) looks exactly
  // like the same square seen from the front, not ambient-dark.
  TriMesh front;
  front.positions = {{-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}};
  front.faces = {{0, 1, 2}, {0, 2, 3}};  // normal +Z, towards the camera at azimuth 0
  TriMesh back = front;
  back.faces = {{0, 2, 1}, {0, 3, 2}};
  RenderOptions o;
  o.width = o.height = 64;
  o.azimuth_deg = o.elevation_deg = 0;
  const FaceSignal white(2, RGB{1, 1, 1});
  const Image a = render_preview(front, white, o), b = render_preview(back, white, o);
  const RGB centre_front = a.pixels[32 * 64 + 32], centre_back = b.pixels[32 * 64 + 32];
  EXPECT_GT(centre_front[0], 0.8f);
  EXPECT_EQ(centre_back, centre_front);

  // An open real mesh (4 holes): inner faces seen through the holes are never left unlit.
  const TriMesh mesh = read_obj(data_mesh("mech_holes.obj"));
  o = {};
  o.width = o.height = 256;
  const Image img = render_preview(mesh, FaceSignal(mesh.faces.size(), RGB{0.8f, 0.8f, 0.8f}), o);
  EXPECT_GT(stats(img, quantised(o.background)).covered, 0.1);
  for (const RGB& p : img.pixels) ASSERT_GE(p[0], 0.8f * o.ambient - 0.01f);
}

TEST(Render, RejectsBadInput) {
  const TriMesh mesh = read_obj(data_mesh("sphere.obj"));
  EXPECT_THROW(render_preview(mesh, FaceSignal(3), {}), InvalidArgument);
  EXPECT_THROW(render_preview(TriMesh{}, FaceSignal{}, {}), InvalidArgument);
  RenderOptions o;
  o.width = 0;
  EXPECT_THROW(render_preview(mesh, FaceSignal(mesh.faces.size()), o), InvalidArgument);
  o = {};
  o.fov_deg = 180;
  EXPECT_THROW(render_preview(mesh, FaceSignal(mesh.faces.size()), o), InvalidArgument);
}
