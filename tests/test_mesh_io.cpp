// Mesh reading and repair (mesh/io.h, mesh/repair.h) on the real meshes of data/meshes
// (expected numbers from data/SOURCES.md), on copies written in every format by independent writers
// (assimp's exporters, CGAL's PLY/OFF writers), and on broken copies of those.
#include <gtest/gtest.h>

#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>
#include <assimp/scene.h>

#include <CGAL/IO/OFF.h>
#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "surftex/core/error.h"
#include "surftex/mesh/io.h"
#include "surftex/mesh/repair.h"
#include "surftex/mesh/trimesh.h"
#include "test_util.h"

namespace surftex {
namespace {

using test::data_file;
using test::TempDir;
using Kernel = CGAL::Simple_cartesian<double>;
using SurfaceMesh = CGAL::Surface_mesh<Kernel::Point_3>;

std::string mesh_path(const std::string& name) { return data_file("meshes/" + name); }

void write_all(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

double signed_volume(const TriMesh& m) {
  double v = 0;
  for (const auto& t : m.faces) v += dot(m.positions[t[0]], cross(m.positions[t[1]], m.positions[t[2]]));
  return v / 6;
}

// ---- every mesh of data/ loads with the topology data/SOURCES.md states ------------------------

struct Expected {
  const char* file;
  Index v, f;
  int genus;
  Index loops, components;
};

// What gtest prints for a parameter (its default is the struct's bytes).
void PrintTo(const Expected& e, std::ostream* os) {
  *os << e.file << " (V " << e.v << ", F " << e.f << ", genus " << e.genus << ", " << e.loops << " loops, "
      << e.components << " components)";
}

class DataMeshes : public ::testing::TestWithParam<Expected> {};

TEST_P(DataMeshes, LoadsWithStatedTopology) {
  const Expected e = GetParam();
  MeshReadReport report;
  const TriMesh m = load_mesh(mesh_path(e.file), {}, &report);
  const Connectivity c(m);
  const Topology t = topology(m, c);
  EXPECT_EQ(report.format, "obj");
  EXPECT_EQ(t.vertices, e.v);
  EXPECT_EQ(m.num_vertices(), e.v);
  EXPECT_EQ(t.faces, e.f);
  EXPECT_EQ(t.genus, e.genus);
  EXPECT_EQ(t.boundary_loops, e.loops);
  EXPECT_EQ(t.components, e.components);
  // data/SOURCES.md: no degenerate, duplicate or unreferenced items; consistent (outward) orientation.
  EXPECT_EQ(report.degenerate_faces, 0);
  EXPECT_EQ(report.duplicate_faces, 0);
  // assimp's OBJ loader gives each face corner its own vertex: welding brings back the file's.
  EXPECT_EQ(report.raw_vertices - report.welded_vertices, e.v - (e.components == 4 ? 1 : 0));
  EXPECT_EQ(report.flipped_faces, 0);
  EXPECT_EQ(report.nonmanifold_edges_split, 0);
  if (t.boundary_loops == 0) EXPECT_GT(signed_volume(m), 0);
}

INSTANTIATE_TEST_SUITE_P(SharedData, DataMeshes,
                         ::testing::Values(Expected{"bunny.obj", 1839, 3674, 0, 0, 1},
                                           Expected{"sphere.obj", 812, 1620, 0, 0, 1},
                                           Expected{"torus_knot.obj", 3200, 6400, 1, 0, 1},
                                           Expected{"elephant.obj", 2775, 5558, 3, 0, 1},
                                           Expected{"mech_holes.obj", 5246, 10192, 0, 4, 1},
                                           // 529 vertices + 1 copy of the split non-manifold vertex;
                                           // the handle then is its own edge-connected component:
                                           // body, handle, lid, spout (data/SOURCES.md: 4 edge-connected).
                                           Expected{"teapot_unclean.obj", 530, 992, 0, 6, 4}),
                         [](const auto& info) {
                           std::string n = info.param.file;
                           return n.substr(0, n.find('.'));
                         });

// ---- teapot_unclean: the one non-manifold vertex is split ------------------------------------

TEST(Repair, TeapotNonManifoldVertexIsSplit) {
  MeshReadReport report;
  const TriMesh m = load_mesh(mesh_path("teapot_unclean.obj"), {}, &report);
  EXPECT_EQ(report.raw_vertices - report.welded_vertices, 529);
  EXPECT_EQ(report.nonmanifold_vertices_split, 1);
  EXPECT_EQ(report.nonmanifold_edges_split, 0);
  EXPECT_NO_THROW(Connectivity{m});
  Index count = 0;
  const auto label = Connectivity(m).face_components(&count);
  std::vector<Index> sizes(count, 0);
  for (Index l : label) ++sizes[l];
  std::sort(sizes.begin(), sizes.end());
  EXPECT_EQ(sizes, (std::vector<Index>{128, 128, 240, 496}));  // data/SOURCES.md, edge-connected
  // The split vertex sits where data/SOURCES.md says the handle meets the body: two vertices there.
  int at_junction = 0;
  for (const Vec3& p : m.positions) at_junction += distance(p, Vec3{-11.07, -3.375, 0}) < 1e-2;
  EXPECT_EQ(at_junction, 2);
}

TEST(Repair, TeapotRefusedWithoutRepair) {
  MeshReadOptions options;
  options.repair_nonmanifold = false;
  try {
    load_mesh(mesh_path("teapot_unclean.obj"), options);
    FAIL() << "expected TopologyError";
  } catch (const TopologyError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("1 non-manifold vertices"), std::string::npos) << what;
    EXPECT_NE(what.find("teapot_unclean.obj"), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos);
  }
}

TEST(Repair, SmallComponentsDropped) {
  MeshReadOptions options;
  options.drop_components_below = 0.2;  // handle and spout (128 of 992 faces each)
  MeshReadReport report;
  const TriMesh m = load_mesh(mesh_path("teapot_unclean.obj"), options, &report);
  EXPECT_EQ(report.small_components_dropped, 2);
  EXPECT_EQ(m.num_faces(), 496 + 240);
  EXPECT_NO_THROW(Connectivity{m});
  options.drop_components_below = 1.5;
  EXPECT_THROW(load_mesh(mesh_path("teapot_unclean.obj"), options), InvalidArgument);
}

// ---- connectivity -----------------------------------------------------------------------------

TEST(Connectivity, TwinsRunBackAndTheFirstErrorInFaceOrderIsReported) {
  // Every halfedge's twin runs back along it, is unique, and boundary halfedges have none.
  for (const char* name : {"sphere.obj", "bunny.obj"}) {
    const TriMesh m = load_mesh(mesh_path(name));
    const Connectivity c(m);
    Index boundary = 0;
    for (Index h = 0; h < c.num_halfedges(); ++h) {
      const Index o = c.opposite(h);
      if (o == kNone) {
        ++boundary;
        continue;
      }
      EXPECT_EQ(c.source(o), c.target(h)) << name << " halfedge " << h;
      EXPECT_EQ(c.target(o), c.source(h)) << name << " halfedge " << h;
      EXPECT_EQ(c.opposite(o), h) << name << " halfedge " << h;
    }
    EXPECT_EQ(boundary, c.num_boundary_edges()) << name;
    EXPECT_EQ(c.num_edges(), (c.num_halfedges() + boundary) / 2) << name;
  }
  // A fan: one vertex with a thousand faces around it, the rim a boundary.
  {
    const int n = 1000;
    TriMesh m;
    m.positions.assign(n + 1, Vec3{0, 0, 0});
    for (int i = 0; i < n; ++i) m.faces.push_back({0, Index(1 + i), Index(1 + (i + 1) % n)});
    const Connectivity c(m);
    EXPECT_EQ(c.valence(0), n);
    EXPECT_FALSE(c.is_boundary_vertex(0));
    EXPECT_EQ(c.num_boundary_edges(), n);
    EXPECT_EQ(c.num_edges(), 2 * n);
  }
  // Of a degenerate face and a directed edge used twice, the one met first in face order.
  const auto message = [](std::vector<std::array<Index, 3>> faces) {
    TriMesh m;
    m.positions.assign(6, Vec3{0, 0, 0});
    m.faces = std::move(faces);
    try {
      Connectivity c(m);
    } catch (const TopologyError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message({{0, 1, 2}, {0, 1, 3}, {4, 4, 5}}).find("edge 0-1 is used twice in the same direction"),
            std::string::npos);
  EXPECT_NE(message({{4, 4, 5}, {0, 1, 2}, {0, 1, 3}}).find("face 0 is degenerate"), std::string::npos);
  EXPECT_NE(message({{0, 1, 2}, {3, 4, 5}, {5, 2, 2}}).find("face 2 is degenerate"), std::string::npos);
  EXPECT_NE(message({{0, 1, 2}, {3, 4, 5}, {5, 3, 3}}).find("edge 5-3 is used twice"), std::string::npos);
  EXPECT_NE(message({{0, 1, 2}, {2, 1, 3}, {3, 1, 2}}).find("edge 1-2 is used twice"), std::string::npos);
}

// ---- orientation ------------------------------------------------------------------------------

TEST(Repair, FlippedFaceComesBackConsistent) {
  const TriMesh good = load_mesh(mesh_path("sphere.obj"));
  TriMesh m = good;
  std::swap(m.faces[100][1], m.faces[100][2]);
  EXPECT_THROW(Connectivity{m}, TopologyError);
  MeshReadReport report;
  repair_mesh(m, nullptr, {}, &report);
  EXPECT_EQ(report.flipped_faces, 1);
  EXPECT_EQ(m.faces, good.faces);
  EXPECT_NO_THROW(Connectivity{m});
}

TEST(Repair, InsideOutClosedMeshComesBackOutward) {
  const TriMesh good = load_mesh(mesh_path("bunny.obj"));
  TriMesh m = good;
  for (auto& t : m.faces) std::swap(t[1], t[2]);
  ASSERT_LT(signed_volume(m), 0);
  MeshReadReport report;
  repair_mesh(m, nullptr, {}, &report);
  EXPECT_EQ(report.flipped_faces, good.num_faces());
  EXPECT_GT(signed_volume(m), 0);
  EXPECT_EQ(m.faces, good.faces);
}

TEST(Repair, InsideOutFileIsTurnedOutward) {
  // Through a file, written by CGAL's OFF writer.
  const TriMesh good = load_mesh(mesh_path("torus_knot.obj"));
  std::vector<Kernel::Point_3> points;
  for (const Vec3& p : good.positions) points.emplace_back(p.x, p.y, p.z);
  std::vector<std::vector<std::size_t>> polygons;
  for (const auto& t : good.faces) polygons.push_back({std::size_t(t[0]), std::size_t(t[2]), std::size_t(t[1])});
  TempDir dir;
  ASSERT_TRUE(CGAL::IO::write_OFF(dir.file("inside_out.off"), points, polygons, CGAL::parameters::stream_precision(17)));
  MeshReadReport report;
  const TriMesh m = load_mesh(dir.file("inside_out.off"), {}, &report);
  EXPECT_EQ(report.format, "off");
  EXPECT_EQ(report.flipped_faces, good.num_faces());
  EXPECT_GT(signed_volume(m), 0);
}

TEST(Repair, MoebiusStripIsRefused) {
  TriMesh m;
  const int n = 12;
  for (int i = 0; i < n; ++i) {
    const double u = 2 * M_PI * i / n;
    for (double s : {-0.3, 0.3})
      m.positions.push_back({(1 + s * std::cos(u / 2)) * std::cos(u), (1 + s * std::cos(u / 2)) * std::sin(u),
                             s * std::sin(u / 2)});
  }
  for (int i = 0; i < n; ++i) {
    const Index a = 2 * i, b = 2 * i + 1;
    const bool last = i == n - 1;
    const Index c = last ? 0 : 2 * i + 3, d = last ? 1 : 2 * i + 2;  // the half twist swaps sides
    m.faces.push_back({a, b, c});
    m.faces.push_back({a, c, d});
  }
  try {
    repair_mesh(m, nullptr);
    FAIL() << "expected TopologyError";
  } catch (const TopologyError& e) {
    EXPECT_NE(std::string(e.what()).find("non-orientable"), std::string::npos) << e.what();
  }
}

// ---- degenerate, duplicate, non-manifold edges --------------------------------------------------

TEST(Repair, DegenerateAndDuplicateFacesDropped) {
  TriMesh m = test::octahedron();
  const Index nf = m.num_faces();
  std::vector<std::array<std::uint8_t, 3>> colours(nf);
  for (Index f = 0; f < nf; ++f) colours[f] = {std::uint8_t(f), 0, 0};
  m.faces.push_back({m.faces[3][0], m.faces[3][2], m.faces[3][1]});  // duplicate, opposite order
  colours.push_back({200, 0, 0});
  m.faces.push_back({0, 0, 1});  // repeated vertex
  colours.push_back({201, 0, 0});
  m.positions.push_back({2, 0, 0});  // collinear with vertices 0 and 1 ((1,0,0), (-1,0,0))
  m.faces.push_back({0, 1, m.num_vertices() - 1});
  colours.push_back({202, 0, 0});
  MeshReadReport report;
  repair_mesh(m, &colours, {}, &report);
  EXPECT_EQ(report.degenerate_faces, 2);
  EXPECT_EQ(report.duplicate_faces, 1);
  EXPECT_EQ(m.num_faces(), nf);
  EXPECT_EQ(m.num_vertices(), 6);  // the collinear extra vertex is unreferenced now
  ASSERT_EQ(colours.size(), std::size_t(nf));
  for (Index f = 0; f < nf; ++f) EXPECT_EQ(colours[f][0], f);
  EXPECT_NO_THROW(Connectivity{m});
}

TEST(Repair, ThreePagesOnOneEdgeAreDetached) {
  TriMesh m;
  m.positions = {{0, 0, 0}, {0, 0, 1}, {1, 0, 0.5}, {-1, 0.5, 0.5}, {-1, -0.5, 0.5}};
  m.faces = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}};
  MeshReadReport report;
  repair_mesh(m, nullptr, {}, &report);
  EXPECT_EQ(report.nonmanifold_edges_split, 1);
  EXPECT_EQ(m.num_faces(), 3);
  EXPECT_EQ(m.num_vertices(), 7);  // the detached page got its own copy of the edge
  EXPECT_NO_THROW(Connectivity{m});
}

TEST(Repair, TwoTetrahedraSharingAnEdgeAreSeparated) {
  TriMesh m;
  // Tetrahedra {0,1,2,3} and {0,1,4,5}, sharing edge 0-1, both outward.
  m.positions = {{0, 0, 0}, {0, 0, 1}, {1, 0, 0.5}, {0.5, 1, 0.5}, {-1, 0, 0.5}, {-0.5, -1, 0.5}};
  auto tet = [&](Index a, Index b, Index c, Index d) {
    const Vec3 centre = (m.positions[a] + m.positions[b] + m.positions[c] + m.positions[d]) / 4.0;
    for (std::array<Index, 3> t : {std::array<Index, 3>{a, b, c}, {a, b, d}, {a, c, d}, {b, c, d}}) {
      m.faces.push_back(t);
      const Index f = m.num_faces() - 1;
      if (dot(face_normal(m, f), face_centroid(m, f) - centre) < 0) std::swap(m.faces[f][1], m.faces[f][2]);
    }
  };
  tet(0, 1, 2, 3);
  tet(0, 1, 4, 5);
  MeshReadReport report;
  repair_mesh(m, nullptr, {}, &report);
  EXPECT_EQ(report.nonmanifold_edges_split, 1);
  EXPECT_EQ(m.num_vertices(), 8);
  const Connectivity c(m);
  const Topology t = topology(m, c);
  EXPECT_EQ(t.components, 2);
  EXPECT_EQ(t.boundary_loops, 0);
  EXPECT_EQ(t.genus, 0);
}

// ---- every format: copies written by independent writers read back -----------------------------

/// Writes sphere.obj in every format; returns the paths.
std::vector<std::string> write_copies(const TempDir& dir) {
  std::vector<std::string> paths;
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(mesh_path("sphere.obj"), 0);
  EXPECT_NE(scene, nullptr);
  if (!scene) return paths;
  Assimp::Exporter exporter;
  const std::pair<const char*, const char*> formats[] = {{"stl", "ascii.stl"},   {"stlb", "binary.stl"},
                                                         {"gltf2", "copy.gltf"}, {"glb2", "copy.glb"},
                                                         {"objnomtl", "copy.obj"}, {"ply", "assimp.ply"}};
  for (const auto& [id, name] : formats) {
    EXPECT_EQ(exporter.Export(scene, id, dir.file(name)), AI_SUCCESS) << id << ": " << exporter.GetErrorString();
    paths.push_back(dir.file(name));
  }
  // PLY with face colours (CGAL's Surface_mesh writer, "f:color"), ascii and binary; OFF.
  const TriMesh m = load_mesh(mesh_path("sphere.obj"));
  SurfaceMesh sm;
  for (const Vec3& p : m.positions) sm.add_vertex(Kernel::Point_3(p.x, p.y, p.z));
  for (const auto& t : m.faces)
    sm.add_face(SurfaceMesh::Vertex_index(t[0]), SurfaceMesh::Vertex_index(t[1]), SurfaceMesh::Vertex_index(t[2]));
  auto colour = sm.add_property_map<SurfaceMesh::Face_index, CGAL::IO::Color>("f:color").first;
  for (auto f : sm.faces())
    colour[f] = CGAL::IO::Color(std::uint8_t(f.idx() % 256), std::uint8_t(f.idx() * 7 % 256), std::uint8_t(f.idx() * 13 % 256));
  EXPECT_TRUE(CGAL::IO::write_PLY(dir.file("ascii.ply"), sm, CGAL::parameters::use_binary_mode(false).stream_precision(17)));
  EXPECT_TRUE(CGAL::IO::write_PLY(dir.file("binary.ply"), sm, CGAL::parameters::use_binary_mode(true)));
  EXPECT_TRUE(CGAL::IO::write_OFF(dir.file("copy.off"), sm, CGAL::parameters::stream_precision(17)));
  paths.push_back(dir.file("ascii.ply"));
  paths.push_back(dir.file("binary.ply"));
  paths.push_back(dir.file("copy.off"));
  return paths;
}

TEST(Formats, CopiesReadBackWithSameFaces) {
  TempDir dir;
  for (const std::string& path : write_copies(dir)) {
    SCOPED_TRACE(path);
    MeshReadReport report;
    MeshData raw;
    ASSERT_NO_THROW(raw = read_mesh_file(path, &report));
    EXPECT_EQ(raw.mesh.num_faces(), 1620);
    EXPECT_EQ(raw.mesh.num_vertices(), 812);  // welded, whatever the file stores (STL: 3 per face)
    const TriMesh m = load_mesh(path);
    EXPECT_EQ(m.num_faces(), 1620);
    const Topology t = topology(m, Connectivity(m));
    EXPECT_EQ(t.genus, 0);
    EXPECT_EQ(t.boundary_loops, 0);
    EXPECT_GT(signed_volume(m), 0);
  }
}

TEST(Formats, PlyFaceColoursAreRead) {
  TempDir dir;
  write_copies(dir);
  for (const char* name : {"ascii.ply", "binary.ply"}) {
    SCOPED_TRACE(name);
    const MeshData d = read_mesh_file(dir.file(name));
    ASSERT_EQ(d.face_colours.size(), 1620u);
    for (std::size_t f = 0; f < d.face_colours.size(); ++f) {
      EXPECT_EQ(d.face_colours[f][0], f % 256);
      EXPECT_EQ(d.face_colours[f][1], f * 7 % 256);
      EXPECT_EQ(d.face_colours[f][2], f * 13 % 256);
    }
    EXPECT_EQ(load_mesh_data(dir.file(name)).face_colours, d.face_colours);  // repair keeps them
  }
  EXPECT_TRUE(read_mesh_file(dir.file("assimp.ply")).face_colours.empty());
}

TEST(Formats, GlbNodeTransformIsApplied) {
  TempDir dir;
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(mesh_path("sphere.obj"), 0);
  ASSERT_NE(scene, nullptr);
  aiMatrix4x4 scale;
  aiMatrix4x4::Scaling(aiVector3D(2, 2, 2), scale);
  scene->mRootNode->mTransformation = scale * scene->mRootNode->mTransformation;
  Assimp::Exporter exporter;
  ASSERT_EQ(exporter.Export(scene, "glb2", dir.file("scaled.glb")), AI_SUCCESS);
  const TriMesh original = load_mesh(mesh_path("sphere.obj"));
  const TriMesh m = load_mesh(dir.file("scaled.glb"));
  ASSERT_EQ(m.num_faces(), original.num_faces());
  EXPECT_NEAR(signed_volume(m), 8 * signed_volume(original), 1e-3 * signed_volume(m));
}

// ---- broken files are refused with surftex::Error, never a crash ------------------------------

TEST(Formats, TruncatedCopiesAreRefused) {
  TempDir dir;
  for (const std::string& path : write_copies(dir)) {
    const std::string bytes = test::read_file(path);
    const std::string ext = path.substr(path.rfind('.'));
    if (ext == ".gltf") {
      // The JSON cut in half; and the buffer it points to cut short.
      write_all(dir.file("cut.gltf"), bytes.substr(0, bytes.size() / 2));
      EXPECT_THROW(read_mesh_file(dir.file("cut.gltf")), FormatError);
      const std::string bin = dir.file("copy.bin");
      const std::string buffer = test::read_file(bin);
      ASSERT_FALSE(buffer.empty());
      write_all(bin, buffer.substr(0, buffer.size() * 3 / 4));
      EXPECT_THROW(read_mesh_file(path), FormatError) << "truncated .bin";
      write_all(bin, buffer);
      continue;
    }
    for (double frac : {0.9, 0.5, 0.1}) {
      std::size_t n = static_cast<std::size_t>(bytes.size() * frac);
      if (ext == ".obj") {
        // Cut inside a face line, after its second index: visibly incomplete.
        const std::size_t f = bytes.find("\nf ", n);
        ASSERT_NE(f, std::string::npos);
        n = bytes.find(' ', bytes.find(' ', f + 3) + 1);
      }
      const std::string cut = dir.file("cut" + ext);
      write_all(cut, bytes.substr(0, n));
      SCOPED_TRACE(path + " cut to " + std::to_string(n) + " of " + std::to_string(bytes.size()) + " bytes");
      EXPECT_THROW(read_mesh_file(cut), FormatError);
    }
  }
}

TEST(Formats, CutsAnywhereNeverCrash) {
  // OBJ, ascii PLY/OFF have no end marker a reader could miss: a cut at a line end may read as a
  // smaller valid mesh. Whatever happens, it is a surftex::Error or a mesh no larger than the file's.
  TempDir dir;
  for (const std::string& path : write_copies(dir)) {
    const std::string bytes = test::read_file(path);
    const std::string ext = path.substr(path.rfind('.'));
    std::mt19937 rng(7);
    for (int k = 0; k < 12; ++k) {
      const std::size_t n = std::uniform_int_distribution<std::size_t>(0, bytes.size() - 1)(rng);
      write_all(dir.file("anycut" + ext), bytes.substr(0, n));
      try {
        const MeshData d = read_mesh_file(dir.file("anycut" + ext));
        EXPECT_LE(d.mesh.num_faces(), 1620) << path << " cut to " << n;
        EXPECT_TRUE(ext == ".obj" || ext == ".ply" || ext == ".off") << path << " cut to " << n << " was accepted";
      } catch (const Error&) {
      }
    }
  }
}

TEST(Formats, WrongContentForTheExtensionIsRefused) {
  // Regression (fuzzing): a truncated ascii PLY named .gltf reached assimp's PLY loader through
  // its content-sniffing fallback and abort()ed in aiProcess_Triangulate.
  TempDir dir;
  for (const std::string& path : write_copies(dir)) {
    const std::string bytes = test::read_file(path);
    const std::string own = path.substr(path.rfind('.'));
    for (const char* ext : {".obj", ".ply", ".off", ".stl", ".gltf", ".glb"}) {
      if (own == ext) continue;
      write_all(dir.file(std::string("wrong") + ext), bytes.substr(0, bytes.size() / 2));
      EXPECT_THROW(read_mesh_file(dir.file(std::string("wrong") + ext)), FormatError) << path << " as " << ext;
    }
  }
}

TEST(Formats, GltfLineLoopsAreRefused) {
  // Regression (fuzzing): assimp 5.2.5 crashed (SIGSEGV) on a line-loop primitive whose indices
  // were out of range; line loops are refused before assimp runs.
  TempDir dir;
  write_copies(dir);
  for (const char* name : {"copy.glb", "copy.gltf"}) {
    std::string bytes = test::read_file(dir.file(name));
    const std::size_t key = bytes.find("\"mode\":");
    ASSERT_NE(key, std::string::npos) << name;
    const std::size_t at = bytes.find('4', key);
    ASSERT_LE(at, key + 9) << name;
    bytes[at] = '2';
    const std::string path = dir.file(std::string("loop_") + name);
    write_all(path, bytes);
    try {
      read_mesh_file(path);
      ADD_FAILURE() << name << " was accepted";
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find("line-loop"), std::string::npos) << e.what();
    }
  }
}

