// Displaced subdivision (mesh/displace.h): every level of a surface hierarchy lies on the input
// surface (Lee, Moreton and Hoppe 2000), boundaries stay on the input's boundary curves, creases
// on its crease polylines; the fidelity measure; determinism; the pyramid on displaced levels.
// docs/remeshing.md has the figures on every shared mesh (tests/displace_stats.cpp).
#include <gtest/gtest.h>

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <string>
#include <tuple>

#include <nlohmann/json.hpp>

#include "surftex/core/error.h"
#include "surftex/eval/result.h"
#include "surftex/hierarchy/face_hierarchy.h"
#include "surftex/image/image.h"
#include "surftex/mesh/displace.h"
#include "surftex/mesh/io.h"
#include "surftex/mesh/remesh.h"
#include "surftex/mesh/repair.h"
#include "surftex/pyramid/pyramid.h"
#include "test_util.h"

using namespace surftex;

namespace {

constexpr double kPi = 3.14159265358979323846;

TriMesh load(const std::string& name) { return load_mesh(test::data_file("meshes/" + name + ".obj")); }

struct Built {
  TriMesh base;
  FaceHierarchy plain, displaced;
  std::vector<DisplaceReport> reports;
};

// The synth job's hierarchy at `finest` faces and K levels, with and without the displacement.
Built build(const TriMesh& input, const SurfaceReference& ref, std::int64_t finest, int K) {
  Built b;
  RemeshOptions ro;
  ro.target_faces = base_target_faces(finest, K);
  b.base = remesh_to_base(input, ro);
  b.plain = FaceHierarchy::from_base(b.base, K, SubdivisionRule::kButterfly);
  HierarchyOptions ho;
  ho.reference = &ref;
  ho.reports = &b.reports;
  b.displaced = FaceHierarchy::from_base(b.base, K, SubdivisionRule::kButterfly, ho);
  return b;
}

// An open hemisphere z >= 0 of radius r: `rings` rings of `segments` vertices from the rim
// (z = 0) up, and a pole; faces counter-clockwise seen from outside.
TriMesh hemisphere(double r, int rings, int segments) {
  TriMesh m;
  for (int i = 0; i < rings; ++i) {
    const double theta = 0.5 * kPi * i / rings;  // elevation
    for (int j = 0; j < segments; ++j) {
      const double phi = 2 * kPi * j / segments;
      m.positions.push_back({r * std::cos(theta) * std::cos(phi), r * std::cos(theta) * std::sin(phi), r * std::sin(theta)});
    }
  }
  m.positions.push_back({0, 0, r});
  const Index pole = m.num_vertices() - 1;
  auto id = [&](int i, int j) { return static_cast<Index>(i * segments + (j % segments)); };
  for (int i = 0; i + 1 < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      m.faces.push_back({id(i, j), id(i, j + 1), id(i + 1, j + 1)});
      m.faces.push_back({id(i, j), id(i + 1, j + 1), id(i + 1, j)});
    }
  for (int j = 0; j < segments; ++j) m.faces.push_back({id(rings - 1, j), id(rings - 1, j + 1), pole});
  return m;
}


double point_segment_distance(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 d = b - a;
  const double len2 = dot(d, d);
  const double t = len2 > 0 ? std::clamp(dot(p - a, d) / len2, 0.0, 1.0) : 0.0;
  return distance(p, a + t * d);
}

// Largest distance of a boundary vertex of `m` to the boundary polyline of `input` (brute force).
double boundary_off_input_boundary(const TriMesh& m, const TriMesh& input) {
  const Connectivity ci(input), cm(m);
  std::vector<std::pair<Vec3, Vec3>> segs;
  for (Index h = 0; h < ci.num_halfedges(); ++h)
    if (ci.is_boundary(h)) segs.push_back({input.positions[ci.source(h)], input.positions[ci.target(h)]});
  double worst = 0;
  for (Index h = 0; h < cm.num_halfedges(); ++h) {
    if (!cm.is_boundary(h)) continue;
    const Vec3 p = m.positions[cm.source(h)];
    double best = std::numeric_limits<double>::infinity();
    for (const auto& [a, b] : segs) best = std::min(best, point_segment_distance(p, a, b));
    worst = std::max(worst, best);
  }
  return worst;
}

double value_range(const FaceSignal& s) {
  float lo = 1e30f, hi = -1e30f;
  for (const RGB& v : s)
    for (float x : v) lo = std::min(lo, x), hi = std::max(hi, x);
  return hi - lo;
}

}  // namespace

