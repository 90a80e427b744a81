// Remeshing into the base G_0 (paper section 4.2) and mesh statistics, on the shared meshes.
//
// What a base must be (remesh.h): topology kept, face count near the target, near-equilateral
// faces (min angle >= 20 degrees, edge length cv <= 0.2), >= 80 % of interior vertices of
// valence 6, manifold and outward for the face hierarchy. docs/remeshing.md has the numbers;
// tests/remesh_stats.cpp prints them.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <tuple>

#include <nlohmann/json.hpp>

#include "surftex/core/error.h"
#include "surftex/hierarchy/face_hierarchy.h"
#include "surftex/mesh/decimate.h"
#include "surftex/mesh/displace.h"
#include "surftex/mesh/io.h"
#include "surftex/hierarchy/base_stats.h"
#include "surftex/mesh/mesh_stats.h"
#include "surftex/mesh/remesh.h"
#include "test_util.h"

using namespace surftex;

namespace {

TriMesh load(const std::string& name) { return load_mesh(test::data_file("meshes/" + name + ".obj")); }

// Six times the signed volume (positive for a closed mesh whose faces face outward).
double signed_volume6(const TriMesh& m) {
  double v = 0;
  for (const auto& f : m.faces) v += dot(m.positions[f[0]], cross(m.positions[f[1]], m.positions[f[2]]));
  return v;
}


// Total length of the edges whose dihedral angle exceeds 60 degrees.
double sharp_edge_length(const TriMesh& m) {
  const Connectivity c(m);
  double total = 0;
  for (Index h = 0; h < c.num_halfedges(); ++h) {
    const Index o = c.opposite(h);
    if (o == kNone || o < h) continue;
    if (dot(face_normal(m, he_face(h)), face_normal(m, he_face(o))) < 0.5)
      total += distance(m.positions[c.source(h)], m.positions[c.target(h)]);
  }
  return total;
}

struct Case {
  const char* mesh;
  std::int64_t target;
};

// What gtest prints for a parameter (its default is the struct's bytes).
void PrintTo(const Case& c, std::ostream* os) { *os << c.mesh << " at " << c.target << " faces"; }

class RemeshMeshes : public ::testing::TestWithParam<Case> {};

}  // namespace

