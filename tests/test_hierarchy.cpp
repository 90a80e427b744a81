// Face hierarchies, butterfly subdivision, two-colouring and ordered neighbourhoods.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <set>

#include "surftex/hierarchy/face_hierarchy.h"
#include "surftex/hierarchy/neighbourhood.h"
#include "surftex/mesh/io.h"
#include "surftex/mesh/subdivide.h"
#include "test_util.h"

using namespace surftex;
using surftex::test::icosahedron;
using surftex::test::octahedron;

namespace {

void expect_subdivision_invariants(const FaceHierarchy& h, bool closed) {
  for (int k = 1; k < h.num_levels(); ++k) {
    const HierarchyLevel& P = h.level(k - 1);
    const HierarchyLevel& L = h.level(k);
    ASSERT_EQ(L.num_faces(), 4 * P.num_faces()) << "level " << k;
    // Old vertices keep their indices and positions (interpolating scheme).
    for (Index v = 0; v < P.mesh.num_vertices(); ++v) ASSERT_EQ(L.mesh.positions[v], P.mesh.positions[v]);
    // Every new vertex: valence 6 inside, 4 on the boundary.
    for (Index v = P.mesh.num_vertices(); v < L.mesh.num_vertices(); ++v) {
      if (L.conn.is_boundary_vertex(v))
        ASSERT_EQ(L.conn.valence(v), 4) << "new boundary vertex " << v;
      else
        ASSERT_EQ(L.conn.valence(v), 6) << "new interior vertex " << v;
    }
    // Old vertices keep their valence (no edges added or removed at them).
    for (Index v = 0; v < P.mesh.num_vertices(); ++v) ASSERT_EQ(L.conn.valence(v), P.conn.valence(v));
    const Topology tp = topology(P.mesh, P.conn), tl = topology(L.mesh, L.conn);
    EXPECT_EQ(tl.euler, tp.euler);
    EXPECT_EQ(tl.boundary_loops, tp.boundary_loops);
    EXPECT_EQ(tl.components, tp.components);
    if (closed) EXPECT_EQ(tl.boundary_loops, 0);
  }
}

}  // namespace

TEST(Subdivision, OctahedronCountsAndInvariants) {
  const FaceHierarchy h = FaceHierarchy::from_base(octahedron(), 4, SubdivisionRule::kButterfly);
  EXPECT_EQ(h.finest().num_faces(), 8 * 64);
  expect_subdivision_invariants(h, true);
  EXPECT_EQ(topology(h.finest().mesh, h.finest().conn).euler, 2);
}

TEST(Subdivision, IcosahedronExactCounts) {
  const FaceHierarchy h = FaceHierarchy::from_base(icosahedron(), 3, SubdivisionRule::kButterfly);
  EXPECT_EQ(h.level(1).num_faces(), 80);
  EXPECT_EQ(h.level(2).num_faces(), 320);
  EXPECT_EQ(h.level(2).mesh.num_vertices(), 162);
  expect_subdivision_invariants(h, true);
}

TEST(Subdivision, ButterflyKeepsPlanarGridPlanar) {
  const FaceHierarchy grid = FaceHierarchy::planar_grid(3, 0, 0, 5, 4, 1);
  const FaceHierarchy h = FaceHierarchy::from_base(grid.level(0).mesh, 4, SubdivisionRule::kButterfly);
  expect_subdivision_invariants(h, false);
  for (const Vec3& p : h.finest().mesh.positions) ASSERT_EQ(p.z, 0.0);
}

TEST(Subdivision, ButterflyRegularStencilReproducesAPlane) {
  // An affine function of the positions is reproduced exactly by every rule (weights sum to 1).
  TriMesh m = FaceHierarchy::planar_grid(4, 0, 0, 6, 5, 1).level(0).mesh;
  for (Vec3& p : m.positions) p.z = 0.25 * p.x - 0.5 * p.y + 1.0;
  const FaceHierarchy h = FaceHierarchy::from_base(m, 3, SubdivisionRule::kButterfly);
  for (const Vec3& p : h.finest().mesh.positions) ASSERT_NEAR(p.z, 0.25 * p.x - 0.5 * p.y + 1.0, 1e-12);
}

TEST(Subdivision, RealMeshKeepsTopology) {
  const TriMesh base = load_mesh(test::data_file("meshes/sphere.obj"));
  const FaceHierarchy h = FaceHierarchy::from_base(base, 3, SubdivisionRule::kButterfly);
  expect_subdivision_invariants(h, true);
  const TriMesh holes = load_mesh(test::data_file("meshes/mech_holes.obj"));
  const FaceHierarchy hh = FaceHierarchy::from_base(holes, 2, SubdivisionRule::kButterfly);
  expect_subdivision_invariants(hh, false);
  EXPECT_EQ(topology(hh.finest().mesh, hh.finest().conn).boundary_loops, 4);
}