// The ears of the bunny are thin and their tips stick out of a coarse base: without the
// displacement the finest level cuts them off (sampled max distance ~6.9 % of the diagonal at
// 50k faces, K = 4); with it every level is on the input, and what is left is the tips between
// samples of a 736-face base (~2.3 %).
TEST(Displace, BunnyEarsFollowTheInput) {
  const TriMesh input = load("bunny");
  const SurfaceReference ref(input);
  const Built b = build(input, ref, 50000, 4);
  const Fidelity plain = measure_fidelity(ref, b.plain.finest().mesh);
  const Fidelity disp = measure_fidelity(ref, b.displaced.finest().mesh);
  SCOPED_TRACE("plain mean " + std::to_string(plain.mean_pct) + " max " + std::to_string(plain.max_pct) +
               ", displaced mean " + std::to_string(disp.mean_pct) + " max " + std::to_string(disp.max_pct));
  EXPECT_LE(disp.mean_pct, 0.05);
  EXPECT_LE(disp.max_pct, 2.5);
  EXPECT_LT(disp.max_pct, 0.5 * plain.max_pct);
  EXPECT_LT(disp.mean_pct, 0.2 * plain.mean_pct);
  // Every new vertex of every level found the input along its normal or nearby.
  ASSERT_EQ(b.reports.size(), 3u);
  for (const DisplaceReport& r : b.reports) EXPECT_LE(r.kept, r.ray_hits / 100);
  // Thin parts do not fold: next to no face points against the input.
  const Index flipped = ref.flipped_faces(b.displaced.finest().mesh);
  EXPECT_LE(flipped, b.displaced.finest().num_faces() / 1000);
  EXPECT_LT(flipped, ref.flipped_faces(b.plain.finest().mesh));
}

// An open hemisphere's rim: boundary vertices of every level on the input's rim polyline, and
// the rim within 0.3 % of the diagonal of the true circle (no pulling in, no bulge below it).
TEST(Displace, OpenHemisphereKeepsItsRim) {
  const double r = 5;
  const TriMesh input = hemisphere(r, 24, 128);
  const SurfaceReference ref(input);
  const Built b = build(input, ref, 20000, 4);
  const double diag = ref.diagonal();
  for (int k = 0; k < b.displaced.num_levels(); ++k) {
    const TriMesh& m = b.displaced.level(k).mesh;
    EXPECT_LE(boundary_off_input_boundary(m, input), 1e-9 * diag) << "level " << k;
    const Connectivity c(m);
    double rim = 0;
    for (Index h = 0; h < c.num_halfedges(); ++h) {
      if (!c.is_boundary(h)) continue;
      const Vec3 p = m.positions[c.source(h)];
      rim = std::max(rim, std::hypot(std::hypot(p.x, p.y) - r, p.z));
      // The midpoint of a rim edge: the rim between samples.
      const Vec3 q = 0.5 * (p + m.positions[c.target(h)]);
      rim = std::max(rim, std::hypot(std::hypot(q.x, q.y) - r, q.z));
    }
    EXPECT_LE(100 * rim / diag, 0.3) << "level " << k;
  }
  const Fidelity disp = measure_fidelity(ref, b.displaced.finest().mesh);
  const Fidelity plain = measure_fidelity(ref, b.plain.finest().mesh);
  EXPECT_LE(disp.max_pct, 0.3);
  EXPECT_LT(disp.max_pct, plain.max_pct);
  EXPECT_EQ(ref.flipped_faces(b.displaced.finest().mesh), 0);
}