TEST_P(RemeshMeshes, BaseKeepsTopologyAndIsRegular) {
  const Case c = GetParam();
  const TriMesh input = load(c.mesh);
  const MeshStats in = compute_base_stats(input);
  ASSERT_TRUE(in.manifold);

  RemeshOptions opts;
  opts.target_faces = c.target;
  RemeshReport report;
  const TriMesh base = remesh_to_base(input, opts, &report);
  const MeshStats s = compute_base_stats(base);
  SCOPED_TRACE(std::string(c.mesh) + " -> " + std::to_string(c.target) + ": " + mesh_stats_text(s, "base"));

  // Topology kept.
  ASSERT_TRUE(s.manifold);
  EXPECT_EQ(s.genus, in.genus);
  EXPECT_EQ(s.boundary_loops, in.boundary_loops);
  EXPECT_EQ(s.components, in.components);
  EXPECT_EQ(s.vertices, base.num_vertices());  // no unreferenced vertices
  EXPECT_EQ(report.faces, base.num_faces());

  // Face count within 10 % of the target.
  EXPECT_NEAR(static_cast<double>(s.faces), static_cast<double>(c.target), 0.10 * static_cast<double>(c.target));

  // Shape: paper section 4.2 (near-equilateral, near-equal area, most vertices of valence 6).
  EXPECT_GE(s.valence6_fraction, 0.80);
  EXPECT_GE(s.min_angle_deg, 20.0);
  EXPECT_LE(s.edge_length_cv, 0.20);

  // Two-colouring numbers: computed, and consistent (each odd vertex needs a conflict edge at
  // it, and a conflict edge serves two vertices).
  EXPECT_GE(s.odd_valence, 0);
  EXPECT_GE(s.coloring_conflicts, (s.odd_valence + 1) / 2);
  Index hist_total = 0, hist_odd = 0;
  for (const auto& [valence, count] : s.valence_histogram) {
    hist_total += count;
    if (valence % 2) hist_odd += count;
  }
  EXPECT_EQ(hist_total, s.interior_vertices);
  EXPECT_EQ(hist_odd, s.odd_valence);

  // Regularisation beat CGAL's result by a clear margin (it was ~65-72 % valence 6 there).
  // Orientation: outward (closed meshes enclose a positive volume), and the face hierarchy
  // accepts the base.
  if (in.boundary_loops == 0) {
    EXPECT_GT(signed_volume6(input), 0.0);
    EXPECT_GT(signed_volume6(base), 0.0);
    // A coarse base cuts a little inside convex parts: 5-7 % less volume at 2,000 faces.
    EXPECT_NEAR(signed_volume6(base), signed_volume6(input), 0.10 * signed_volume6(input));
  }
  const FaceHierarchy hierarchy = FaceHierarchy::from_base(base, 2, SubdivisionRule::kButterfly);
  EXPECT_EQ(hierarchy.finest().num_faces(), 4 * base.num_faces());
  EXPECT_EQ(hierarchy.base_colour_conflicts(), s.coloring_conflicts);

  // Vertices lie on the input surface: each is within the input's longest edge of an input
  // vertex (a point of a triangle is that close to one of its corners); the area is near the
  // input's (the elephant loses 7 % at 2,000 faces: its small wrinkles).
  double longest = 0;
  for (const auto& f : input.faces)
    for (int i = 0; i < 3; ++i) longest = std::max(longest, distance(input.positions[f[i]], input.positions[f[(i + 1) % 3]]));
  double worst = 0;
  for (const Vec3& p : base.positions) {
    double nearest = std::numeric_limits<double>::infinity();
    for (const Vec3& q : input.positions) nearest = std::min(nearest, dot(p - q, p - q));
    worst = std::max(worst, std::sqrt(nearest));
  }
  EXPECT_LE(worst, longest);
  EXPECT_NEAR(s.total_area, in.total_area, 0.10 * in.total_area);
}

// 2,000 faces on every mesh; 8,000 on the genus-3 one and the one with holes (8,000 on all five
// takes about twice as long and gave the same picture: docs/remeshing.md).
INSTANTIATE_TEST_SUITE_P(SharedMeshes, RemeshMeshes,
                         ::testing::Values(Case{"bunny", 2000}, Case{"elephant", 2000}, Case{"torus_knot", 2000},
                                           Case{"mech_holes", 2000}, Case{"sphere", 2000}, Case{"elephant", 8000},
                                           Case{"mech_holes", 8000}),
                         [](const ::testing::TestParamInfo<Case>& info) {
                           return std::string(info.param.mesh) + "_" + std::to_string(info.param.target);
                         });

TEST(Remesh, StepsImproveOnCgal) {
  const TriMesh input = load("bunny");
  RemeshOptions opts;
  opts.target_faces = 2000;
  opts.record_stages = true;
  RemeshReport report;
  remesh_to_base(input, opts, &report);
  ASSERT_EQ(report.stages.size(), 3u);
  EXPECT_EQ(report.stages[0].name, "cgal");
  EXPECT_EQ(report.stages[1].name, "regularize");
  EXPECT_EQ(report.stages[2].name, "parity");
  const MeshStats& cgal = report.stages[0].stats;
  const MeshStats& reg = report.stages[1].stats;
  const MeshStats& par = report.stages[2].stats;
  EXPECT_GT(reg.valence6_fraction, cgal.valence6_fraction + 0.08);
  EXPECT_LT(par.odd_valence, reg.odd_valence);
  EXPECT_LT(reg.edge_length_cv, cgal.edge_length_cv);
  EXPECT_GE(report.remesh_runs, 1);
  EXPECT_GT(report.target_edge_length, 0.0);

  // valence_improvement = false gives CGAL's result alone.
  opts.valence_improvement = false;
  opts.record_stages = false;
  const MeshStats only_cgal = compute_base_stats(remesh_to_base(input, opts));
  EXPECT_NEAR(only_cgal.valence6_fraction, cgal.valence6_fraction, 1e-12);
}