TEST(Subdivision, ChildNumberingIsTheContract) {
  const TriMesh base = octahedron();
  const Connectivity c(base);
  const TriMesh fine = subdivide(base, c, SubdivisionRule::kMidpoint);
  for (Index f = 0; f < base.num_faces(); ++f) {
    for (int i = 0; i < 3; ++i) {
      // Corner child i starts at the parent's vertex i.
      EXPECT_EQ(fine.faces[child_corner(f, i)][0], base.faces[f][i]);
      EXPECT_EQ(parent_of(child_corner(f, i)), f);
      EXPECT_EQ(child_slot(child_corner(f, i)), 1 + i);
    }
    const Vec3 pc = face_centroid(base, f), cc = face_centroid(fine, child_centre(f));
    EXPECT_NEAR(distance(pc, cc), 0.0, 1e-12);  // midpoint centre child shares the centroid
  }
}

TEST(Colouring, ProperOnPlanarGridsAtEveryLevel) {
  for (int rows : {1, 2, 3, 5}) {
    const FaceHierarchy h = FaceHierarchy::planar_grid(rows, 0, 0, 7.0, 6.0, 4);
    for (int k = 0; k < h.num_levels(); ++k) EXPECT_EQ(h.level(k).colour_conflicts, 0) << rows << " rows, level " << k;
  }
}

TEST(Colouring, ProperOnSubdividedOctahedron) {
  const FaceHierarchy h = FaceHierarchy::from_base(octahedron(), 4, SubdivisionRule::kButterfly);
  for (int k = 0; k < h.num_levels(); ++k) {
    EXPECT_EQ(h.level(k).colour_conflicts, 0);
    EXPECT_EQ(count_colour_conflicts(h.level(k).conn, h.level(k).colour), 0);
  }
  // Centre children inherit, corners take the opposite colour.
  const HierarchyLevel& L0 = h.level(0);
  const HierarchyLevel& L1 = h.level(1);
  for (Index f = 0; f < L0.num_faces(); ++f) {
    EXPECT_EQ(L1.colour[child_centre(f)], L0.colour[f]);
    for (int i = 0; i < 3; ++i) EXPECT_NE(L1.colour[child_corner(f, i)], L0.colour[f]);
  }
}

TEST(Colouring, IcosahedronConflictsDoublePerLevel) {
  const FaceHierarchy h = FaceHierarchy::from_base(icosahedron(), 4, SubdivisionRule::kButterfly);
  const Index c0 = h.base_colour_conflicts();
  EXPECT_GT(c0, 0);  // odd valence 5 everywhere: not two-colourable
  EXPECT_LE(c0, 10);  // a cut of the dodecahedral dual leaves at least 6; greedy should be near
  for (int k = 1; k < h.num_levels(); ++k) EXPECT_EQ(h.level(k).colour_conflicts, 2 * h.level(k - 1).colour_conflicts);
}

namespace {

struct GridCase {
  const char* name;
  double angle;  // rotation of the whole grid
};

// Rotation by +120 degrees about the centroid of face f, in the plane.
Vec3 rot120(const Vec3& p, const Vec3& o) {
  const double c = std::cos(2 * std::numbers::pi / 3), s = std::sin(2 * std::numbers::pi / 3);
  const Vec3 d = p - o;
  return {o.x + c * d.x - s * d.y, o.y + s * d.x + c * d.y, 0};
}

void expect_stencil_symmetry(const HierarchyLevel& L, Index f, int size) {
  const Neighbourhoods N = build_neighbourhoods(L.conn, L.num_faces(), size);
  ASSERT_TRUE(N.complete(f));
  const Index* nb = N.of(f);
  std::set<Index> distinct(nb, nb + size);
  EXPECT_EQ(static_cast<int>(distinct.size()), size);
  EXPECT_EQ(distinct.count(f), 0u);
  const int p = size / 3;
  const Vec3 o = L.centroid[f];
  const double scale = L.sigma;
  for (int s = 0; s < 3; ++s)
    for (int q = 0; q < p; ++q) {
      const Vec3 a = L.centroid[nb[s * p + q]];
      const Vec3 b = L.centroid[nb[((s + 1) % 3) * p + q]];
      const Vec3 ra = rot120(a, o);
      EXPECT_NEAR(ra.x, b.x, 1e-9 * scale) << "sector " << s << " position " << q;
      EXPECT_NEAR(ra.y, b.y, 1e-9 * scale) << "sector " << s << " position " << q;
    }
  // a_1, b_1, c_1 are the faces across the face's own halfedges.
  for (int s = 0; s < 3; ++s) EXPECT_EQ(nb[s * p], L.conn.across(3 * f + s));
  // The 12-neighbourhood: the faces sharing a vertex with f.
  if (size == 12) {
    for (int t = 0; t < size; ++t) {
      const auto& a = L.mesh.faces[f];
      const auto& b = L.mesh.faces[nb[t]];
      bool shares = false;
      for (Index u : a)
        for (Index v : b) shares |= u == v;
      EXPECT_TRUE(shares);
    }
  }
}

}  // namespace