// A scan with small holes (issue 19, item 4): the bunny with two 3-vertex holes (one face
// removed each), a 4-vertex hole (two faces) and the hole left by a vertex's fan. Loops shorter
// than a few base edges keep some of their vertices in the base (remesh.h); without that, CGAL
// slid a 3-vertex hole's vertices together (base 0.0-0.2 degrees, finest 0.0-1.8 at 50k faces).
// Every level keeps four holes, their rims on the input's, and no sliver.
TEST(Displace, ScanWithTinyHolesHasNoSlivers) {
  TriMesh input = load("bunny");
  const Connectivity c0(input);
  std::vector<char> drop(static_cast<std::size_t>(input.num_faces()), 0);
  drop[100] = drop[2000] = 1;
  drop[500] = 1;
  drop[static_cast<std::size_t>(c0.across(3 * 500))] = 1;
  const Index v = input.faces[3000][0];
  for (Index f = 0; f < input.num_faces(); ++f)
    for (Index w : input.faces[static_cast<std::size_t>(f)]) drop[static_cast<std::size_t>(f)] |= (w == v);
  std::vector<std::array<Index, 3>> kept;
  for (Index f = 0; f < input.num_faces(); ++f)
    if (!drop[static_cast<std::size_t>(f)]) kept.push_back(input.faces[static_cast<std::size_t>(f)]);
  input.faces = kept;
  remove_unreferenced_vertices(input);
  ASSERT_EQ(Connectivity(input).num_boundary_loops(), 4);
  const SurfaceReference ref(input);
  for (const auto& [finest, K] : {std::pair<std::int64_t, int>{20000, 3}, {50000, 4}, {100000, 4}}) {
    const Built b = build(input, ref, finest, K);
    EXPECT_GE(compute_mesh_stats(b.base).min_angle_deg, 10.0) << finest;
    const TriMesh& m = b.displaced.finest().mesh;
    EXPECT_EQ(Connectivity(m).num_boundary_loops(), 4) << finest;
    EXPECT_LE(boundary_off_input_boundary(m, input), 1e-9 * ref.diagonal()) << finest;
    const SurfaceFit fit = measure_surface_fit(ref, m, FidelityOptions{20000, 1});
    EXPECT_GE(fit.min_angle_deg, 5.0) << finest;
    EXPECT_LE(fit.flipped_faces, fit.faces / 100) << finest;
  }
}

// mech_holes' four hole rims: every boundary vertex of every level on the input's rims.
TEST(Displace, MechHolesRimsStayOnTheInputRims) {
  const TriMesh input = load("mech_holes");
  const SurfaceReference ref(input);
  const Built b = build(input, ref, 20000, 3);
  for (int k = 0; k < b.displaced.num_levels(); ++k)
    EXPECT_LE(boundary_off_input_boundary(b.displaced.level(k).mesh, input), 1e-9 * ref.diagonal()) << "level " << k;
  // Without the displacement the four-point rule leaves the rims (their polylines are curved).
  EXPECT_GT(boundary_off_input_boundary(b.plain.finest().mesh, input), 1e-4 * ref.diagonal());
  std::int64_t boundary = 0;
  for (const DisplaceReport& r : b.reports) boundary += r.boundary;
  EXPECT_GT(boundary, 0);
}

// Vertices the fold guard leaves at their domain point (off the input by up to a coarse edge)
// are put back on the input by the relaxation (SNAP), wherever that folds no face: on
// mech_holes (the remesher's base, 20,000 finest faces, K = 3) the finest level's vertices off
// the input by more than 0.2 % of the diagonal go from 33 (snap_kept off) to 10, and the
// result -> input max, which those vertices set, from 3.04 to 2.52 %.
TEST(Displace, KeptVerticesGoBackOntoTheInput) {
  const TriMesh input = load("mech_holes");
  auto off_input = [](const SurfaceReference& ref, const TriMesh& m, Index from) {
    Index n = 0;
    for (Index v = from; v < m.num_vertices(); ++v) n += distance(ref.closest_point(m.positions[v]), m.positions[v]) > 0.002 * ref.diagonal();
    return n;
  };
  SurfaceReferenceOptions so;
  so.snap_kept = false;
  const SurfaceReference ref0(input, so), ref(input);
  const Built b0 = build(input, ref0, 20000, 3), b = build(input, ref, 20000, 3);
  Index kept = 0;
  for (const DisplaceReport& r : b.reports) kept += r.kept;
  const Index nvb = b.base.num_vertices();
  const Index off0 = off_input(ref0, b0.displaced.finest().mesh, nvb), off = off_input(ref, b.displaced.finest().mesh, nvb);
  const Fidelity f0 = measure_fidelity(ref0, b0.displaced.finest().mesh, FidelityOptions{50000, 1});
  const Fidelity f = measure_fidelity(ref, b.displaced.finest().mesh, FidelityOptions{50000, 1});
  SCOPED_TRACE("kept " + std::to_string(kept) + ", off the input " + std::to_string(off0) + " -> " + std::to_string(off) +
               ", result -> input max " + std::to_string(f0.result_to_input_max_pct) + " -> " +
               std::to_string(f.result_to_input_max_pct) + " %");
  EXPECT_GT(kept, 0);  // (the case has vertices the guard kept)
  EXPECT_LE(off, 15);
  EXPECT_LE(off, off0 / 2);
  EXPECT_LT(f.result_to_input_max_pct, f0.result_to_input_max_pct);
  EXPECT_LE(f.result_to_input_max_pct, 2.8);
}

