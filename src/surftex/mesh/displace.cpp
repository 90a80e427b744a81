// Displaced subdivision and the fidelity measures (displace.h): CGAL AABB trees over the input's
// triangles, boundary edges and crease edges. Part of the CGAL unity unit (SURFTEX_CGAL_SOURCES).
//
// Lee, Moreton and Hoppe, "Displaced subdivision surfaces", SIGGRAPH 2000, section 4.3
// (sampling the displacement: a ray from each domain point along its normal, to the original
// surface); here it is applied to the vertices of every level as they are made.
#include "surftex/mesh/displace.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <string>

#include <CGAL/AABB_segment_primitive.h>
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <boost/iterator/counting_iterator.hpp>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include "surftex/core/error.h"
#include "surftex/mesh/oriented_border.h"
#include "surftex/mesh/subdivide.h"

namespace surftex {

// A named namespace (not an anonymous one): this file shares one unity translation unit with
// remesh.cpp, whose anonymous namespace has helpers of the same names.
namespace displace_detail {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using P3 = K::Point_3;
using Tri = K::Triangle_3;
using Seg = K::Segment_3;
using SegIt = std::vector<Seg>::const_iterator;
using SegTree = CGAL::AABB_tree<CGAL::AABB_traits<K, CGAL::AABB_segment_primitive<K, SegIt>>>;

constexpr double kPiValue = 3.14159265358979323846;

inline Vec3 v3(const P3& p) { return {p.x(), p.y(), p.z()}; }
inline P3 p3(const Vec3& v) { return {v.x, v.y, v.z}; }

struct TriangleSet;

// An AABB tree primitive that is a face number: its triangle is read from the mesh when CGAL
// asks (the tree's shared data is the TriangleSet), so the tree holds 4 bytes per face instead
// of a 72-byte copy of its triangle (5M input faces: 340 MB less). The triangles and reference
// points are the same doubles as a copy's, so the tree and every query answer are the same.
struct FacePrimitive {
  using Id = Index;
  using Point = P3;
  using Datum = Tri;
  using Shared_data = const TriangleSet*;
  FacePrimitive() = default;
  template <class It>
  FacePrimitive(It it, const TriangleSet*) : id_(static_cast<Index>(*it)) {}
  Id id() const { return id_; }
  inline Datum datum(Shared_data s) const;
  inline Point reference_point(Shared_data s) const;
  static Shared_data construct_shared_data(const TriangleSet* s) { return s; }

 private:
  Index id_ = 0;
};
using TriTree = CGAL::AABB_tree<CGAL::AABB_traits<K, FacePrimitive>>;

// The non-degenerate triangles of a mesh in an AABB tree, with their unit normals. The tree is
// built and its distance accelerator primed here, so that queries from several threads only
// read it. It refers to `m`, which must outlive it (and it does not move: the tree points at it).
struct TriangleSet {
  const TriMesh* mesh;
  std::vector<Index> face;   // the mesh's face of each triangle (the primitives' ids index this)
  std::vector<Vec3> normal;
  std::vector<double> area;  // per triangle
  std::optional<TriTree> tree;

  // accelerate: CGAL's distance accelerator (a kd-tree of points on the triangles), worth
  // building when many queries follow.
  explicit TriangleSet(const TriMesh& m, bool accelerate = true) : mesh(&m) {
    face.reserve(m.faces.size());
    for (Index f = 0; f < m.num_faces(); ++f) {
      const auto& t = m.faces[f];
      const Vec3 &a = m.positions[t[0]], &b = m.positions[t[1]], &c = m.positions[t[2]];
      const Vec3 n = cross(b - a, c - a);
      const double len = norm(n);
      if (!(len > 0) || !std::isfinite(len)) continue;
      face.push_back(f);
      normal.push_back(n / len);
      area.push_back(0.5 * len);
    }
    if (face.empty()) throw InvalidArgument("the mesh has no triangle of non-zero area");
    const Index n = static_cast<Index>(face.size());
    tree.emplace(boost::counting_iterator<Index>(0), boost::counting_iterator<Index>(n), this);
    tree->build();
    if (!accelerate) {
      tree->do_not_accelerate_distance_queries();  // (CGAL would build it on the first query)
      return;
    }
    tree->accelerate_distance_queries();
    (void)tree->closest_point(corner0(0));  // builds the accelerator now
  }
  TriangleSet(const TriangleSet&) = delete;
  TriangleSet& operator=(const TriangleSet&) = delete;
  P3 corner0(Index i) const { return p3(mesh->positions[mesh->faces[face[static_cast<std::size_t>(i)]][0]]); }
  Tri triangle(Index i) const {
    const auto& t = mesh->faces[face[static_cast<std::size_t>(i)]];
    return {p3(mesh->positions[t[0]]), p3(mesh->positions[t[1]]), p3(mesh->positions[t[2]])};
  }
  Index index(Index id) const { return id; }
};

FacePrimitive::Datum FacePrimitive::datum(Shared_data s) const { return s->triangle(id_); }
FacePrimitive::Point FacePrimitive::reference_point(Shared_data s) const { return s->corner0(id_); }

struct SegmentSet {
  std::vector<Seg> segs;
  std::optional<SegTree> tree;
  void build() {
    if (segs.empty()) return;
    tree.emplace(segs.cbegin(), segs.cend());
    tree->build();
    tree->accelerate_distance_queries();
    (void)tree->closest_point(segs.front().source());
  }
  bool empty() const { return !tree; }
  Vec3 closest(const Vec3& p) const { return v3(tree->closest_point(p3(p))); }
};

// Counter-based random numbers (splitmix64): sample i's draws depend on (seed, i) alone, so the
// samples are the same on any number of threads.
inline std::uint64_t mix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
inline double unit(std::uint64_t seed, std::uint64_t i, std::uint64_t k) {
  return static_cast<double>(mix(seed * 0x632BE59BD9B4E019ull + 4 * i + k) >> 11) * 0x1.0p-53;
}

// `n` points uniformly by area on the triangles of `set`: stratified in the cumulative area
// (sample i in the i-th n-th of it), then uniform in its triangle (the square-root rule).
std::vector<Vec3> sample_by_area(const TriangleSet& set, std::int64_t n, std::uint64_t seed) {
  std::vector<double> cum(set.area.size());
  double total = 0;
  for (std::size_t i = 0; i < set.area.size(); ++i) cum[i] = total += set.area[i];
  std::vector<Vec3> out(static_cast<std::size_t>(n));
  #pragma omp parallel for schedule(static)
  for (std::int64_t i = 0; i < n; ++i) {
    const double u = (static_cast<double>(i) + unit(seed, i, 0)) / static_cast<double>(n) * total;
    const std::size_t f = std::min<std::size_t>(std::upper_bound(cum.begin(), cum.end(), u) - cum.begin(), cum.size() - 1);
    const double s = std::sqrt(unit(seed, i, 1)), t = unit(seed, i, 2);
    const Tri tri = set.triangle(static_cast<Index>(f));
    const Vec3 a = v3(tri.vertex(0)), b = v3(tri.vertex(1)), c = v3(tri.vertex(2));
    out[static_cast<std::size_t>(i)] = (1 - s) * a + (s * (1 - t)) * b + (s * t) * c;
  }
  return out;
}

struct OneSided {
  double mean = 0, max = 0;
};

// Distances from `points` to the triangles of `to`, summed in index order (the same total on
// any number of threads).
OneSided distances(const std::vector<Vec3>& points, const TriangleSet& to) {
  const std::int64_t n = static_cast<std::int64_t>(points.size());
  std::vector<double> d(points.size());
  #pragma omp parallel for schedule(static)
  for (std::int64_t i = 0; i < n; ++i)
    d[static_cast<std::size_t>(i)] = std::sqrt(to.tree->squared_distance(p3(points[static_cast<std::size_t>(i)])));
  OneSided r;
  double sum = 0;
  for (double x : d) {
    sum += x;
    r.max = std::max(r.max, x);
  }
  r.mean = n ? sum / static_cast<double>(n) : 0;
  return r;
}

double bbox_diagonal(const TriMesh& m) {
  Vec3 lo, hi;
  bounding_box(m, lo, hi);
  return distance(lo, hi);
}

// Angle at corner a of triangle (a, b, c), degrees; 0 for a degenerate corner.
double corner_angle_deg(const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 u = b - a, v = c - a;
  const double s = norm(cross(u, v)), d = dot(u, v);
  if (s == 0 && d == 0) return 0;
  return std::atan2(s, d) * 180.0 / kPiValue;
}

Fidelity fidelity_between(const TriangleSet& input, const TriangleSet& result, double diagonal,
                          const FidelityOptions& opts) {
  if (opts.samples < 1) throw InvalidArgument("measure_fidelity: samples must be >= 1");
  const OneSided a = distances(sample_by_area(input, opts.samples, opts.seed), result);
  const OneSided b = distances(sample_by_area(result, opts.samples, opts.seed + 1), input);
  const double to_pct = diagonal > 0 ? 100.0 / diagonal : 0.0;
  Fidelity f;
  f.mean_pct = 0.5 * (a.mean + b.mean) * to_pct;
  f.max_pct = std::max(a.max, b.max) * to_pct;
  f.input_to_result_max_pct = a.max * to_pct;
  f.result_to_input_max_pct = b.max * to_pct;
  return f;
}

}  // namespace displace_detail

using namespace displace_detail;

struct SurfaceReference::Impl {
  TriMesh mesh;
  SurfaceReferenceOptions opts;
  double diagonal = 0;
  TriangleSet faces;
  SegmentSet border, crease;
  // The input's boundary loops as polylines in the input's orientation (each boundary halfedge
  // source -> target), with arc lengths: border.segs[i] is edge loop_edge[i] of loop loop_of[i].
  std::vector<std::vector<Vec3>> loop_points;   // vertices of each loop, in order
  std::vector<std::vector<double>> loop_arc;    // arc length at each vertex (loop_arc[l][0] = 0)
  std::vector<double> loop_length;
  std::vector<Index> loop_of, loop_edge;