TEST(Neighbourhoods, RegularGridSizesAndRotation) {
  const FaceHierarchy h = FaceHierarchy::planar_grid(2, 0, 0, 16, 8, 4);
  const HierarchyLevel& L = h.finest();
  // Up and down triangles near the middle.
  std::vector<Index> picks;
  Vec3 mid;
  for (const Vec3& c : L.centroid) mid += c / L.num_faces();
  std::vector<Index> order(L.num_faces());
  for (Index f = 0; f < L.num_faces(); ++f) order[f] = f;
  std::sort(order.begin(), order.end(), [&](Index a, Index b) { return distance(L.centroid[a], mid) < distance(L.centroid[b], mid); });
  auto is_up = [&](Index f) { return L.mesh.positions[L.mesh.faces[f][0]].y == L.mesh.positions[L.mesh.faces[f][1]].y &&
                                     L.mesh.positions[L.mesh.faces[f][2]].y > L.mesh.positions[L.mesh.faces[f][0]].y; };
  bool up = false, down = false;
  for (Index f : order) {
    if (picks.size() >= 8) break;
    picks.push_back(f);
    (is_up(f) ? up : down) = true;
  }
  EXPECT_TRUE(up);
  EXPECT_TRUE(down);
  for (Index f : picks) {
    expect_stencil_symmetry(L, f, 12);
    expect_stencil_symmetry(L, f, 36);
    expect_stencil_symmetry(L, f, 72);
  }
  // The 72-face stencil (three rings) starts with the 36 (two rings) and the 36 with the 12:
  // the rings are listed in order, each sector's inner ring first.
  const Neighbourhoods N12 = build_neighbourhoods(L.conn, L.num_faces(), 12);
  const Neighbourhoods N36 = build_neighbourhoods(L.conn, L.num_faces(), 36);
  const Neighbourhoods N72 = build_neighbourhoods(L.conn, L.num_faces(), 72);
  for (Index f : picks)
    for (int s = 0; s < 3; ++s) {
      for (int q = 0; q < 4; ++q) EXPECT_EQ(N36.of(f)[s * 12 + q], N12.of(f)[s * 4 + q]);
      for (int q = 0; q < 12; ++q) EXPECT_EQ(N72.of(f)[s * 24 + q], N36.of(f)[s * 12 + q]);
    }
  EXPECT_THROW(stencil(48), std::invalid_argument);
}

TEST(Neighbourhoods, RotatedGridSymmetry) {
  // The 90-degree grid: the same lattice turned by 90 degrees about the origin.
  const FaceHierarchy h = FaceHierarchy::planar_grid(2, 0, 0, 16, 8, 3);
  TriMesh m = h.level(0).mesh;
  for (Vec3& p : m.positions) p = {-p.y, p.x, 0};
  const FaceHierarchy r = FaceHierarchy::from_base(m, 3, SubdivisionRule::kMidpoint);
  const HierarchyLevel& L = r.finest();
  Vec3 mid;
  for (const Vec3& c : L.centroid) mid += c / L.num_faces();
  Index best = 0;
  for (Index f = 0; f < L.num_faces(); ++f)
    if (distance(L.centroid[f], mid) < distance(L.centroid[best], mid)) best = f;
  for (Index f : {best, L.conn.across(3 * best), L.conn.across(3 * best + 1)}) {
    expect_stencil_symmetry(L, f, 12);
    expect_stencil_symmetry(L, f, 36);
  }
}

TEST(Neighbourhoods, BoundaryPositionsAreMissing) {
  const FaceHierarchy h = FaceHierarchy::planar_grid(3, 0, 0, 6, 6, 1);
  const HierarchyLevel& L = h.level(0);
  const Neighbourhoods N = build_neighbourhoods(L.conn, L.num_faces(), 36);
  Index incomplete = 0;
  for (Index f = 0; f < L.num_faces(); ++f) {
    bool boundary_vertex = false;
    for (Index v : L.mesh.faces[f]) boundary_vertex |= L.conn.is_boundary_vertex(v);
    if (boundary_vertex) EXPECT_FALSE(N.complete(f)) << f;
    incomplete += !N.complete(f);
  }
  EXPECT_EQ(incomplete, L.num_faces());  // 3 rows: no face has a full two-ring
}

TEST(Colouring, FewConflictsOnARealMesh) {
  // Conflicting edges form a T-join of the odd interior vertices, so there are at least
  // odd / 2 of them; the T-join colouring brings the scanned bunny (912 odd vertices) from
  // 655 conflicts (greedy breadth-first colouring) to 574.
  const TriMesh bunny = load_mesh(test::data_file("meshes/bunny.obj"));
  const Connectivity c(bunny);
  Index odd = 0;
  for (Index v = 0; v < bunny.num_vertices(); ++v) odd += !c.is_boundary_vertex(v) && c.valence(v) % 2 == 1;
  Index conflicts = 0;
  const std::vector<FaceColour> colour = two_colour(c, bunny.num_faces(), &conflicts);
  EXPECT_EQ(conflicts, count_colour_conflicts(c, colour));
  EXPECT_GE(conflicts, odd / 2);
  EXPECT_LE(conflicts, 0.68 * odd);
}