// A box's creases: the base keeps the twelve edges as crease chains, and the displacement puts
// the new vertices on a crease edge onto the input's crease polylines, so every level is the
// cube itself (butterfly alone rounds the edges off).
TEST(Displace, CubeCreasesStaySharp) {
  const TriMesh cube = test::grid_cube(12);
  const SurfaceReference ref(cube);
  EXPECT_EQ(ref.crease_edges(), 12 * 12);
  const Built b = build(cube, ref, 1200 * 16, 3);
  const Connectivity bc(b.base);
  Index creases = 0;
  for (char c : ref.crease_halfedges(b.base, bc)) creases += c;
  EXPECT_GT(creases, 0);
  auto off_cube = [](const TriMesh& m) {
    double worst = 0;
    for (const Vec3& p : m.positions) {
      const double inf = std::max({std::abs(p.x - 0.5), std::abs(p.y - 0.5), std::abs(p.z - 0.5)});
      worst = std::max(worst, std::abs(inf - 0.5));
    }
    return worst;
  };
  EXPECT_LE(off_cube(b.displaced.finest().mesh), 1e-9);
  EXPECT_GT(off_cube(b.plain.finest().mesh), 1e-3);
  std::int64_t crease_vertices = 0;
  for (const DisplaceReport& r : b.reports) crease_vertices += r.crease;
  EXPECT_GT(crease_vertices, 0);
  EXPECT_EQ(ref.flipped_faces(b.displaced.finest().mesh), 0);
}

// Flipped faces stay under 1 % on every closed shared mesh (the target), and the
// displacement never makes more than the plain hierarchy has.
TEST(Displace, FewFlippedFacesOnSharedMeshes) {
  for (const char* name : {"elephant", "torus_knot", "sphere"}) {
    const TriMesh input = load(name);
    const SurfaceReference ref(input);
    const Built b = build(input, ref, 20000, 3);
    const Index flipped = ref.flipped_faces(b.displaced.finest().mesh);
    EXPECT_LE(flipped, b.displaced.finest().num_faces() / 100) << name;
    EXPECT_LE(flipped, ref.flipped_faces(b.plain.finest().mesh)) << name;
    const Fidelity f = measure_fidelity(ref, b.displaced.finest().mesh);
    EXPECT_LE(f.mean_pct, 0.1) << name;
  }
}

// Same bytes on 1 and 2 threads: the displaced positions, and the fidelity figures.
// No slivers: the tangential relaxation of each level's new vertices on the input keeps the
// finest level's smallest angle at 5 degrees or more on every shared mesh (without it, 0.0 on
// mech_holes and teapot_unclean: interior vertices displaced onto a rim line or next to another
// vertex), and every vertex that was on the input stays there.
TEST(Displace, NoSliversOnSharedMeshes) {
  for (const char* name : {"bunny", "elephant", "torus_knot", "mech_holes", "sphere", "teapot_unclean"}) {
    const TriMesh input = load(name);
    const SurfaceReference ref(input);
    const Built b = build(input, ref, 20000, 3);
    const SurfaceFit fit = measure_surface_fit(ref, b.displaced.finest().mesh, FidelityOptions{20000, 1});
    EXPECT_GE(fit.min_angle_deg, 5.0) << name;
    Index relaxed = 0;
    for (const DisplaceReport& r : b.reports) relaxed += r.relaxed;
    EXPECT_GT(relaxed, 0) << name;
    EXPECT_LE(fit.flipped_faces, fit.faces / 100) << name;
  }
  // Without the relaxation mech_holes has a degenerate face.
  const TriMesh input = load("mech_holes");
  SurfaceReferenceOptions so;
  so.relax_rounds = 0;
  const SurfaceReference ref(input, so);
  const Built b = build(input, ref, 20000, 3);
  EXPECT_LT(measure_surface_fit(ref, b.displaced.finest().mesh, FidelityOptions{1000, 1}).min_angle_deg, 5.0);
}