TEST(Remesh, CubeKeepsCreasesAndCorners) {
  const TriMesh cube = test::grid_cube(12);
  ASSERT_NEAR(sharp_edge_length(cube), 12.0, 1e-9);
  RemeshOptions opts;
  opts.target_faces = 1200;
  RemeshReport report;
  const TriMesh base = remesh_to_base(cube, opts, &report);
  EXPECT_GT(report.crease_edges, 0);
  const MeshStats s = compute_base_stats(base);
  EXPECT_EQ(s.genus, 0);
  EXPECT_NEAR(static_cast<double>(s.faces), 1200.0, 120.0);
  // The twelve edges of the cube are still there, as chains of base edges.
  EXPECT_NEAR(sharp_edge_length(base), 12.0, 0.05);
  // So are its eight corners.
  for (int corner = 0; corner < 8; ++corner) {
    const Vec3 p(corner & 1, (corner >> 1) & 1, (corner >> 2) & 1);
    double nearest = 1e9;
    for (const Vec3& q : base.positions) nearest = std::min(nearest, distance(p, q));
    EXPECT_LT(nearest, 1e-9) << "corner " << corner;
  }
  EXPECT_GE(s.min_angle_deg, 20.0);

  // Without creases the edges are rounded off.
  opts.keep_sharp_creases = false;
  const TriMesh round = remesh_to_base(cube, opts);
  EXPECT_LT(sharp_edge_length(round), 6.0);
}

TEST(Remesh, KeepBoundaryVerticesKeepsEveryInputBoundaryVertex) {
  const TriMesh input = load("mech_holes");
  const Connectivity conn(input);
  std::set<std::tuple<double, double, double>> boundary;
  for (Index v = 0; v < input.num_vertices(); ++v)
    if (conn.vertex_halfedge(v) != kNone && conn.is_boundary_vertex(v))
      boundary.insert({input.positions[v].x, input.positions[v].y, input.positions[v].z});
  ASSERT_EQ(boundary.size(), 304u);
  RemeshOptions opts;
  opts.target_faces = 4000;
  opts.keep_boundary_vertices = true;
  const TriMesh base = remesh_to_base(input, opts);
  const Connectivity bc(base);
  std::set<std::tuple<double, double, double>> kept;
  for (Index v = 0; v < base.num_vertices(); ++v)
    if (bc.is_boundary_vertex(v)) kept.insert({base.positions[v].x, base.positions[v].y, base.positions[v].z});
  for (const auto& p : boundary) EXPECT_TRUE(kept.count(p)) << "input boundary vertex lost";
  const MeshStats s = compute_base_stats(base);
  EXPECT_EQ(s.boundary_loops, 4);
  EXPECT_EQ(s.genus, 0);
}

TEST(Remesh, RejectsBadInput) {
  const TriMesh sphere = load("sphere");
  RemeshOptions opts;
  EXPECT_THROW(remesh_to_base(sphere, opts), InvalidArgument);  // target_faces 0
  opts.target_faces = 1000;
  opts.min_angle_bound_deg = 70;
  EXPECT_THROW(remesh_to_base(sphere, opts), InvalidArgument);
  opts.min_angle_bound_deg = 25;
  EXPECT_THROW(remesh_to_base(TriMesh{}, opts), TopologyError);
  // Two faces running along edge 0-1 in the same direction: not orientable as given.
  TriMesh bad;
  bad.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, -1, 0}};
  bad.faces = {{0, 1, 2}, {0, 1, 3}};
  EXPECT_THROW(remesh_to_base(bad, opts), TopologyError);
}