TEST(Formats, GarbageIsRefused) {
  TempDir dir;
  std::mt19937 rng(42);
  std::string garbage(4096, '\0');
  for (char& c : garbage) c = static_cast<char>(rng());
  std::string text_garbage;
  for (int i = 0; i < 300; ++i) text_garbage += "lorem ipsum " + std::to_string(rng()) + " dolor\n";
  for (const char* ext : {".obj", ".ply", ".off", ".stl", ".gltf", ".glb"}) {
    for (const std::string& g : {garbage, text_garbage}) {
      write_all(dir.file(std::string("garbage") + ext), g);
      EXPECT_THROW(read_mesh_file(dir.file(std::string("garbage") + ext)), FormatError) << ext;
    }
    // A right header followed by garbage.
    std::string headed;
    if (std::string(ext) == ".ply") headed = "ply\nformat binary_little_endian 1.0\nelement vertex 100\nproperty float x\nproperty float y\nproperty float z\nelement face 100\nproperty list uchar int vertex_indices\nend_header\n";
    if (std::string(ext) == ".off") headed = "OFF\n100 100 0\n";
    if (std::string(ext) == ".glb") headed = std::string("glTF\2\0\0\0", 8) + std::string("\0\20\0\0", 4);
    if (!headed.empty()) {
      write_all(dir.file(std::string("headed") + ext), headed + garbage);
      EXPECT_THROW(read_mesh_file(dir.file(std::string("headed") + ext)), FormatError) << ext;
    }
  }
}