  // Arc position of the boundary point nearest p: (loop, arc length). Where loops of two
  // components coincide and run opposite ways, the one whose segment runs along `dir`
  // (oriented_border.h; on the other one the halfway point lies across the opening). Only
  // exact ties: the coarse boundary vertices lie on their own loop (the remesher snaps them
  // there, and every level puts its new ones there).
  std::pair<Index, double> boundary_arc(const Vec3& p, const Vec3& dir) const {
    std::size_t i = 0;
    const Vec3 on = v3(border_detail::closest_along(*border.tree, border.segs, p3(p), dir, diagonal, 1e-6 * diagonal, &i));
    const Index l = loop_of[i], e = loop_edge[i];
    const Vec3 a = loop_points[l][e];
    return {l, loop_arc[l][e] + distance(on, a)};
  }
  Vec3 boundary_point(Index l, double arc) const {
    const auto& cum = loop_arc[l];
    const auto& pts = loop_points[l];
    arc = std::fmod(arc, loop_length[l]);
    if (arc < 0) arc += loop_length[l];
    std::size_t e = static_cast<std::size_t>(std::upper_bound(cum.begin(), cum.end(), arc) - cum.begin());
    e = e == 0 ? 0 : e - 1;
    const Vec3 a = pts[e], b = pts[(e + 1) % pts.size()];
    const double len = (e + 1 < cum.size() ? cum[e + 1] : loop_length[l]) - cum[e];
    const double t = len > 0 ? std::clamp((arc - cum[e]) / len, 0.0, 1.0) : 0.0;
    return a + t * (b - a);
  }
  // The point halfway along the input's boundary from a to b, going the way the boundary runs
  // (a coarse boundary halfedge a -> b has its face on the same side as the input's boundary
  // halfedges); nullopt when a and b are nearest to different loops.
  std::optional<Vec3> boundary_midpoint(const Vec3& a, const Vec3& b) const {
    const auto [la, sa] = boundary_arc(a, b - a);
    const auto [lb, sb] = boundary_arc(b, b - a);
    if (la != lb) return std::nullopt;
    double delta = sb - sa;
    if (delta < 0) delta += loop_length[la];
    return boundary_point(la, sa + 0.5 * delta);
  }

  Impl(const TriMesh& m, const SurfaceReferenceOptions& o) : mesh(m), opts(o), diagonal(bbox_diagonal(m)), faces(mesh) {}

  // The same, searched from `hint`, a point of the input no farther from p than its closest
  // point may be (CGAL starts the traversal from it instead of the kd-tree's nearest sample).
  Vec3 closest_from(const Vec3& p, const Vec3& hint, Vec3* n) const {
    const auto hit = faces.tree->closest_point_and_primitive(p3(p), std::make_pair(p3(hint), Index{0}));
    if (n) *n = faces.normal[static_cast<std::size_t>(faces.index(hit.second))];
    return v3(hit.first);
  }
  Vec3 closest(const Vec3& p, Vec3* n) const {
    const auto hit = faces.tree->closest_point_and_primitive(p3(p));
    if (n) *n = faces.normal[static_cast<std::size_t>(faces.index(hit.second))];
    return v3(hit.first);
  }

