// A base that keeps the input's tips (hierarchy/surface_fit.h): input vertices the displaced
// finest level misses become base vertices (RemeshOptions::keep_vertices), and the hierarchy
// is rebuilt. docs/remeshing.md ("A base that keeps the tips") has the figures.
#include <gtest/gtest.h>

#include <omp.h>

#include <algorithm>
#include <cstring>
#include <string>

#include "surftex/core/error.h"
#include "surftex/hierarchy/surface_fit.h"
#include "surftex/mesh/displace.h"
#include "surftex/mesh/io.h"
#include "surftex/mesh/mesh_stats.h"
#include "surftex/mesh/remesh.h"
#include "test_util.h"

using namespace surftex;

namespace {

TriMesh load(const std::string& name) { return load_mesh(test::data_file("meshes/" + name + ".obj")); }

bool is_vertex_of(const TriMesh& m, const Vec3& p) {
  return std::find(m.positions.begin(), m.positions.end(), p) != m.positions.end();
}

}  // namespace

// Kept vertices are base vertices, exactly where they were; a bad index is refused.
TEST(SurfaceFit, KeptVerticesStayInTheBase) {
  const TriMesh input = load("bunny");
  RemeshOptions ro{.target_faces = 600};
  ro.keep_vertices = {0, 100, 1000, input.num_vertices() - 1};
  const TriMesh base = remesh_to_base(input, ro);
  for (Index v : ro.keep_vertices) EXPECT_TRUE(is_vertex_of(base, input.positions[v])) << "input vertex " << v;
  const MeshStats s = compute_mesh_stats(base);
  EXPECT_GE(s.min_angle_deg, 20.0);
  ro.keep_vertices = {input.num_vertices()};
  EXPECT_THROW(remesh_to_base(input, ro), InvalidArgument);
}

// The bunny's ear tips at 50,000 finest faces, K = 4: the remesher's 736-face base cuts them off
// (2.0 % of the diagonal, input -> result, although every level is displaced onto the input);
// with the tips kept as base vertices the finest level is within 1 % (0.82 % measured), the ears do not fold,
// and the base is as regular as before.
TEST(SurfaceFit, BunnyEarTipsAreKept) {
  const TriMesh input = load("bunny");
  const SurfaceReference ref(input);
  RemeshOptions ro{.target_faces = base_target_faces(50000, 4)};
  const SurfaceFitOptions none{.tip_rounds = 0};
  const FaceHierarchy plain = fit_surface_hierarchy(ref, ro, none);
  SurfaceFitReport rep;
  const FaceHierarchy H = fit_surface_hierarchy(ref, ro, {}, &rep);
  const SurfaceFit before = measure_surface_fit(ref, plain.finest().mesh);
  const SurfaceFit after = measure_surface_fit(ref, H.finest().mesh);
  SCOPED_TRACE("max " + std::to_string(before.fidelity.max_pct) + " -> " + std::to_string(after.fidelity.max_pct) +
               ", " + std::to_string(rep.tips.size()) + " tips, " + std::to_string(rep.rounds) + " rounds");
  ASSERT_FALSE(rep.tips.empty());
  EXPECT_GT(before.fidelity.input_to_result_max_pct, 1.5);
  EXPECT_LE(after.fidelity.max_pct, 1.0);
  EXPECT_LE(after.fidelity.input_to_result_max_pct, 0.5 * before.fidelity.input_to_result_max_pct);
  EXPECT_LE(after.fidelity.mean_pct, before.fidelity.mean_pct);
  for (Index v : rep.tips) EXPECT_TRUE(is_vertex_of(H.level(0).mesh, input.positions[v])) << "tip " << v;
  // Thin parts do not fold, and no slivers.
  EXPECT_LE(after.flipped_faces, after.faces / 1000);
  EXPECT_GE(after.min_angle_deg, 5.0);
  // The base: face count within 5 % of the plain one, valences and colouring about as good.
  const MeshStats a = compute_mesh_stats(plain.level(0).mesh), b = compute_mesh_stats(H.level(0).mesh);
  EXPECT_NEAR(b.faces, a.faces, 0.05 * a.faces);
  EXPECT_GE(b.valence6_fraction, a.valence6_fraction - 0.05);
  EXPECT_GE(b.min_angle_deg, 20.0);
  EXPECT_LE(H.base_colour_conflicts(), plain.base_colour_conflicts() + plain.base_colour_conflicts() / 4 + 4);
}

