#include "surftex/mesh/subdivide.h"

#include <cmath>
#include <numbers>

namespace surftex {

namespace {

// Third vertex of the face across halfedge g (g must not be a boundary).
Index apex_across(const Connectivity& c, Index g) { return c.target(he_next(c.opposite(g))); }

// Outgoing halfedges of interior vertex `source(h)`, counter-clockwise, starting with h.
// Returns false if the fan hits a boundary.
bool ring(const Connectivity& c, Index h, std::vector<Index>& out) {
  out.clear();
  Index g = h;
  do {
    out.push_back(g);
    const Index o = c.opposite(he_prev(g));
    if (o == kNone) return false;
    g = o;
  } while (g != h && out.size() < 1024);
  return g == h;
}

// Zorin et al. 1996, extraordinary-vertex rule, from vertex source(h) along h.
// Returns false (nothing added) if source(h) is on a boundary.
bool extraordinary(const TriMesh& m, const Connectivity& c, Index h, std::vector<Index>& scratch,
                   Vec3& out) {
  if (!ring(c, h, scratch)) return false;
  const int k = static_cast<int>(scratch.size());
  Vec3 p = m.positions[c.source(h)] * 0.75;
  for (int j = 0; j < k; ++j) {
    double s;
    if (k == 3) {
      s = j == 0 ? 5.0 / 12.0 : -1.0 / 12.0;
    } else if (k == 4) {
      s = j == 0 ? 3.0 / 8.0 : (j == 2 ? -1.0 / 8.0 : 0.0);
    } else {
      const double t = 2.0 * std::numbers::pi * j / k;
      s = (0.25 + std::cos(t) + 0.5 * std::cos(2.0 * t)) / k;
    }
    p += m.positions[c.target(scratch[j])] * s;
  }
  out = p;
  return true;
}

// Previous / next boundary vertex along the boundary through boundary halfedge h (a -> b):
// returns the vertex before a and the vertex after b.
Index boundary_before(const Connectivity& c, Index h) {
  // rotate counter-clockwise around a until the incoming boundary halfedge is found
  Index g = he_prev(h);  // enters a
  while (c.opposite(g) != kNone) g = he_prev(c.opposite(g));
  return c.source(g);
}
Index boundary_after(const Connectivity& c, Index h) {
  Index g = he_next(h);  // leaves b
  while (c.opposite(g) != kNone) g = he_next(c.opposite(g));
  return c.target(g);
}

Vec3 butterfly_point(const TriMesh& m, const Connectivity& c, Index h, std::vector<Index>& scratch) {
  const Index a = c.source(h), b = c.target(h);
  const Vec3& pa = m.positions[a];
  const Vec3& pb = m.positions[b];
  const Index o = c.opposite(h);
  if (o == kNone) {
    // Boundary edge: the four-point rule along the boundary curve.
    const Index p0 = boundary_before(c, h), p3 = boundary_after(c, h);
    return (pa + pb) * (9.0 / 16.0) - (m.positions[p0] + m.positions[p3]) * (1.0 / 16.0);
  }
  const bool ba = c.is_boundary_vertex(a), bb = c.is_boundary_vertex(b);
  const int va = ba ? -1 : c.valence(a), vb = bb ? -1 : c.valence(b);
  // Both endpoints interior: regular stencil, or the extraordinary rule(s).
  if (!ba && !bb && !(va == 6 && vb == 6)) {
    Vec3 qa, qb;
    const bool ea = va != 6 && extraordinary(m, c, h, scratch, qa);
    const bool eb = vb != 6 && extraordinary(m, c, o, scratch, qb);
    if (ea && eb) return (qa + qb) * 0.5;
    if (ea) return qa;
    if (eb) return qb;
  }
  // The regular eight-point stencil needs both wing faces of both triangles.
  const Index n1 = he_next(h), p1 = he_prev(h), n2 = he_next(o), p2 = he_prev(o);
  const bool complete = !c.is_boundary(n1) && !c.is_boundary(p1) && !c.is_boundary(n2) && !c.is_boundary(p2);
  if (complete) {
    const Vec3& pc = m.positions[c.target(n1)];
    const Vec3& pd = m.positions[c.target(n2)];
    const Vec3 wings = m.positions[apex_across(c, n1)] + m.positions[apex_across(c, p1)] +
                       m.positions[apex_across(c, n2)] + m.positions[apex_across(c, p2)];
    return (pa + pb) * 0.5 + (pc + pd) * 0.125 - wings * (1.0 / 16.0);
  }
  // Interior edge next to the boundary with an incomplete stencil. Decision: use the
  // extraordinary-vertex rule from an interior endpoint when there is one (its ring is whole);
  // with both endpoints on the boundary, the edge midpoint. This keeps planar regions planar and
  // never reads missing vertices.
  Vec3 q;
  if (!ba && extraordinary(m, c, h, scratch, q)) return q;
  if (!bb && extraordinary(m, c, o, scratch, q)) return q;
  return (pa + pb) * 0.5;
}

}  // namespace

TriMesh subdivide(const TriMesh& coarse, const Connectivity& conn, SubdivisionRule rule) {
  const Index nv = coarse.num_vertices();
  const Index nf = coarse.num_faces();
  const Index nh = 3 * nf;
  std::vector<Index> edge_vertex(nh, kNone);
  TriMesh fine;
  fine.positions = coarse.positions;
  fine.positions.reserve(nv + conn.num_edges());
  for (Index h = 0; h < nh; ++h) {
    const Index o = conn.opposite(h);
    if (o != kNone && o < h) continue;
    const Index id = static_cast<Index>(fine.positions.size());
    edge_vertex[h] = id;
    if (o != kNone) edge_vertex[o] = id;
    fine.positions.emplace_back();
  }
  // New positions (parallel: each edge independent).
  #pragma omp parallel
  {
    std::vector<Index> scratch;
    #pragma omp for schedule(static)
    for (Index h = 0; h < nh; ++h) {
      const Index o = conn.opposite(h);
      if (o != kNone && o < h) continue;
      Vec3 p;
      if (rule == SubdivisionRule::kMidpoint) {
        p = (coarse.positions[conn.source(h)] + coarse.positions[conn.target(h)]) * 0.5;
      } else {
        p = butterfly_point(coarse, conn, h, scratch);
      }
      fine.positions[edge_vertex[h]] = p;
    }
  }
  fine.faces.resize(static_cast<std::size_t>(nf) * 4);
  for (Index f = 0; f < nf; ++f) {
    const auto& v = coarse.faces[f];
    const Index m0 = edge_vertex[3 * f], m1 = edge_vertex[3 * f + 1], m2 = edge_vertex[3 * f + 2];
    fine.faces[child_centre(f)] = {m0, m1, m2};
    fine.faces[child_corner(f, 0)] = {v[0], m0, m2};
    fine.faces[child_corner(f, 1)] = {v[1], m1, m0};
    fine.faces[child_corner(f, 2)] = {v[2], m2, m1};
  }
  return fine;
}

}  // namespace surftex