TEST(Formats, BadValuesAreRefused) {
  TempDir dir;
  auto refused = [&](const std::string& name, const std::string& text, const std::string& needle) {
    write_all(dir.file(name), text);
    try {
      read_mesh_file(dir.file(name));
      ADD_FAILURE() << name << " was accepted";
    } catch (const FormatError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(name), std::string::npos) << what;
      EXPECT_NE(what.find(needle), std::string::npos) << what;
      EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    }
  };
  refused("nan.obj", "v 0 0 0\nv 1 0 nan\nv 1 1 0\nf 1 2 3\n", "NaN");
  refused("inf.obj", "v 0 0 0\nv 1 0 inf\nv 1 1 0\nf 1 2 3\n", "NaN or infinite");
  refused("range.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\nf 1 2 7\n", "OBJ");
  refused("range.off", "OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 9\n", "OFF");
  refused("nan.off", "OFF\n3 1 0\n0 0 0\n1 0 nan\n1 1 0\n3 0 1 2\n", "OFF");
  refused("range.ply",
          "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
          "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n",
          "out of range");
  refused("points.ply",
          "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
          "end_header\n0 0 0\n1 0 0\n0 1 0\n",
          "no triangles");
  refused("hugecount.ply",
          "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
          "element face 1\nproperty list int int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n1000000000 0 1 2\n",
          "count type 'int'");
  // Regressions (fuzzing): CGAL's header parser dereferenced a missing element (SIGSEGV).
  refused("keyword.ply",
          "ply\nformat binary_little_endian 1.0\nel]ment vertex 3\nproperty double x\nproperty double y\n"
          "property double z\nend_header\n" + std::string(72, '\0'),
          "PLY header line 3");
  refused("noelement.ply",
          "ply\nformat ascii 1.0\ncomment x\nproperty float x\nelement vertex 1\nend_header\n0\n",
          "'property' before any 'element'");
  refused("proptype.ply",
          "ply\nformat ascii 1.0\nelement vertex 1\nproperty float33 x\nend_header\n0\n", "unknown property type");
  refused("hugeface.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n1000000000 0 1 2\n", "vertices, more than the file");
  refused("lines.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nl 1 2\nl 2 3\n", "no triangles");
  refused("cutv.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\nv 1 2", "cut off");
  refused("cutf.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3", "cut off");
  refused("cutfs.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1/1 3/", "cut off");
  std::string stl(84, '\0');
  const std::uint32_t count = 10;
  std::memcpy(stl.data() + 80, &count, 4);
  refused("short.stl", stl + std::string(50 * 9, '\0'), "announces 10 triangles");
  refused("mesh.xyz", "0 0 0\n", "unknown extension");
  refused("empty.obj", "", "empty");
  // A complete last line without a newline is fine.
  write_all(dir.file("nonl.obj"), "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3");
  EXPECT_EQ(read_mesh_file(dir.file("nonl.obj")).mesh.num_faces(), 1);
}