TEST(Remesh, BaseTargetFaces) {
  EXPECT_EQ(base_target_faces(8000 * 64, 4), 8000);
  EXPECT_EQ(base_target_faces(8000, 1), 8000);
  EXPECT_EQ(base_target_faces(4 * 4 * 1001, 3), 1001);
  EXPECT_EQ(base_target_faces(100, 5), kMinBaseFaces);
  EXPECT_THROW(base_target_faces(1000, 0), InvalidArgument);
  EXPECT_THROW(base_target_faces(0, 3), InvalidArgument);
}

TEST(Remesh, FacesForScale) {
  // A unit square: area 1. A 64 px sample 1 unit wide: a texel is 1/64, a texel face has area
  // sqrt(3)/3 / 64^2, so 64^2 * sqrt(3) faces.
  TriMesh square;
  square.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  square.faces = {{0, 1, 2}, {0, 2, 3}};
  EXPECT_EQ(faces_for_scale(square, 1.0, 64), std::llround(4096 * std::sqrt(3.0)));
  // Twice the scale: a quarter of the faces.
  EXPECT_EQ(faces_for_scale(square, 2.0, 64), std::llround(1024 * std::sqrt(3.0)));
  EXPECT_THROW(faces_for_scale(square, 0.0, 64), InvalidArgument);
  EXPECT_THROW(faces_for_scale(square, 1.0, 0), InvalidArgument);
  // The sphere (radius about 1): area about 4 pi.
  const TriMesh sphere = load("sphere");
  const double expected = compute_base_stats(sphere).total_area / (0.01 * 0.01 * std::sqrt(3.0) / 3.0);
  EXPECT_NEAR(static_cast<double>(faces_for_scale(sphere, 1.28, 128)), expected, 1.0);
}

TEST(MeshStats, SphereAndMechHoles) {
  const MeshStats s = compute_base_stats(load("sphere"));
  EXPECT_TRUE(s.manifold);
  EXPECT_EQ(s.vertices, 812);
  EXPECT_EQ(s.faces, 1620);
  EXPECT_EQ(s.components, 1);
  EXPECT_EQ(s.boundary_loops, 0);
  EXPECT_EQ(s.genus, 0);
  EXPECT_EQ(s.interior_vertices, 812);
  // A geodesic sphere: 12 vertices of valence 5, the rest 6.
  EXPECT_EQ(s.valence_histogram.at(5), 12);
  EXPECT_EQ(s.valence_histogram.at(6), 800);
  EXPECT_EQ(s.odd_valence, 12);
  EXPECT_GE(s.coloring_conflicts, 6);
  EXPECT_NEAR(s.min_angle_deg, 54.1, 0.1);  // data/SOURCES.md

  const MeshStats h = compute_base_stats(load("mech_holes"));
  EXPECT_EQ(h.boundary_loops, 4);
  EXPECT_EQ(h.genus, 0);
  EXPECT_EQ(h.vertices, 5246);
  EXPECT_EQ(h.interior_vertices, 5246 - 304);
  EXPECT_NEAR(h.min_angle_deg, 2.1, 0.1);  // data/SOURCES.md

  const MeshStats t = compute_base_stats(load("torus_knot"));
  EXPECT_EQ(t.genus, 1);
  const MeshStats e = compute_base_stats(load("elephant"));
  EXPECT_EQ(e.genus, 3);
}

