#include "surftex/hierarchy/face_hierarchy.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "surftex/core/error.h"

namespace surftex {

namespace {

void fill_geometry(HierarchyLevel& L) {
  const Index nf = L.mesh.num_faces();
  L.centroid.resize(nf);
  L.area.resize(nf);
  #pragma omp parallel for schedule(static)
  for (Index f = 0; f < nf; ++f) {
    L.centroid[f] = face_centroid(L.mesh, f);
    L.area[f] = face_area(L.mesh, f);
  }
  double sigma = 0;  // (a maximum: the same on any thread count)
  #pragma omp parallel for schedule(static) reduction(max : sigma)
  for (Index h = 0; h < 3 * nf; ++h) {
    const Index o = L.conn.across(h);
    if (o != kNone) sigma = std::max(sigma, distance(L.centroid[he_face(h)], L.centroid[o]));
  }
  if (sigma == 0) {
    // A level without any interior edge (a single triangle, or isolated ones): use the
    // largest edge length / sqrt(3), the centroid spacing such a triangle would have.
    for (Index f = 0; f < nf; ++f)
      for (int i = 0; i < 3; ++i)
        sigma = std::max(sigma, distance(L.mesh.positions[L.mesh.faces[f][i]],
                                         L.mesh.positions[L.mesh.faces[f][(i + 1) % 3]]) / std::sqrt(3.0));
  }
  L.sigma = sigma;
}

}  // namespace

Index count_colour_conflicts(const Connectivity& conn, const std::vector<FaceColour>& colour) {
  Index n = 0;
  for (Index h = 0; h < conn.num_halfedges(); ++h) {
    const Index o = conn.opposite(h);
    if (o != kNone && h < o && colour[he_face(h)] == colour[he_face(o)]) ++n;
  }
  return n;
}

namespace {

// Local improvement: flip a face when more than half of its neighbours share its colour.
void improve_by_flips(const Connectivity& conn, Index num_faces, std::vector<FaceColour>& colour) {
  for (int sweep = 0; sweep < 100; ++sweep) {
    bool changed = false;
    for (Index f = 0; f < num_faces; ++f) {
      int same = 0, other = 0;
      for (int i = 0; i < 3; ++i) {
        const Index n = conn.across(3 * f + i);
        if (n == kNone) continue;
        (colour[n] == colour[f] ? same : other) += 1;
      }
      if (same > other) {
        colour[f] = colour[f] == FaceColour::kWhite ? FaceColour::kBlack : FaceColour::kWhite;
        changed = true;
      }
    }
    if (!changed) break;
  }
}

// Around an interior vertex the colours alternate except across conflicting edges, so the
// conflicting edges at v have the parity of v's valence: they form a T-join of the odd
// interior vertices (boundary vertices are free: their faces form a path). A short T-join
// (each odd vertex joined by a breadth-first shortest path to the nearest unpaired odd or
// boundary vertex) gives a colouring with about half the conflicts of a greedy one on remeshed
// bases; the colouring follows by propagation (colour changes across every other edge).
std::vector<FaceColour> colour_by_tjoin(const Connectivity& conn, Index num_faces) {
  const Index nh = conn.num_halfedges();
  Index nv = 0;
  for (Index h = 0; h < nh; ++h) nv = std::max(nv, conn.source(h) + 1);
  // Vertex adjacency: (neighbour, halfedge of the edge).
  std::vector<std::vector<std::pair<Index, Index>>> adj(nv);
  for (Index h = 0; h < nh; ++h) {
    const Index o = conn.opposite(h);
    if (o != kNone && o < h) continue;
    adj[conn.source(h)].push_back({conn.target(h), h});
    adj[conn.target(h)].push_back({conn.source(h), h});
  }
  std::vector<char> odd(nv, 0), boundary(nv, 0), paired(nv, 0), conflict(nh, 0);
  for (Index v = 0; v < nv; ++v) {
    if (conn.vertex_halfedge(v) == kNone) continue;
    boundary[v] = conn.is_boundary_vertex(v);
    odd[v] = !boundary[v] && (conn.valence(v) % 2 == 1);
  }
  std::vector<Index> parent_edge(nv, kNone), stamp(nv, kNone), queue;
  for (Index t = 0; t < nv; ++t) {
    if (!odd[t] || paired[t]) continue;
    paired[t] = 1;
    queue.assign(1, t);
    stamp[t] = t;
    Index end = kNone;
    for (std::size_t q = 0; q < queue.size() && end == kNone; ++q) {
      const Index v = queue[q];
      for (const auto& [w, e] : adj[v]) {
        if (stamp[w] == t) continue;
        stamp[w] = t;
        parent_edge[w] = e;
        if ((odd[w] && !paired[w]) || boundary[w]) {
          end = w;
          break;
        }
        queue.push_back(w);
      }
    }
    if (end == kNone) continue;  // alone in its component: nothing to pair with
    if (odd[end]) paired[end] = 1;
    for (Index v = end; v != t;) {
      const Index e = parent_edge[v];
      conflict[e] ^= 1;
      if (conn.opposite(e) != kNone) conflict[conn.opposite(e)] ^= 1;
      v = conn.source(e) == v ? conn.target(e) : conn.source(e);
    }
  }
  std::vector<FaceColour> colour(num_faces, FaceColour::kWhite);
  std::vector<char> seen(num_faces, 0);
  std::vector<Index> fq;
  for (Index s = 0; s < num_faces; ++s) {
    if (seen[s]) continue;
    seen[s] = 1;
    fq.assign(1, s);
    for (std::size_t q = 0; q < fq.size(); ++q) {
      const Index f = fq[q];
      for (int i = 0; i < 3; ++i) {
        const Index h = 3 * f + i;
        const Index g = conn.across(h);
        if (g == kNone || seen[g]) continue;
        seen[g] = 1;
        const bool flip = !conflict[h];
        colour[g] = flip == (colour[f] == FaceColour::kWhite) ? FaceColour::kBlack : FaceColour::kWhite;
        fq.push_back(g);
      }
    }
  }
  return colour;
}

}  // namespace

std::vector<FaceColour> two_colour(const Connectivity& conn, Index num_faces, Index* conflicts) {
  std::vector<FaceColour> colour(num_faces, FaceColour::kWhite);
  std::vector<char> seen(num_faces, 0);
  std::vector<Index> queue;
  queue.reserve(num_faces);
  for (Index s = 0; s < num_faces; ++s) {
    if (seen[s]) continue;
    seen[s] = 1;
    colour[s] = FaceColour::kWhite;
    queue.clear();
    queue.push_back(s);
    for (std::size_t q = 0; q < queue.size(); ++q) {
      const Index f = queue[q];
      for (int i = 0; i < 3; ++i) {
        const Index g = conn.across(3 * f + i);
        if (g == kNone || seen[g]) continue;
        seen[g] = 1;
        // Colour against the majority of already coloured neighbours (fewest conflicts).
        int white = 0, black = 0;
        for (int j = 0; j < 3; ++j) {
          const Index n = conn.across(3 * g + j);
          if (n == kNone || !seen[n] || n == g) continue;
          (colour[n] == FaceColour::kWhite ? white : black) += 1;
        }
        colour[g] = white >= black ? FaceColour::kBlack : FaceColour::kWhite;
        queue.push_back(g);
      }
    }
  }
  improve_by_flips(conn, num_faces, colour);
  Index greedy_conflicts = count_colour_conflicts(conn, colour);
  // The T-join colouring, kept when it has fewer conflicts (it can lose on surfaces of higher
  // genus, where a short T-join may not be the right homology class).
  if (greedy_conflicts > 0) {
    std::vector<FaceColour> t = colour_by_tjoin(conn, num_faces);
    improve_by_flips(conn, num_faces, t);
    const Index tc = count_colour_conflicts(conn, t);
    if (tc < greedy_conflicts) {
      colour = std::move(t);
      greedy_conflicts = tc;
    }
  }
  if (conflicts) *conflicts = greedy_conflicts;
  return colour;
}

FaceHierarchy FaceHierarchy::from_base(TriMesh base, int levels, SubdivisionRule rule) {
  return from_base(std::move(base), levels, rule, HierarchyOptions{});
}

FaceHierarchy FaceHierarchy::from_base(TriMesh base, int levels, SubdivisionRule rule, const HierarchyOptions& opts) {
  std::vector<TriMesh> given;
  given.push_back(std::move(base));
  return build(std::move(given), levels, rule, opts);
}

FaceHierarchy FaceHierarchy::from_levels(std::vector<TriMesh> levels) {
  if (levels.empty()) throw InvalidArgument("from_levels: no level given");
  const int K = static_cast<int>(levels.size());
  return build(std::move(levels), K, SubdivisionRule::kMidpoint, HierarchyOptions{});
}

// Levels 0..given.size()-1 are taken as given (their faces checked against the subdivision of
// the level below); the others are subdivided with `rule` and, with opts.reference, displaced.
FaceHierarchy FaceHierarchy::build(std::vector<TriMesh> given, int levels, SubdivisionRule rule,
                                   const HierarchyOptions& opts) {
  if (levels < 1) throw InvalidArgument("levels must be at least 1 (got " + std::to_string(levels) + ")");
  if (given.empty() || given[0].num_faces() == 0) throw TopologyError("the base mesh has no faces");
  FaceHierarchy H;
  H.levels_.resize(levels);
  HierarchyLevel& L0 = H.levels_[0];
  L0.mesh = std::move(given[0]);
  L0.conn = Connectivity(L0.mesh);
  L0.colour = two_colour(L0.conn, L0.mesh.num_faces(), &L0.colour_conflicts);
  fill_geometry(L0);
  std::vector<char> creases;
  if (opts.reference) {
    creases = opts.base_creases.empty() ? opts.reference->crease_halfedges(L0.mesh, L0.conn) : opts.base_creases;
    if (creases.size() != static_cast<std::size_t>(L0.conn.num_halfedges()))
      throw InvalidArgument("base_creases must have one flag per base halfedge");
  }
  if (opts.reports) opts.reports->clear();
  for (int k = 1; k < levels; ++k) {
    const HierarchyLevel& P = H.levels_[k - 1];
    HierarchyLevel& L = H.levels_[k];
    if (static_cast<std::size_t>(k) < given.size()) {
      L.mesh = std::move(given[static_cast<std::size_t>(k)]);
      const TriMesh sub = subdivide(P.mesh, P.conn, SubdivisionRule::kMidpoint);
      if (sub.faces != L.mesh.faces || sub.num_vertices() != L.mesh.num_vertices())
        throw InvalidArgument("level " + std::to_string(k) +
                              " is not the 1-to-4 subdivision of the level below in surftex's numbering");
      for (Index v = 0; v < P.mesh.num_vertices(); ++v)
        if (!(L.mesh.positions[v] == P.mesh.positions[v]))
          throw InvalidArgument("level " + std::to_string(k) + " moves vertex " + std::to_string(v) +
                                " of the level below");
    } else {
      L.mesh = subdivide(P.mesh, P.conn, rule);
      if (opts.reference) {
        DisplaceReport rep;
        creases = opts.reference->displace(P.mesh, P.conn, creases, L.mesh, &rep);
        if (opts.reports) opts.reports->push_back(rep);
      }
    }
    L.conn = Connectivity(L.mesh);
    L.colour.resize(L.mesh.num_faces());
    #pragma omp parallel for schedule(static)
    for (Index f = 0; f < P.mesh.num_faces(); ++f) {
      const FaceColour c = P.colour[f];
      const FaceColour o = c == FaceColour::kWhite ? FaceColour::kBlack : FaceColour::kWhite;
      L.colour[child_centre(f)] = c;
      for (int i = 0; i < 3; ++i) L.colour[child_corner(f, i)] = o;
    }
    L.colour_conflicts = count_colour_conflicts(L.conn, L.colour);
    fill_geometry(L);
  }
  return H;
}

FaceHierarchy FaceHierarchy::planar_grid(int base_rows, double x0, double y0, double x1, double y1,
                                         int levels) {
  if (base_rows < 1) throw InvalidArgument("a triangular grid needs at least one row");
  if (!(x1 > x0) || !(y1 > y0)) throw InvalidArgument("a triangular grid needs a non-empty rectangle");
  const double h = (y1 - y0) / base_rows;
  const double s = 2.0 * h / std::sqrt(3.0);  // side of the equilateral triangles
  const double eps = 1e-9 * s;
  // Lattice vertex (i, j): x = x0 + (i + (j odd ? 1/2 : 0)) * s, y = y0 + j * h. Keep the
  // lattice triangles whose three vertices lie in the rectangle.
  const int ni = static_cast<int>(std::floor((x1 - x0) / s + 1e-9)) + 2;
  TriMesh m;
  std::vector<Index> id(static_cast<std::size_t>(ni + 1) * (base_rows + 1), kNone);
  auto vx = [&](int i, int j) { return x0 + (i + ((j & 1) ? 0.5 : 0.0)) * s; };
  auto inside = [&](int i, int j) { return vx(i, j) >= x0 - eps && vx(i, j) <= x1 + eps; };
  auto vid = [&](int i, int j) {
    Index& v = id[static_cast<std::size_t>(j) * (ni + 1) + i];
    if (v == kNone) {
      v = m.num_vertices();
      m.positions.push_back({vx(i, j), y0 + j * h, 0.0});
    }
    return v;
  };
  for (int j = 0; j < base_rows; ++j) {
    // Row between lattice rows j and j+1. With the half-offset on odd rows, the lower vertex i
    // sits under the upper vertices i and i-1 (j even) or i and i+1 (j odd).
    const int d = (j & 1) ? 1 : 0;  // upper neighbour of lower i: i - 1 + d and i + d
    for (int i = 0; i < ni; ++i) {
      // "Up" triangle: lower i, lower i+1, upper (i + d).
      const int ua = i + d;
      if (inside(i, j) && inside(i + 1, j) && ua >= 0 && ua <= ni && inside(ua, j + 1))
        m.faces.push_back({vid(i, j), vid(i + 1, j), vid(ua, j + 1)});
      // "Down" triangle: lower i+1, upper (i + 1 + d), upper (i + d).
      const int ub = i + 1 + d;
      if (inside(i + 1, j) && ub <= ni && inside(ub, j + 1) && ua >= 0 && inside(ua, j + 1))
        m.faces.push_back({vid(i + 1, j), vid(ub, j + 1), vid(ua, j + 1)});
    }
  }
  if (m.num_faces() == 0) throw InvalidArgument("the rectangle is too narrow for one triangle of the grid");
  return from_base(std::move(m), levels, SubdivisionRule::kMidpoint);
}

}  // namespace surftex
