#include "surftex/hierarchy/neighbourhood.h"

#include <algorithm>
#include <cmath>
#include <mutex>
#include <numbers>
#include <set>
#include <stdexcept>

namespace surftex {

Index walk(const Connectivity& conn, Index h, const std::vector<Step>& steps) {
  for (Step s : steps) {
    switch (s) {
      case Step::kOpposite:
        h = conn.opposite(h);
        if (h == kNone) return kNone;
        break;
      case Step::kNext: h = he_next(h); break;
      case Step::kPrev: h = he_prev(h); break;
    }
  }
  return h;
}

namespace {

Stencil derive_stencil(int size) {
  // A regular grid large enough for the rings around a central face (the 12- and 36-face
  // stencils were derived on the smaller grid; the walks do not depend on it).
  const int rings = size == 12 ? 1 : size == 36 ? 2 : 3;
  const FaceHierarchy grid = rings <= 2 ? FaceHierarchy::planar_grid(10, 0.0, 0.0, 12.0, 8.66, 1)
                                        : FaceHierarchy::planar_grid(16, 0.0, 0.0, 19.0, 13.856, 1);
  const HierarchyLevel& L = grid.level(0);
  const Connectivity& c = L.conn;
  const Index nf = L.num_faces();
  // Central face: the one nearest the middle of the grid.
  const Vec3 mid = rings <= 2 ? Vec3{6.0, 4.33, 0.0} : Vec3{9.5, 6.928, 0.0};
  Index f0 = 0;
  for (Index f = 1; f < nf; ++f)
    if (distance(L.centroid[f], mid) < distance(L.centroid[f0], mid)) f0 = f;
  // Rings by shared vertices: ring r + 1 = the faces that share a vertex with ring r and are
  // in no earlier ring.
  std::vector<std::set<Index>> ring(rings + 1);
  ring[0] = {f0};
  std::set<Index> taken{f0};
  for (int r = 1; r <= rings; ++r) {
    std::set<Index> v;
    for (Index f : ring[r - 1])
      for (Index x : L.mesh.faces[f]) v.insert(x);
    for (Index f = 0; f < nf; ++f) {
      if (taken.count(f)) continue;
      for (Index x : L.mesh.faces[f])
        if (v.count(x)) { ring[r].insert(f); break; }
    }
    taken.insert(ring[r].begin(), ring[r].end());
  }
  // Shortest walks (breadth-first over halfedges, steps tried in a fixed order).
  std::vector<std::vector<Step>> path(3 * nf);
  std::vector<char> seen(3 * nf, 0);
  std::vector<std::vector<Step>> face_walk(nf);
  std::vector<char> face_seen(nf, 0);
  std::vector<Index> queue{3 * f0};
  seen[3 * f0] = 1;
  face_seen[f0] = 1;
  for (std::size_t q = 0; q < queue.size(); ++q) {
    const Index h = queue[q];
    for (Step s : {Step::kOpposite, Step::kNext, Step::kPrev}) {
      const Index g = walk(c, h, {s});
      if (g == kNone || seen[g]) continue;
      seen[g] = 1;
      path[g] = path[h];
      path[g].push_back(s);
      if (!face_seen[he_face(g)]) {
        face_seen[he_face(g)] = 1;
        face_walk[he_face(g)] = path[g];
      }
      queue.push_back(g);
    }
  }
  // Sector by angle: sector s spans 120 degrees clockwise from the direction of the midpoint
  // of halfedge s (so a_1, the face across halfedge 0, opens sector a).
  const Vec3 o = L.centroid[f0];
  auto angle_of = [&](const Vec3& p) { return std::atan2(p.y - o.y, p.x - o.x); };
  const double two_pi = 2.0 * std::numbers::pi;
  auto cw_from = [&](double from, double a) {  // clockwise angle from `from` to `a`, in [0, 2 pi)
    double d = std::fmod(from - a, two_pi);
    if (d < 0) d += two_pi;
    return d;
  };
  const double mid0 = angle_of((L.mesh.positions[L.mesh.faces[f0][0]] + L.mesh.positions[L.mesh.faces[f0][1]]) * 0.5);
  const double tol = 1e-6;
  struct Item { int ring; double cw; Index face; };
  std::vector<Item> sector_a;
  for (int r = 1; r <= rings; ++r)
    for (Index f : ring[r]) {
      double cw = cw_from(mid0 + tol, angle_of(L.centroid[f]));  // boundary ray belongs to a
      if (cw < two_pi / 3.0) sector_a.push_back({r, cw, f});
    }
  std::sort(sector_a.begin(), sector_a.end(), [](const Item& x, const Item& y) {
    return x.ring != y.ring ? x.ring < y.ring : x.cw < y.cw;
  });
  Stencil st;
  st.size = size;
  st.per_sector = size / 3;
  if (static_cast<int>(sector_a.size()) != st.per_sector)
    throw std::logic_error("neighbourhood stencil derivation found " + std::to_string(sector_a.size()) +
                           " faces in a sector, expected " + std::to_string(st.per_sector));
  for (const Item& it : sector_a) st.walks.push_back(face_walk[it.face]);
  return st;
}

}  // namespace

const Stencil& stencil(int size) {
  const int i = size == 12 ? 0 : size == 36 ? 1 : size == 72 ? 2 : -1;
  if (i < 0) throw std::invalid_argument("neighbourhood size must be 12, 36 or 72");
  static Stencil s[3];
  static std::once_flag once[3];
  std::call_once(once[i], [&] { s[i] = derive_stencil(size); });
  return s[i];
}

bool Neighbourhoods::complete(Index f) const {
  const Index* n = of(f);
  return std::none_of(n, n + size, [](Index x) { return x == kNone; });
}

Neighbourhoods build_neighbourhoods(const Connectivity& conn, Index num_faces, int size) {
  const Stencil& st = stencil(size);
  Neighbourhoods N;
  N.size = size;
  N.table.assign(static_cast<std::size_t>(num_faces) * size, kNone);
  #pragma omp parallel for schedule(static)
  for (Index f = 0; f < num_faces; ++f) {
    Index* out = N.table.data() + static_cast<std::size_t>(f) * size;
    for (int s = 0; s < 3; ++s)
      for (int q = 0; q < st.per_sector; ++q) {
        const Index h = walk(conn, 3 * f + s, st.walks[q]);
        out[s * st.per_sector + q] = h == kNone ? kNone : he_face(h);
      }
  }
  return N;
}

}  // namespace surftex