TEST(MeshStats, NonManifoldStillGetsGeometry) {
  // Three triangles on one edge.
  TriMesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}};
  m.faces = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}};
  const MeshStats s = compute_base_stats(m);
  EXPECT_FALSE(s.manifold);
  EXPECT_EQ(s.faces, 3);
  EXPECT_EQ(s.vertices, 5);
  EXPECT_EQ(s.genus, -1);
  EXPECT_EQ(s.coloring_conflicts, -1);
  EXPECT_NEAR(s.min_angle_deg, 45.0, 1e-9);
  const nlohmann::json j = nlohmann::json::parse(mesh_stats_json(s));
  EXPECT_TRUE(j["genus"].is_null());
  EXPECT_TRUE(j["components"].is_null());
  EXPECT_FALSE(j["manifold"].get<bool>());
}

TEST(MeshStats, InfoJsonHasTheKeysTheCliPrints) {
  MeshStats in = compute_base_stats(load("torus_knot"));
  in.seconds = 0.25;
  MeshStats out = compute_base_stats(test::icosahedron());
  const nlohmann::json only = nlohmann::json::parse(info_json(in, nullptr));
  EXPECT_TRUE(only.contains("input"));
  EXPECT_FALSE(only.contains("remeshed"));
  const nlohmann::json j = nlohmann::json::parse(info_json(in, &out));
  for (const char* side : {"input", "remeshed"}) {
    for (const char* key : {"vertices", "faces", "components", "boundary_loops", "genus", "manifold",
                            "valence_histogram", "odd_valence", "coloring_conflicts", "min_angle_deg",
                            "edge_length_cv", "area_cv", "seconds"})
      EXPECT_TRUE(j[side].contains(key)) << side << "." << key;
  }
  EXPECT_EQ(j["input"]["faces"].get<int>(), 6400);
  EXPECT_EQ(j["input"]["genus"].get<int>(), 1);
  EXPECT_DOUBLE_EQ(j["input"]["seconds"].get<double>(), 0.25);
  EXPECT_EQ(j["remeshed"]["valence_histogram"]["5"].get<int>(), 12);  // the icosahedron
  EXPECT_EQ(j["remeshed"]["odd_valence"].get<int>(), 12);
  EXPECT_EQ(j["input"]["valence_histogram"].size(), in.valence_histogram.size());
  const std::string text = info_text(in, &out);
  EXPECT_NE(text.find("input:"), std::string::npos);
  EXPECT_NE(text.find("remeshed:"), std::string::npos);
  EXPECT_NE(text.find("genus 1"), std::string::npos);
}

// ---- the simplified working copy of a huge input (decimate.h, RemeshOptions::max_working_faces)

namespace {

std::set<std::tuple<double, double, double>> boundary_points(const TriMesh& m) {
  const Connectivity c(m);
  std::set<std::tuple<double, double, double>> out;
  for (Index v = 0; v < m.num_vertices(); ++v)
    if (c.vertex_halfedge(v) != kNone && c.is_boundary_vertex(v))
      out.insert({m.positions[v].x, m.positions[v].y, m.positions[v].z});
  return out;
}

// Distance from p to the nearest boundary edge of m.
double distance_to_boundary(const TriMesh& m, const Connectivity& c, const Vec3& p) {
  double best = std::numeric_limits<double>::infinity();
  for (Index h = 0; h < c.num_halfedges(); ++h) {
    if (c.opposite(h) != kNone) continue;
    const Vec3 a = m.positions[c.source(h)], ab = m.positions[c.target(h)] - a;
    const double t = std::clamp(dot(p - a, ab) / std::max(dot(ab, ab), 1e-300), 0.0, 1.0);
    best = std::min(best, distance(p, a + t * ab));
  }
  return best;
}

}  // namespace