TEST(Formats, MissingFileIsIoError) {
  TempDir dir;
  EXPECT_THROW(read_mesh_file(dir.file("nothing.obj")), IoError);
  EXPECT_THROW(read_mesh_file(dir.path().string()), IoError);
  EXPECT_THROW(load_mesh(dir.file("nothing.ply")), IoError);
}

TEST(Formats, PolygonsAreTriangulatedAndWelded) {
  TempDir dir;
  // A cube of quads with every face's corners written separately (24 vertices).
  const char* off =
      "OFF\n8 6 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n"
      "4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 4\n4 1 2 6 5\n4 2 3 7 6\n4 3 0 4 7\n";
  write_all(dir.file("cube.off"), off);
  std::string obj = "o cube\n";
  const int quads[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4}, {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};
  const int corner[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  int next = 1;
  for (const auto& q : quads) {
    for (int k : q) obj += "v " + std::to_string(corner[k][0]) + " " + std::to_string(corner[k][1]) + " " + std::to_string(corner[k][2]) + "\n";
    obj += "f " + std::to_string(next) + " " + std::to_string(next + 1) + " " + std::to_string(next + 2) + " " + std::to_string(next + 3) + "\n";
    next += 4;
  }
  write_all(dir.file("cube.obj"), obj);
  for (const char* name : {"cube.off", "cube.obj"}) {
    SCOPED_TRACE(name);
    MeshReadReport report;
    const TriMesh m = load_mesh(dir.file(name), {}, &report);
    EXPECT_EQ(m.num_faces(), 12);
    EXPECT_EQ(m.num_vertices(), 8);
    EXPECT_NEAR(signed_volume(m), 1.0, 1e-12);
    EXPECT_EQ(topology(m, Connectivity(m)).genus, 0);
  }
}

}  // namespace
}  // namespace surftex