  // The input point met by the line through p along n, the nearer of the two directions: only
  // a hit on a face that faces the same way as n (not a back-facing sheet) and not farther than
  // max_dist counts.
  std::optional<Vec3> cast(const Vec3& p, const Vec3& n, double max_dist) const {
    std::optional<Vec3> best;
    double best_d = max_dist;
    for (double sign : {1.0, -1.0}) {
      const K::Ray_3 ray(p3(p), K::Vector_3(sign * n.x, sign * n.y, sign * n.z));
      const auto hit = faces.tree->first_intersection(ray);
      if (!hit) continue;
      const P3* q = boost::get<P3>(&hit->first);
      if (!q) continue;  // the ray runs inside a face's plane
      if (dot(faces.normal[static_cast<std::size_t>(faces.index(hit->second))], n) <= 0) continue;
      const double d = distance(v3(*q), p);
      if (d <= best_d) {
        best_d = d;
        best = v3(*q);
      }
    }
    return best;
  }
};

SurfaceReference::SurfaceReference(const TriMesh& input, const SurfaceReferenceOptions& opts) {
  if (!(opts.crease_angle_deg > 0 && opts.crease_angle_deg < 180))
    throw InvalidArgument("SurfaceReference: crease_angle_deg must be in (0, 180)");
  if (!(opts.max_ray_factor > 0) || !std::isfinite(opts.max_ray_factor))
    throw InvalidArgument("SurfaceReference: max_ray_factor must be > 0");
  if (opts.relax_rounds < 0 || opts.relax_rounds > 100)
    throw InvalidArgument("SurfaceReference: relax_rounds must be in [0, 100]");
  if (input.num_faces() == 0) throw InvalidArgument("SurfaceReference: the input mesh has no faces");
  for (const auto& f : input.faces)
    for (Index v : f)
      if (v < 0 || v >= input.num_vertices()) throw InvalidArgument("SurfaceReference: a face index is out of range");
  impl_ = std::make_unique<Impl>(input, opts);
  const Connectivity conn(input);  // throws TopologyError for a non-manifold input
  const double cos_crease = std::cos(opts.crease_angle_deg * kPiValue / 180.0);
  // Boundary loops: from each unvisited boundary halfedge, follow the boundary halfedge that
  // leaves its target (rotating clockwise around the target to the boundary).
  std::vector<char> visited(static_cast<std::size_t>(conn.num_halfedges()), 0);
  for (Index h0 = 0; h0 < conn.num_halfedges(); ++h0) {
    if (conn.opposite(h0) != kNone || visited[static_cast<std::size_t>(h0)]) continue;
    const Index l = static_cast<Index>(impl_->loop_points.size());
    impl_->loop_points.emplace_back();
    impl_->loop_arc.emplace_back();
    double arc = 0;
    for (Index h = h0; !visited[static_cast<std::size_t>(h)];) {
      visited[static_cast<std::size_t>(h)] = 1;
      const Vec3 a = input.positions[conn.source(h)], b = input.positions[conn.target(h)];
      impl_->loop_points[l].push_back(a);
      impl_->loop_arc[l].push_back(arc);
      impl_->border.segs.emplace_back(p3(a), p3(b));
      impl_->loop_of.push_back(l);
      impl_->loop_edge.push_back(static_cast<Index>(impl_->loop_points[l].size()) - 1);
      arc += distance(a, b);
      Index g = he_next(h);  // leaves target(h); rotate until it is a boundary halfedge
      for (int guard = 0; conn.opposite(g) != kNone && guard < 1 << 20; ++guard) g = he_next(conn.opposite(g));
      if (conn.opposite(g) != kNone) break;
      h = g;
    }
    impl_->loop_length.push_back(arc);
  }
  for (Index h = 0; h < conn.num_halfedges(); ++h) {
    const Index o = conn.opposite(h);
    const Seg s(p3(input.positions[conn.source(h)]), p3(input.positions[conn.target(h)]));
    if (s.is_degenerate()) continue;
    if (o == kNone) {
      // (in the loops above)
    } else if (h < o) {
      if (is_crease_edge(input, h, o, cos_crease)) impl_->crease.segs.push_back(s);
    }
  }
  impl_->border.build();
  impl_->crease.build();
}

SurfaceReference::~SurfaceReference() = default;
SurfaceReference::SurfaceReference(SurfaceReference&&) noexcept = default;
SurfaceReference& SurfaceReference::operator=(SurfaceReference&&) noexcept = default;

const TriMesh& SurfaceReference::mesh() const { return impl_->mesh; }
double SurfaceReference::diagonal() const { return impl_->diagonal; }
Index SurfaceReference::crease_edges() const { return static_cast<Index>(impl_->crease.segs.size()); }

Vec3 SurfaceReference::closest_point(const Vec3& p, Vec3* normal) const { return impl_->closest(p, normal); }

std::vector<char> SurfaceReference::crease_halfedges(const TriMesh& mesh, const Connectivity& conn) const {
  std::vector<char> flag(static_cast<std::size_t>(conn.num_halfedges()), 0);
  if (impl_->crease.empty()) return flag;
  const SegTree& tree = *impl_->crease.tree;
  const double cos_align = std::cos(25.0 * kPiValue / 180.0);
  for (Index h = 0; h < conn.num_halfedges(); ++h) {
    const Index o = conn.opposite(h);
    if (o == kNone || o < h) continue;
    const Vec3 a = mesh.positions[conn.source(h)], b = mesh.positions[conn.target(h)];
    const double len = distance(a, b);
    if (!(len > 0)) continue;
    const double tol = 1e-3 * len;
    if (distance(impl_->crease.closest(a), a) > tol || distance(impl_->crease.closest(b), b) > tol) continue;
    const Vec3 mid = 0.5 * (a + b);
    const auto hit = tree.closest_point_and_primitive(p3(mid));
    if (distance(v3(hit.first), mid) > 0.25 * len) continue;
    const Seg& s = *hit.second;
    const Vec3 dir = normalized(v3(s.target()) - v3(s.source()));
    if (std::abs(dot(dir, (b - a) / len)) < cos_align) continue;
    flag[static_cast<std::size_t>(h)] = flag[static_cast<std::size_t>(o)] = 1;
  }
  return flag;
}

namespace displace_detail {

// Smallest interior angle of triangle (a, b, c), degrees: the one opposite the shortest side.
double tri_min_angle_deg(const Vec3& a, const Vec3& b, const Vec3& c) {
  const double ab = dot(b - a, b - a), bc = dot(c - b, c - b), ca = dot(a - c, a - c);
  if (bc <= ab && bc <= ca) return corner_angle_deg(a, b, c);
  if (ca <= ab) return corner_angle_deg(b, c, a);
  return corner_angle_deg(c, a, b);
}

}  // namespace displace_detail

// Tangential relaxation on the input surface (the Lloyd step of Alliez et al. 2003 that the
// remesher's smoothing uses, docs/remeshing.md step 3): each movable new vertex of `fine`
// (indices nvc + i with movable[i]; 2: kept off the input, snapped back first) goes to the
// area-weighted mean of its faces' centroids, moved in the tangent plane (the area-weighted
// normal of its faces), and then onto the input
// (closest point). Displacing the new vertices along the domain normals by different amounts
// bunches them where the input curves away from a coarse domain (ear tips, a funnel, next to
// a rim), and there triangles become slivers; the relaxation spreads them out again without
// leaving the input. A move is kept only when it turns no face of the vertex against the input
// normal at its new place (no more such faces than before) and does not lower the smallest
// angle of its faces (or leaves it at 30 degrees or more).
// Each round computes every vertex's target from the same positions (in parallel, one closest
// point query each) and then accepts or refuses the moves in index order against the positions
// as they are by then, so the result does not depend on the number of threads. Old vertices,
// boundary and crease vertices stay where they are. Returns the number of accepted moves.
Index SurfaceReference::relax_new_vertices(const Impl& I, TriMesh& fine, Index nvc, const std::vector<char>& movable,
                                           const std::vector<Vec3>& domain_normal, int rounds) {
  const Index nvf = fine.num_vertices(), nff = fine.num_faces();
  const Index nnew = nvf - nvc;
  // Faces around each new vertex (CSR, in face order).
  std::vector<Index> start(static_cast<std::size_t>(nnew) + 1, 0), ring;
  for (const auto& t : fine.faces)
    for (Index v : t)
      if (v >= nvc) ++start[static_cast<std::size_t>(v - nvc) + 1];
  for (Index i = 0; i < nnew; ++i) start[static_cast<std::size_t>(i) + 1] += start[static_cast<std::size_t>(i)];
  ring.resize(static_cast<std::size_t>(start.back()));
  {
    std::vector<Index> fill(start.begin(), start.end() - 1);
    for (Index f = 0; f < nff; ++f)
      for (Index v : fine.faces[f])
        if (v >= nvc) ring[static_cast<std::size_t>(fill[static_cast<std::size_t>(v - nvc)]++)] = f;
  }
  constexpr double kGoodAngle = 30, kSliver = 10;
  // A vertex that stands out of its ring along the ring's normal by more than kTip times the
  // ring's mean edge is at a tip or a ridge (ear, trunk, tusk, a rim): moving it in the tangent
  // plane cuts the tip off and the input there gets far from the result (the input->result
  // distance). Such a vertex moves only to open one of its faces below kTipSliver degrees.
  constexpr double kTip = 0.1, kTipSliver = 5.5;
  std::vector<char> tip(static_cast<std::size_t>(nnew), 0);
  // Candidates, tried in order: the Lloyd target on the input; for a vertex of a face below
  // kSliver also half of that step, the mean of the ring's vertices on the input, the Lloyd
  // target and the ring's mean themselves, off the input (where the input bends sharply across
  // the ring, a hole's lip, the closest point of every target can be on the sliver's line
  // again), and a pattern search: 8 directions in the tangent plane at a
  // quarter of the ring's mean edge, on the input. No move is longer than the ring's mean edge
  // (a longer one has jumped to another sheet).
  constexpr int kDirs = 8, kExtra = 4 + kDirs;
  constexpr double kHuge = std::numeric_limits<double>::infinity();
  auto ring_min_angle = [&](std::size_t s) {
    double m = 180;
    for (Index r = start[s]; r < start[s + 1]; ++r) {
      const auto& t = fine.faces[ring[static_cast<std::size_t>(r)]];
      m = std::min(m, tri_min_angle_deg(fine.positions[t[0]], fine.positions[t[1]], fine.positions[t[2]]));
    }
    return m;
  };
  struct Frame {
    Vec3 c, u, n;  // Lloyd target, ring mean, ring normal
    double edge = 0;
    bool ok = false;
  };
  auto frame = [&](std::size_t s) {
    Frame F;
    const Vec3 p = fine.positions[nvc + static_cast<Index>(s)];
    double area = 0;
    int corners = 0;
    for (Index r = start[s]; r < start[s + 1]; ++r) {
      const auto& t = fine.faces[ring[static_cast<std::size_t>(r)]];
      const Vec3 &a = fine.positions[t[0]], &b = fine.positions[t[1]], &d = fine.positions[t[2]];
      const Vec3 x = cross(b - a, d - a);
      const double w = 0.5 * norm(x);
      F.c += w * ((a + b + d) / 3.0);
      F.n += x;
      area += w;
      for (Index v : t)
        if (v != nvc + static_cast<Index>(s)) F.edge += distance(fine.positions[v], p), F.u += fine.positions[v], ++corners;
    }
    if (!(area > 0) || corners == 0 || !(norm(F.n) > 0)) return F;
    F.c = F.c / area;
    F.u = F.u / corners;
    F.edge /= corners;
    F.n = normalized(F.n);
    F.ok = true;
    return F;
  };
  // The input point nearest x, when it is within `tol` of x.
  auto onto = [&](const Vec3& x, double tol, Vec3& q, Vec3& nq) {
    q = I.closest(x, &nq);
    return distance(q, x) <= tol;
  };
  auto onto_from = [&](const Vec3& x, const Vec3& hint, double tol, Vec3& q, Vec3& nq) {
    q = I.closest_from(x, hint, &nq);
    return distance(q, x) <= tol;
  };
  std::vector<Vec3> cand0(static_cast<std::size_t>(nnew)), cand0_n(static_cast<std::size_t>(nnew));
  std::vector<double> F_edge(static_cast<std::size_t>(nnew), 0);  // the ring's mean edge
  std::vector<char> cand0_ok(static_cast<std::size_t>(nnew), 0), sliver(static_cast<std::size_t>(nnew), 0);
  std::vector<Index> slot(static_cast<std::size_t>(nnew), kNone), list, slivers;
  std::vector<Vec3> extra, extra_n;
  std::vector<char> extra_ok;
  // Vertices left off the input (movable == 2: kept at their domain point, because the ray's
  // hit folded a face or the closest point was far). Left there, the faces around them stand
  // off the input by up to a coarse edge (the largest result -> input distances of the bunny,
  // elephant and mech_holes). Each round first tries to put them on the input (SNAP below).
  std::vector<char> off(static_cast<std::size_t>(nnew), 0);
  if (I.opts.snap_kept)
    for (Index i = 0; i < nnew; ++i) off[static_cast<std::size_t>(i)] = movable[static_cast<std::size_t>(i)] == 2;
  constexpr double kSnapAngle = 6, kSnapReach = 2;
  Index accepted = 0;
  // After `rounds` rounds over all movable vertices, up to kSliverRounds more over the vertices
  // of faces still below kSliver (few; moves never make new ones, and there the steps shrink
  // as the sliver opens up).
  constexpr int kSliverRounds = 24;
  for (int round = 0; round < rounds + kSliverRounds; ++round) {
    const bool slivers_only = round >= rounds;
    if (round == rounds)
      for (Index i = 0; i < nnew; ++i)
        if (movable[static_cast<std::size_t>(i)] && (off[static_cast<std::size_t>(i)] || ring_min_angle(static_cast<std::size_t>(i)) < kSliver))
          slivers.push_back(i);  // (and the vertices still off the input: SNAP below)
    const Index todo = slivers_only ? static_cast<Index>(slivers.size()) : nnew;
    auto vertex = [&](Index j) { return slivers_only ? slivers[static_cast<std::size_t>(j)] : j; };
    // Pass 1: the Lloyd candidate of every vertex, and which vertices are at a sliver.
    #pragma omp parallel for schedule(dynamic, 256)
    for (Index j = 0; j < todo; ++j) {
      const std::size_t s = static_cast<std::size_t>(vertex(j));
      cand0_ok[s] = sliver[s] = 0;
      if (!movable[s]) continue;
      sliver[s] = ring_min_angle(s) < kSliver;
      if (slivers_only && !sliver[s]) continue;
      const Frame F = frame(s);
      F_edge[s] = F.edge;
      tip[s] = F.ok && std::abs(dot(fine.positions[nvc + static_cast<Index>(s)] - F.u, F.n)) > kTip * F.edge;
      if (!F.ok) {
        sliver[s] = 0;
        continue;
      }
      const Vec3 p = fine.positions[nvc + static_cast<Index>(s)];
      const Vec3 d = F.c - p, t = p + (d - dot(d, F.n) * F.n);
      // A closest point far from the tangent-plane target is on another sheet.
      cand0_ok[s] = onto_from(t, p, 0.5 * F.edge, cand0[s], cand0_n[s]);
    }
    // Pass 2: the other candidates of the sliver vertices.
    list.clear();
    for (Index j = 0; j < todo; ++j)
      if (sliver[static_cast<std::size_t>(vertex(j))]) {
        slot[static_cast<std::size_t>(vertex(j))] = static_cast<Index>(list.size());
        list.push_back(vertex(j));
      }
    extra.assign(kExtra * list.size(), Vec3{});
    extra_n.assign(kExtra * list.size(), Vec3{});
    extra_ok.assign(kExtra * list.size(), 0);
    #pragma omp parallel for schedule(dynamic, 16)
    for (Index l = 0; l < static_cast<Index>(list.size()); ++l) {
      const std::size_t s = static_cast<std::size_t>(list[static_cast<std::size_t>(l)]);
      const std::size_t o = static_cast<std::size_t>(kExtra * l);
      const Frame F = frame(s);
      const Vec3 p = fine.positions[nvc + static_cast<Index>(s)];
      auto tangent = [&](const Vec3& x) { const Vec3 d = x - p; return p + (d - dot(d, F.n) * F.n); };
      extra_ok[o] = onto(tangent(0.5 * (p + F.c)), 0.5 * F.edge, extra[o], extra_n[o]);
      extra_ok[o + 1] = onto(tangent(F.u), 0.5 * F.edge, extra[o + 1], extra_n[o + 1]);
      Vec3 q;
      extra_ok[o + 2] = onto(F.c, kHuge, q, extra_n[o + 2]);
      extra[o + 2] = F.c;
      extra_ok[o + 3] = onto(F.u, kHuge, q, extra_n[o + 3]);
      extra[o + 3] = F.u;
      const Vec3 e1 = normalized(std::abs(F.n.x) < 0.9 ? cross(F.n, Vec3{1, 0, 0}) : cross(F.n, Vec3{0, 1, 0}));
      const Vec3 e2 = cross(F.n, e1);
      for (int k = 0; k < kDirs; ++k) {
        const double a = 2 * kPiValue * k / kDirs;
        const Vec3 x = p + (0.25 * F.edge) * (std::cos(a) * e1 + std::sin(a) * e2);
        extra_ok[o + 4 + k] = onto(x, 0.5 * F.edge, extra[o + 4 + k], extra_n[o + 4 + k]);
      }
    }
    // Acceptance, in index order against the positions as they are by then. Around a sliver
    // the candidate that gives the largest smallest angle wins; elsewhere the Lloyd step, when
    // it is acceptable.
    Index moved = 0;
    // The ring of vertex v with v at q: its smallest angle before and after, and how many of its
    // faces are folded before and after (against the domain and against the input normal nq,
    // as the displacement's guard judges it).
    struct RingTest {
      double before = 180, after = 180;
      int against_before = 0, against_after = 0;
    };
    auto ring_test = [&](std::size_t s, Index v, const Vec3& q, const Vec3& nq) {
      RingTest R;
      for (Index r = start[s]; r < start[s + 1]; ++r) {
        const auto& t = fine.faces[ring[static_cast<std::size_t>(r)]];
        Vec3 x[3], y[3];
        for (int i = 0; i < 3; ++i) x[i] = y[i] = fine.positions[t[i]];
        for (int i = 0; i < 3; ++i)
          if (t[i] == v) y[i] = q;
        R.before = std::min(R.before, tri_min_angle_deg(x[0], x[1], x[2]));
        R.after = std::min(R.after, tri_min_angle_deg(y[0], y[1], y[2]));
        const Vec3 n_dom = domain_normal[static_cast<std::size_t>(ring[static_cast<std::size_t>(r)])];
        const Vec3 nx = cross(x[1] - x[0], x[2] - x[0]), ny = cross(y[1] - y[0], y[2] - y[0]);
        R.against_before += !(dot(nx, n_dom) > 0) && !(dot(nx, nq) > 0);
        R.against_after += !(dot(ny, n_dom) > 0) && !(dot(ny, nq) > 0);
      }
      return R;
    };
    for (Index j = 0; j < todo; ++j) {
      const std::size_t s = static_cast<std::size_t>(vertex(j));
      const Index v = nvc + static_cast<Index>(s);
      const Vec3 p = fine.positions[v];
      // SNAP: a vertex off the input goes onto it, at the closest input point of where it is, of
      // the ring's Lloyd target or mean, or of 8 points around it at a quarter of the ring's
      // mean edge, whichever folds no more of its faces and gives the largest smallest angle,
      // when that is kSnapAngle or more (or no lower than before); within kSnapReach mean edges.
      // Serial, in index order, against the positions as they are by then (the same on any
      // number of threads); they are few (kept vertices: 0-1.4 % of the new ones on data/).
      if (off[s]) {
        const Frame F = frame(s);
        if (F.ok) {
          Vec3 pts[11];
          pts[0] = p, pts[1] = F.c, pts[2] = F.u;
          const Vec3 e1 = normalized(std::abs(F.n.x) < 0.9 ? cross(F.n, Vec3{1, 0, 0}) : cross(F.n, Vec3{0, 1, 0}));
          const Vec3 e2 = cross(F.n, e1);
          for (int k = 0; k < kDirs; ++k) {
            const double a = 2 * kPiValue * k / kDirs;
            pts[3 + k] = p + (0.25 * F.edge) * (std::cos(a) * e1 + std::sin(a) * e2);
          }
          bool found = false;
          double best_after = 0;
          Vec3 best_q;
          double before = 180;
          for (const Vec3& x : pts) {
            Vec3 nq;
            const Vec3 q = I.closest(x, &nq);
            if (distance(p, q) > kSnapReach * F.edge) continue;
            const RingTest R = ring_test(s, v, q, nq);
            before = R.before;
            if (R.against_after > R.against_before) continue;
            if (!found || R.after > best_after) found = true, best_after = R.after, best_q = q;
          }
          if (found && (best_after >= kSnapAngle || best_after >= before)) {
            fine.positions[v] = best_q;
            off[s] = 0;
            ++moved;
            continue;
          }
        }
      }
      const int n_cand = sliver[s] ? 1 + kExtra : 1;
      int best = -1;
      double best_after = 0;
      Vec3 best_q;
      for (int k = 0; k < n_cand; ++k) {
        const std::size_t o = k == 0 ? 0 : static_cast<std::size_t>(kExtra * slot[s] + k - 1);
        if (!(k == 0 ? cand0_ok[s] : extra_ok[o])) continue;
        const Vec3 q = k == 0 ? cand0[s] : extra[o], nq = k == 0 ? cand0_n[s] : extra_n[o];
        if (p == q || distance(p, q) > F_edge[s]) continue;  // (a jump to another sheet)
        // (folded as the displacement's guard judges it: against the domain and the input)
        const RingTest R = ring_test(s, v, q, nq);
        const double before = R.before, after = R.after;
        if (R.against_after > R.against_before) continue;
        if (tip[s] && !(before < kTipSliver && after > before)) continue;  // (a tip stays, see kTip)
        if (after < before && after < kGoodAngle) continue;
        if (k >= 3 && k <= 4 && !(after > before)) continue;  // (off the input: only to open a sliver)
        if (best < 0 || after > best_after) best = k, best_after = after, best_q = q;
        if (!sliver[s]) break;
      }
      if (best >= 0) {
        fine.positions[v] = best_q;
        if (best != 3 && best != 4) off[s] = 0;  // (the other candidates are on the input)
        ++moved;
      }
    }
    accepted += moved;
    if (moved == 0 && round >= rounds - 1) break;
    if (moved == 0) round = rounds - 1;  // (the next round is the first sliver round)
  }
  return accepted;
}

std::vector<char> SurfaceReference::displace(const TriMesh& coarse, const Connectivity& coarse_conn,
                                             const std::vector<char>& coarse_crease, TriMesh& fine,
                                             DisplaceReport* report) const {
  const Index nvc = coarse.num_vertices(), nfc = coarse.num_faces();
  const Index nvf = fine.num_vertices();
  if (fine.num_faces() != 4 * nfc || nvf < nvc || coarse_conn.num_halfedges() != 3 * nfc)
    throw InvalidArgument("displace: the fine mesh is not the 1-to-4 subdivision of the coarse one");
  if (!coarse_crease.empty() && coarse_crease.size() != static_cast<std::size_t>(3 * nfc))
    throw InvalidArgument("displace: the crease flags do not match the coarse mesh's halfedges");
  const Index nnew = nvf - nvc;
  // The coarse halfedge each new vertex splits (subdivide.h's numbering).
  std::vector<Index> edge_of(static_cast<std::size_t>(nnew), kNone);
  for (Index h = 0; h < 3 * nfc; ++h) {
    const Index m = fine.faces[child_centre(he_face(h))][h % 3];
    if (m < nvc || m >= nvf) throw InvalidArgument("displace: the fine mesh does not follow subdivide's numbering");
    Index& e = edge_of[static_cast<std::size_t>(m - nvc)];
    if (e == kNone) e = h;
  }
  // Domain normals: area-weighted normals of the fine (undisplaced) faces at each new vertex.
  std::vector<Vec3> nrm(static_cast<std::size_t>(nnew));
  for (const auto& t : fine.faces) {
    const Vec3 c = cross(fine.positions[t[1]] - fine.positions[t[0]], fine.positions[t[2]] - fine.positions[t[0]]);
    for (Index v : t)
      if (v >= nvc) nrm[static_cast<std::size_t>(v - nvc)] += c;
  }
  enum : char { kRay, kClosest, kBoundary, kCrease, kKept };
  // Boundary and crease vertices stay on their curves: only the others go back to the domain.
  auto free_kind = [](char k) { return k == kRay || k == kClosest; };
  std::vector<char> kind(static_cast<std::size_t>(nnew));
  std::vector<Vec3> moved(static_cast<std::size_t>(nnew));
  const Impl& I = *impl_;
  #pragma omp parallel for schedule(dynamic, 256)
  for (Index i = 0; i < nnew; ++i) {
    const std::size_t s = static_cast<std::size_t>(i);
    const Index h = edge_of[s];
    const Vec3 p = fine.positions[nvc + i];
    Vec3 q;
    if (h == kNone) {  // (cannot happen for a subdivided mesh: every new vertex is on an edge)
      q = I.closest(p, nullptr);
      kind[s] = kClosest;
    } else {
      const Vec3 pa = coarse.positions[coarse_conn.source(h)], pb = coarse.positions[coarse_conn.target(h)];
      std::optional<Vec3> on_border;
      if (coarse_conn.opposite(h) == kNone && !I.border.empty()) on_border = I.boundary_midpoint(pa, pb);
      if (on_border) {
        q = *on_border;
        kind[s] = kBoundary;
      } else if (!coarse_crease.empty() && coarse_crease[static_cast<std::size_t>(h)] && !I.crease.empty()) {
        // The chord's midpoint, not the butterfly point: the stencil reaches across the crease
        // and pulls the point off it to one side.
        q = I.crease.closest(0.5 * (pa + pb));
        kind[s] = kCrease;
      } else {
        const Vec3 n = normalized(nrm[s]);
        std::optional<Vec3> hit;
        if (norm(n) > 0) hit = I.cast(p, n, I.opts.max_ray_factor * distance(pa, pb));
        if (hit) {
          q = *hit;
          kind[s] = kRay;
        } else {
          q = I.closest(p, nullptr);
          kind[s] = kClosest;
          // A closest point that far is on another part of the surface: keep the domain point.
          if (distance(q, p) > I.opts.max_ray_factor * distance(pa, pb)) {
            q = p;
            kind[s] = kKept;
          }
        }
      }
    }
    moved[s] = q;
  }
  // Unit normals of the fine faces at their domain (undisplaced) positions.
  std::vector<Vec3> n0(static_cast<std::size_t>(fine.num_faces()));
  #pragma omp parallel for schedule(static)
  for (Index f = 0; f < fine.num_faces(); ++f) n0[static_cast<std::size_t>(f)] = face_normal(fine, f);
  // No folds: a fine face that turned over against the domain (its normal and the undisplaced
  // face's have a negative dot product) and points against the input too (against the normal of
  // the input face nearest its centroid), or degenerates, gets its new vertices back at their
  // domain points. (Turning against the domain alone is not a fold: where the base spans a
  // funnel or a tight bend, the input itself turns away from the domain.) Jacobi rounds (every face judged on the same positions, in
  // parallel, then the flags applied in index order), so the result does not depend on the
  // order or the number of threads.
  {
    const Index nff = fine.num_faces();
    auto at = [&](Index v) { return v < nvc ? fine.positions[v] : moved[static_cast<std::size_t>(v - nvc)]; };
    std::vector<char> bad(static_cast<std::size_t>(nff), 0), revert(static_cast<std::size_t>(nnew), 0);
    for (int round = 0; round < 4; ++round) {
      #pragma omp parallel for schedule(static)
      for (Index f = 0; f < nff; ++f) {
        const auto& t = fine.faces[f];
        bad[static_cast<std::size_t>(f)] = 0;
        bool movable = false;
        for (Index v : t) movable = movable || (v >= nvc && free_kind(kind[static_cast<std::size_t>(v - nvc)]));
        if (!movable) continue;
        const Vec3 a = at(t[0]), b = at(t[1]), c = at(t[2]);
        const Vec3 n = cross(b - a, c - a);
        if (dot(n, n0[static_cast<std::size_t>(f)]) > 0) continue;
        Vec3 n_in;
        I.closest((a + b + c) / 3.0, &n_in);
        bad[static_cast<std::size_t>(f)] = !(dot(n, n_in) > 0);
      }
      std::fill(revert.begin(), revert.end(), 0);
      bool any = false;
      for (Index f = 0; f < nff; ++f) {
        if (!bad[static_cast<std::size_t>(f)]) continue;
        for (Index v : fine.faces[f])
          if (v >= nvc && free_kind(kind[static_cast<std::size_t>(v - nvc)])) revert[static_cast<std::size_t>(v - nvc)] = any = 1;
      }
      if (!any) break;
      for (Index i = 0; i < nnew; ++i)
        if (revert[static_cast<std::size_t>(i)]) {
          moved[static_cast<std::size_t>(i)] = fine.positions[nvc + i];
          kind[static_cast<std::size_t>(i)] = kKept;
        }
    }
  }
  DisplaceReport rep;
  for (Index i = 0; i < nnew; ++i) {
    const std::size_t s = static_cast<std::size_t>(i);
    rep.max_move = std::max(rep.max_move, distance(moved[s], fine.positions[nvc + i]));
    fine.positions[nvc + i] = moved[s];
    switch (kind[s]) {
      case kRay: ++rep.ray_hits; break;
      case kClosest: ++rep.closest; break;
      case kBoundary: ++rep.boundary; break;
      case kCrease: ++rep.crease; break;
      default: ++rep.kept; break;
    }
  }
  // Tangential relaxation of the interior new vertices on the input (the slivers, below).
  if (I.opts.relax_rounds > 0) {
    std::vector<char> movable(static_cast<std::size_t>(nnew));
    for (Index i = 0; i < nnew; ++i) {
      const char k = kind[static_cast<std::size_t>(i)];
      movable[static_cast<std::size_t>(i)] = k == kRay || k == kClosest ? 1 : k == kKept ? 2 : 0;
    }
    rep.relaxed = relax_new_vertices(I, fine, nvc, movable, n0, I.opts.relax_rounds);
  }
  if (report) *report = rep;
  // The fine crease halfedges: the two halves of each coarse crease edge (corner child i runs
  // v_i -> m_i on its halfedge 0; corner child i+1 runs m_i -> v_{i+1} on its halfedge 2).
  std::vector<char> fine_crease(static_cast<std::size_t>(3 * fine.num_faces()), 0);
  if (!coarse_crease.empty())
    for (Index f = 0; f < nfc; ++f)
      for (int i = 0; i < 3; ++i) {
        if (!coarse_crease[static_cast<std::size_t>(3 * f + i)]) continue;
        fine_crease[static_cast<std::size_t>(3 * child_corner(f, i))] = 1;
        fine_crease[static_cast<std::size_t>(3 * child_corner(f, (i + 1) % 3) + 2)] = 1;
      }
  return fine_crease;
}

Index SurfaceReference::flipped_faces(const TriMesh& result) const {
  const Index nf = result.num_faces();
  Index flipped = 0;
  #pragma omp parallel for schedule(static) reduction(+ : flipped)
  for (Index f = 0; f < nf; ++f) {
    const Vec3 n = face_normal(result, f);
    Vec3 n_in;
    impl_->closest(face_centroid(result, f), &n_in);
    if (!(dot(n, n_in) > 0)) ++flipped;
  }
  return flipped;
}

std::vector<Index> far_input_vertices(const SurfaceReference& reference, const TriMesh& result, double min_distance,
                                      double spacing, const std::vector<Index>& taken, Index max_count,
                                      double* max_distance, Index* flipped) {
  const TriMesh& in = reference.mesh();
  const Index nv = in.num_vertices();
  // (one query per input vertex: the accelerator only pays when they are many against the
  // result's triangles; the bunny at 1M finest faces has 1.9k input vertices)
  const TriangleSet r(result, 8 * static_cast<std::int64_t>(nv) > result.num_faces());
  std::vector<char> used(static_cast<std::size_t>(nv), 0);
  for (const auto& t : in.faces)
    for (Index v : t) used[static_cast<std::size_t>(v)] = 1;
  std::vector<double> d(static_cast<std::size_t>(nv), -1.0);
  #pragma omp parallel for schedule(static)
  for (Index v = 0; v < nv; ++v)
    if (used[static_cast<std::size_t>(v)])
      d[static_cast<std::size_t>(v)] = std::sqrt(r.tree->squared_distance(p3(in.positions[v])));
  // Local maxima over the edges of the input (u beats v when farther, or as far and lower).
  std::vector<char> is_max(static_cast<std::size_t>(nv), 1);
  auto beats = [&](Index u, Index v) {
    const double du = d[static_cast<std::size_t>(u)], dv = d[static_cast<std::size_t>(v)];
    return du > dv || (du == dv && u < v);
  };
  for (const auto& t : in.faces)
    for (int i = 0; i < 3; ++i) {
      const Index a = t[i], b = t[(i + 1) % 3];
      if (beats(a, b)) is_max[static_cast<std::size_t>(b)] = 0;
      if (beats(b, a)) is_max[static_cast<std::size_t>(a)] = 0;
    }
  std::vector<std::pair<double, Index>> scored;  // (distance, input vertex)
  for (Index v = 0; v < nv; ++v)
    if (is_max[static_cast<std::size_t>(v)] && d[static_cast<std::size_t>(v)] > min_distance)
      scored.emplace_back(d[static_cast<std::size_t>(v)], v);
  // The other way: points of the result far from the input (a face spanning a funnel, a sharp
  // lip or the two sides of a thin part, which no ray from it reaches) ask for the input
  // vertex nearest their closest input point. Each result face's centroid is measured; a
  // result vertex takes its farthest face, and local maxima over the result's edges count.
  double result_max = 0;
  {
    const Index nr = result.num_vertices(), nfr = result.num_faces();
    const auto& I = *reference.impl_;
    std::vector<double> df(static_cast<std::size_t>(nfr), 0.0);
    std::vector<Index> near_f(static_cast<std::size_t>(nfr), kNone);
    Index against = 0;
    #pragma omp parallel for schedule(static) reduction(+ : against)
    for (Index f = 0; f < nfr; ++f) {
      const Vec3 c = face_centroid(result, f);
      const auto hit = I.faces.tree->closest_point_and_primitive(p3(c));
      const Vec3 q = v3(hit.first);
      against += !(dot(face_normal(result, f), I.faces.normal[static_cast<std::size_t>(I.faces.index(hit.second))]) > 0);
      df[static_cast<std::size_t>(f)] = distance(q, c);
      if (df[static_cast<std::size_t>(f)] <= min_distance) continue;
      // (the corner of the input face nearest the closest point)
      const auto& t = I.mesh.faces[static_cast<std::size_t>(I.faces.face[static_cast<std::size_t>(I.faces.index(hit.second))])];
      Index best = kNone;
      double bd = std::numeric_limits<double>::infinity();
      for (Index v : t) {
        const double dv = distance(in.positions[v], q);
        if (dv < bd) bd = dv, best = v;
      }
      near_f[static_cast<std::size_t>(f)] = best;
    }
    if (flipped) *flipped = against;
    std::vector<double> dr(static_cast<std::size_t>(nr), -1.0);
    std::vector<Index> near_v(static_cast<std::size_t>(nr), kNone);
    for (Index f = 0; f < nfr; ++f) {
      result_max = std::max(result_max, df[static_cast<std::size_t>(f)]);
      for (Index v : result.faces[f])
        if (df[static_cast<std::size_t>(f)] > dr[static_cast<std::size_t>(v)]) {
          dr[static_cast<std::size_t>(v)] = df[static_cast<std::size_t>(f)];
          near_v[static_cast<std::size_t>(v)] = near_f[static_cast<std::size_t>(f)];
        }
    }
    std::vector<char> rmax(static_cast<std::size_t>(nr), 1);
    for (const auto& t : result.faces)
      for (int i = 0; i < 3; ++i) {
        const Index a = t[i], b = t[(i + 1) % 3];
        const double da = dr[static_cast<std::size_t>(a)], db = dr[static_cast<std::size_t>(b)];
        if (da > db || (da == db && a < b)) rmax[static_cast<std::size_t>(b)] = 0;
        if (db > da || (da == db && b < a)) rmax[static_cast<std::size_t>(a)] = 0;
      }
    for (Index v = 0; v < nr; ++v)
      if (rmax[static_cast<std::size_t>(v)] && near_v[static_cast<std::size_t>(v)] != kNone)
        scored.emplace_back(dr[static_cast<std::size_t>(v)], near_v[static_cast<std::size_t>(v)]);
  }
  if (max_distance) {
    double m = result_max;
    for (double x : d) m = std::max(m, x);
    *max_distance = m;
  }
  std::sort(scored.begin(), scored.end(), [](const auto& a, const auto& b) {
    return a.first > b.first || (a.first == b.first && a.second < b.second);
  });
  std::vector<Index> cand;
  for (const auto& s : scored) cand.push_back(s.second);
  std::vector<Index> picked;
  std::vector<Vec3> near;
  for (Index v : taken)
    if (v >= 0 && v < nv) near.push_back(in.positions[v]);
  for (Index v : cand) {
    if (static_cast<Index>(picked.size()) >= max_count) break;
    const Vec3& p = in.positions[v];
    if (std::any_of(near.begin(), near.end(), [&](const Vec3& q) { return distance(p, q) <= spacing; })) continue;
    picked.push_back(v);
    near.push_back(p);
  }
  return picked;
}

Fidelity measure_fidelity(const SurfaceReference& reference, const TriMesh& result, const FidelityOptions& opts) {
  const TriangleSet r(result);
  return fidelity_between(reference.impl_->faces, r, reference.diagonal(), opts);
}

Fidelity measure_fidelity(const TriMesh& input, const TriMesh& result, const FidelityOptions& opts) {
  const TriangleSet a(input), b(result);
  return fidelity_between(a, b, bbox_diagonal(input), opts);
}

SurfaceFit measure_surface_fit(const SurfaceReference& reference, const TriMesh& finest, const FidelityOptions& opts) {
  const auto t0 = std::chrono::steady_clock::now();
  SurfaceFit fit;
  fit.faces = finest.num_faces();
  double min_angle = 180;
  const Index nf = finest.num_faces();
  #pragma omp parallel for schedule(static) reduction(min : min_angle)
  for (Index f = 0; f < nf; ++f) {
    const auto& t = finest.faces[f];
    const Vec3 &a = finest.positions[t[0]], &b = finest.positions[t[1]], &c = finest.positions[t[2]];
    min_angle = std::min({min_angle, corner_angle_deg(a, b, c), corner_angle_deg(b, c, a), corner_angle_deg(c, a, b)});
  }
  fit.min_angle_deg = nf ? min_angle : 0;
  fit.flipped_faces = reference.flipped_faces(finest);
  fit.fidelity = measure_fidelity(reference, finest, opts);
  fit.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return fit;
}

}  // namespace surftex