TEST(Decimate, KeepsTopologyRimsAndIsDeterministic) {
  const TriMesh input = load("mech_holes");
  const Topology before = topology(input, Connectivity(input));
  const DecimateOptions opts{.target_faces = 3000};
  const TriMesh d = decimate(input, opts);
  EXPECT_LE(d.num_faces(), 3150);
  EXPECT_GE(d.num_faces(), 2400);
  const Topology after = topology(d, Connectivity(d));
  EXPECT_EQ(after.genus, before.genus);
  EXPECT_EQ(after.components, before.components);
  EXPECT_EQ(after.boundary_loops, before.boundary_loops);
  // Boundary edges never collapse and their vertices never move: the rims are the input's, exactly.
  EXPECT_EQ(boundary_points(d), boundary_points(input));
  // The surface stays close (shortest edges first, each to its midpoint): 0.89 % of the
  // diagonal at most at this 3.4x reduction of a coarsely tessellated CAD part.
  EXPECT_LT(measure_fidelity(input, d, {.samples = 20000}).max_pct, 1.5);
  const TriMesh again = decimate(input, opts);
  EXPECT_EQ(again.positions, d.positions);
  EXPECT_EQ(again.faces, d.faces);
  EXPECT_THROW(decimate(input, {.target_faces = 0}), InvalidArgument);
}

TEST(Decimate, KeepsACubesEdgesAndCorners) {
  const TriMesh cube = test::grid_cube(12);
  const TriMesh d = decimate(cube, {.target_faces = cube.num_faces() / 4});
  EXPECT_LT(d.num_faces(), cube.num_faces() / 3);
  EXPECT_NEAR(sharp_edge_length(d), 12.0, 1e-9);
  for (int corner = 0; corner < 8; ++corner) {
    const Vec3 p(corner & 1, (corner >> 1) & 1, (corner >> 2) & 1);
    double nearest = 1e9;
    for (const Vec3& q : d.positions) nearest = std::min(nearest, distance(p, q));
    EXPECT_EQ(nearest, 0.0) << "corner " << corner;
  }
}

TEST(Remesh, HugeInputIsRemeshedFromASimplifiedCopy) {
  // mech_holes (10,192 faces) at a 120-face base with max_working_faces 1: the working copy has
  // 64 x 120 = 7,680 faces. The base keeps the topology and the rims, and fits as well as one
  // remeshed from the input itself.
  const TriMesh input = load("mech_holes");
  RemeshOptions opts;
  opts.target_faces = 120;
  RemeshReport direct_report, report;
  const TriMesh direct = remesh_to_base(input, opts, &direct_report);
  EXPECT_EQ(direct_report.working_faces, 0);
  opts.max_working_faces = 1;
  const TriMesh base = remesh_to_base(input, opts, &report);
  EXPECT_GT(report.working_faces, 6000);
  EXPECT_LE(report.working_faces, 7680 * 21 / 20);
  const MeshStats s = compute_base_stats(base);
  EXPECT_EQ(s.genus, 0);
  EXPECT_EQ(s.boundary_loops, 4);
  EXPECT_NEAR(static_cast<double>(s.faces), 120.0, 12.0);
  const Connectivity ic(input), bc(base);
  Vec3 lo = input.positions[0], hi = lo;
  for (const Vec3& p : input.positions) {
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
  }
  const double diag = distance(lo, hi);
  for (Index v = 0; v < base.num_vertices(); ++v)
    if (bc.is_boundary_vertex(v)) EXPECT_LT(distance_to_boundary(input, ic, base.positions[v]), 1e-9 * diag);
  const Fidelity via_copy = measure_fidelity(input, base, {.samples = 20000});
  const Fidelity from_input = measure_fidelity(input, direct, {.samples = 20000});
  EXPECT_LT(via_copy.mean_pct, 1.25 * from_input.mean_pct + 0.01) << from_input.mean_pct;
  // keep_vertices (input numbering) survive the working copy, exactly.
  Index far = 0;
  for (Index v = 0; v < input.num_vertices(); ++v)
    if (input.positions[v].z > input.positions[far].z) far = v;
  opts.keep_vertices = {far};
  const TriMesh pinned = remesh_to_base(input, opts);
  EXPECT_NE(std::find(pinned.positions.begin(), pinned.positions.end(), input.positions[far]), pinned.positions.end());
  opts.keep_vertices = {input.num_vertices()};
  EXPECT_THROW(remesh_to_base(input, opts), InvalidArgument);
  opts.keep_vertices.clear();
  opts.max_working_faces = -1;
  EXPECT_THROW(remesh_to_base(input, opts), InvalidArgument);
}