// teapot_unclean's lid sits half a unit inside the body's lip; both rims lie at y = 4.125 and
// run opposite ways. The body's base rim used to end up on the lid's rim curve, and each
// level then sent the rim's new vertices halfway round the lid's loop, the wrong way (moves of
// 31 % of the diagonal across the opening; max 3.6 %, mean 0.29 % at 20k faces, K = 3). Every
// level stays on the input now: no new vertex moves more than a few base edges, and the
// issue's targets hold.
TEST(Displace, TeapotLidAndBodyKeepTheirOwnRims) {
  const TriMesh input = load("teapot_unclean");
  const SurfaceReference ref(input);
  const Built b = build(input, ref, 20000, 3);
  for (const DisplaceReport& r : b.reports) EXPECT_LT(r.max_move, 0.05 * ref.diagonal());
  const SurfaceFit fit = measure_surface_fit(ref, b.displaced.finest().mesh, FidelityOptions{50000, 1});
  EXPECT_LE(fit.fidelity.mean_pct, 0.1);
  EXPECT_LE(fit.fidelity.max_pct, 1.0);
  EXPECT_LE(fit.flipped_faces, fit.faces / 100);
}

TEST(Displace, SameBytesOnOneAndTwoThreads) {
  const TriMesh input = load("elephant");
  const SurfaceReference ref(input);
  RemeshOptions ro;
  ro.target_faces = 500;
  const TriMesh base = remesh_to_base(input, ro);
  HierarchyOptions ho;
  ho.reference = &ref;
  const int before = omp_get_max_threads();
  std::vector<Vec3> pos[2];
  Fidelity fid[2];
  for (int t : {1, 2}) {
    omp_set_num_threads(t);
    const FaceHierarchy H = FaceHierarchy::from_base(base, 3, SubdivisionRule::kButterfly, ho);
    pos[t - 1] = H.finest().mesh.positions;
    fid[t - 1] = measure_fidelity(ref, H.finest().mesh);
  }
  omp_set_num_threads(before);
  ASSERT_EQ(pos[0].size(), pos[1].size());
  EXPECT_EQ(std::memcmp(pos[0].data(), pos[1].data(), pos[0].size() * sizeof(Vec3)), 0);
  EXPECT_EQ(std::memcmp(&fid[0], &fid[1], sizeof(Fidelity)), 0);
}

// The pyramid's exact reconstruction holds on displaced levels, whose centroids, areas and sigma
// are those of the displaced positions; from_levels rebuilds the same hierarchy from its meshes.
TEST(Displace, PyramidIsExactOnDisplacedLevels) {
  const TriMesh input = load("mech_holes");
  const SurfaceReference ref(input);
  const Built b = build(input, ref, 8000, 3);
  const FaceHierarchy& H = b.displaced;
  for (int k = 0; k < H.num_levels(); ++k) {
    const HierarchyLevel& L = H.level(k);
    for (Index f = 0; f < L.num_faces(); f += 97) {
      EXPECT_EQ(L.centroid[f], face_centroid(L.mesh, f));
      EXPECT_EQ(L.area[f], face_area(L.mesh, f));
    }
  }
  // The displaced level differs from the plain one (or the test shows nothing).
  EXPECT_NE(H.finest().mesh.positions, b.plain.finest().mesh.positions);
  const Image img = load_image(test::data_file("textures/granite.png"));
  FaceSignal s(H.finest().num_faces());
  for (Index f = 0; f < H.finest().num_faces(); ++f) {
    const Vec3& c = H.finest().centroid[f];
    const int x = std::clamp(static_cast<int>((c.x + 1) * 0.5 * (img.width - 1)), 0, img.width - 1);
    const int y = std::clamp(static_cast<int>((c.y + 1) * 0.5 * (img.height - 1)), 0, img.height - 1);
    s[f] = img.at(x, y);
  }
  const PyramidOps ops(H);
  const LaplacianPyramid P = laplacian_analysis(ops, s);
  const FaceSignal back = laplacian_synthesis(ops, P.G[0], P.L);
  double worst = 0;
  for (std::size_t i = 0; i < s.size(); ++i)
    for (int c = 0; c < 3; ++c) worst = std::max(worst, static_cast<double>(std::abs(back[i][c] - s[i][c])));
  EXPECT_LE(worst, 1e-5 * value_range(s));

  std::vector<TriMesh> levels;
  for (int k = 0; k < H.num_levels(); ++k) levels.push_back(H.level(k).mesh);
  const FaceHierarchy R = FaceHierarchy::from_levels(levels);
  ASSERT_EQ(R.num_levels(), H.num_levels());
  for (int k = 0; k < H.num_levels(); ++k) {
    EXPECT_EQ(R.level(k).centroid, H.level(k).centroid);
    EXPECT_EQ(R.level(k).colour, H.level(k).colour);
    EXPECT_EQ(R.level(k).sigma, H.level(k).sigma);
  }
  // A displaced result file is still read as K levels (eval).
  const ResultTexture res = result_from_mesh(H.finest().mesh, FaceSignal(H.finest().num_faces(), RGB{0.5f, 0.5f, 0.5f}), 3);
  EXPECT_TRUE(res.multilevel) << res.note;
  // A level that does not follow the numbering is refused.
  levels[1].faces[0] = levels[1].faces[1];
  EXPECT_THROW(FaceHierarchy::from_levels(levels), InvalidArgument);
}