// A surface the remesher's base already follows (the sphere: max 0.03 %) is left alone: one
// round, no tips, the same base.
TEST(SurfaceFit, SmoothSurfaceIsLeftAlone) {
  const TriMesh input = load("sphere");
  const SurfaceReference ref(input);
  RemeshOptions ro{.target_faces = 500};
  SurfaceFitReport rep;
  const FaceHierarchy H = fit_surface_hierarchy(ref, ro, {.levels = 3}, &rep);
  EXPECT_EQ(rep.rounds, 1);
  EXPECT_TRUE(rep.tips.empty());
  EXPECT_EQ(H.level(0).mesh.positions, remesh_to_base(input, ro).positions);
}

// The elephant's tusks and trunk (20,000 finest faces, K = 3): tips kept, the input -> result
// distance down, flipped faces not up.
TEST(SurfaceFit, ElephantTipsAndSameBytesOnOneAndTwoThreads) {
  const TriMesh input = load("elephant");
  const SurfaceReference ref(input);
  RemeshOptions ro{.target_faces = base_target_faces(20000, 3)};
  const SurfaceFitOptions none{.levels = 3, .tip_rounds = 0};
  const SurfaceFit before = measure_surface_fit(ref, fit_surface_hierarchy(ref, ro, none).finest().mesh);
  const int saved = omp_get_max_threads();
  TriMesh fine[2];
  SurfaceFitReport rep[2];
  for (int t : {1, 2}) {
    omp_set_num_threads(t);
    fine[t - 1] = fit_surface_hierarchy(ref, ro, {.levels = 3}, &rep[t - 1]).finest().mesh;
  }
  omp_set_num_threads(saved);
  ASSERT_EQ(fine[0].positions.size(), fine[1].positions.size());
  EXPECT_EQ(std::memcmp(fine[0].positions.data(), fine[1].positions.data(), fine[0].positions.size() * sizeof(Vec3)), 0);
  EXPECT_EQ(fine[0].faces, fine[1].faces);
  EXPECT_EQ(rep[0].tips, rep[1].tips);
  const SurfaceFit after = measure_surface_fit(ref, fine[1]);
  SCOPED_TRACE("max " + std::to_string(before.fidelity.max_pct) + " -> " + std::to_string(after.fidelity.max_pct));
  EXPECT_FALSE(rep[0].tips.empty());
  EXPECT_LT(after.fidelity.max_pct, before.fidelity.max_pct);
  EXPECT_LE(after.flipped_faces, std::max(before.flipped_faces, after.faces / 100));
  EXPECT_GE(after.min_angle_deg, std::min(5.0, before.min_angle_deg));
}

// mech_holes' funnel holes (50,000 finest faces, K = 4): the remesher's base spans their lips
// and the finest level stood off the input there (result -> input 2.29 % of the diagonal with
// the tips alone); with the vertices the fold guard kept off the input snapped back onto it and
// the tips kept half a base edge apart, it is within 1 % both ways (0.53 % measured), few
// faces flipped, no slivers.
TEST(SurfaceFit, MechHolesFollowsItsHoleLips) {
  const TriMesh input = load("mech_holes");
  const SurfaceReference ref(input);
  RemeshOptions ro{.target_faces = base_target_faces(50000, 4)};
  SurfaceFitReport rep;
  const SurfaceFit fit = measure_surface_fit(ref, fit_surface_hierarchy(ref, ro, {}, &rep).finest().mesh);
  SCOPED_TRACE("max " + std::to_string(fit.fidelity.max_pct) + " (result -> input " +
               std::to_string(fit.fidelity.result_to_input_max_pct) + "), " + std::to_string(rep.tips.size()) + " tips");
  EXPECT_LE(fit.fidelity.max_pct, 1.0);
  EXPECT_LE(fit.fidelity.mean_pct, 0.05);
  EXPECT_LE(fit.flipped_faces, fit.faces / 100);
  EXPECT_GE(fit.min_angle_deg, 5.0);
}

TEST(SurfaceFit, BadOptionsThrow) {
  const TriMesh input = load("sphere");
  const SurfaceReference ref(input);
  RemeshOptions ro{.target_faces = 200};
  SurfaceFitOptions o;
  o.tip_rounds = -1;
  EXPECT_THROW(fit_surface_hierarchy(ref, ro, o), InvalidArgument);
  o = {};
  o.tip_distance_pct = 0;
  EXPECT_THROW(fit_surface_hierarchy(ref, ro, o), InvalidArgument);
}