namespace {

// Each face's connected component (faces sharing a vertex), numbered from 0.
std::vector<int> face_components(const TriMesh& m, int* count) {
  std::vector<Index> parent(static_cast<std::size_t>(m.num_vertices()));
  for (Index v = 0; v < m.num_vertices(); ++v) parent[static_cast<std::size_t>(v)] = v;
  auto root = [&](Index v) {
    while (parent[static_cast<std::size_t>(v)] != v) v = parent[static_cast<std::size_t>(v)] = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(v)])];
    return v;
  };
  for (const auto& t : m.faces) {
    parent[static_cast<std::size_t>(root(t[1]))] = root(t[0]);
    parent[static_cast<std::size_t>(root(t[2]))] = root(t[0]);
  }
  std::map<Index, int> id;
  std::vector<int> out;
  for (const auto& t : m.faces) out.push_back(id.emplace(root(t[0]), static_cast<int>(id.size())).first->second);
  *count = static_cast<int>(id.size());
  return out;
}

// The faces of `m` whose component is c (vertices renumbered).
TriMesh component_mesh(const TriMesh& m, const std::vector<int>& comp, int c) {
  TriMesh out;
  std::map<Index, Index> map;
  for (Index f = 0; f < m.num_faces(); ++f) {
    if (comp[static_cast<std::size_t>(f)] != c) continue;
    std::array<Index, 3> t;
    for (int i = 0; i < 3; ++i) {
      const auto [it, added] = map.emplace(m.faces[f][i], out.num_vertices());
      if (added) out.positions.push_back(m.positions[m.faces[f][i]]);
      t[i] = it->second;
    }
    out.faces.push_back(t);
  }
  return out;
}

}  // namespace

// An input of several components is remeshed part by part: every base vertex lies on the part
// of the input its component stands for. teapot_unclean's lid sits half a unit inside the
// body's lip (both rims at y = 4.125, running opposite ways): CGAL's relaxation pulled the
// lip's crease ring and the body's rim inward, the projection and the border snap put them onto
// the lid, and base faces of the body lay on the lid, turned against it (22 body vertices
// 0.8-1.3 units off the body; 2,300 flipped finest faces once the rim was on the right loop).
TEST(Remesh, EachComponentStaysOnItsOwnPart) {
  const TriMesh input = load("teapot_unclean");
  RemeshOptions ro;
  ro.target_faces = 760;  // (the base of 50,000 finest faces, K = 4)
  const TriMesh base = remesh_to_base(input, ro);
  int n_in = 0, n_base = 0;
  const std::vector<int> in_comp = face_components(input, &n_in), base_comp = face_components(base, &n_base);
  ASSERT_EQ(n_in, 4);
  ASSERT_EQ(n_base, n_in);
  std::vector<SurfaceReference> parts;
  for (int c = 0; c < n_in; ++c) parts.emplace_back(component_mesh(input, in_comp, c));
  Vec3 lo, hi;
  bounding_box(input, lo, hi);
  const double diagonal = distance(lo, hi);
  for (int c = 0; c < n_base; ++c) {
    const TriMesh part = component_mesh(base, base_comp, c);
    // Its input part: the one nearest to all of its vertices.
    double best = std::numeric_limits<double>::infinity();
    for (const SurfaceReference& ref : parts) {
      double worst = 0;
      for (const Vec3& p : part.positions) worst = std::max(worst, distance(ref.closest_point(p), p));
      best = std::min(best, worst);
    }
    EXPECT_LE(best, 1e-4 * diagonal) << "base component " << c << " (" << part.num_faces() << " faces)";
  }
}