// The fidelity measure: zero for the same surface, the offset for a scaled copy, symmetric.
TEST(Fidelity, KnownDistances) {
  const TriMesh sphere = load("sphere");
  const Fidelity same = measure_fidelity(sphere, sphere);
  EXPECT_LE(same.max_pct, 1e-9);
  Vec3 lo = sphere.positions[0], hi = lo, centre;
  for (const Vec3& p : sphere.positions) {
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
  }
  centre = 0.5 * (lo + hi);
  const double radius = 0.5 * (hi.x - lo.x), diag = distance(lo, hi);
  TriMesh big = sphere;
  for (Vec3& p : big.positions) p = centre + 1.02 * (p - centre);
  const Fidelity f = measure_fidelity(sphere, big);
  // Points of the scaled copy are 0.02 x their distance to the centre off (0.02 r at most;
  // a little less inside the faces); the other way the same to first order.
  EXPECT_NEAR(f.max_pct, 100 * 0.02 * radius / diag, 0.1 * 100 * 0.02 * radius / diag);
  EXPECT_GT(f.mean_pct, 0.8 * 100 * 0.02 * radius / diag);
  EXPECT_LE(f.mean_pct, f.max_pct);
  FidelityOptions few;
  few.samples = 0;
  EXPECT_THROW(measure_fidelity(sphere, big, few), InvalidArgument);
  EXPECT_THROW(measure_fidelity(sphere, TriMesh{}), InvalidArgument);
  EXPECT_THROW(SurfaceReference(TriMesh{}), InvalidArgument);
}

// surftex info --faces N --levels K --json reports the finest level's fidelity and angle.
TEST(Displace, InfoReportsTheFinestLevel) {
  const test::TempDir dir;
  const std::string out = dir.file("info.json");
  const std::string cmd = std::string(SURFTEX_CLI) + " info '" + test::data_file("meshes/bunny.obj") +
                          "' --faces 8000 --levels 3 --json >'" + out + "' 2>/dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const nlohmann::json j = nlohmann::json::parse(test::read_file(out));
  ASSERT_TRUE(j.contains("finest"));
  const auto& f = j["finest"];
  EXPECT_EQ(f["faces"].get<int>(), 16 * j["remeshed"]["faces"].get<int>());
  EXPECT_GT(f["min_angle_deg"].get<double>(), 0.0);
  EXPECT_GE(f["flipped_faces"].get<int>(), 0);
  EXPECT_GT(f["fidelity"]["mean_pct"].get<double>(), 0.0);
  EXPECT_LT(f["fidelity"]["mean_pct"].get<double>(), 0.1);
  EXPECT_GE(f["fidelity"]["max_pct"].get<double>(), f["fidelity"]["mean_pct"].get<double>());
}
