// The one translation unit of surftex that includes CGAL (see the top CMakeLists.txt).
//
// Step 1 runs CGAL's isotropic remeshing; steps 2 and 3 (remesh.h) are our own local moves on
// the same CGAL::Surface_mesh, with the input surface held in a CGAL AABB tree for projection.
// Every move checks geometry before it is made (angles, folds, how far new edges cut across
// the surface), so the steps only ever trade within the bounds of RemeshOptions.
#include "surftex/mesh/remesh.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <memory>
#include <limits>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include <CGAL/AABB_face_graph_triangle_primitive.h>
#include <CGAL/AABB_segment_primitive.h>
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/connected_components.h>
#include <CGAL/Polygon_mesh_processing/detect_features.h>
#include <CGAL/Polygon_mesh_processing/remesh.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/boost/graph/Euler_operations.h>

#include "surftex/core/error.h"
#include "surftex/mesh/decimate.h"
#include "surftex/mesh/oriented_border.h"

namespace surftex {

namespace {

namespace PMP = CGAL::Polygon_mesh_processing;
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Segment = Kernel::Segment_3;
using SM = CGAL::Surface_mesh<Point>;
using VI = SM::Vertex_index;
using HI = SM::Halfedge_index;
using EI = SM::Edge_index;
using FI = SM::Face_index;
using CreaseMap = SM::Property_map<EI, bool>;
using PinMap = SM::Property_map<VI, bool>;

using FaceTree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, CGAL::AABB_face_graph_triangle_primitive<SM>>>;
using SegmentIt = std::vector<Segment>::const_iterator;
using SegmentTree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, CGAL::AABB_segment_primitive<Kernel, SegmentIt>>>;

constexpr double kPi = 3.14159265358979323846;
constexpr const char* kCreaseProperty = "e:surftex_crease";
constexpr const char* kPinProperty = "v:surftex_pinned";  // RemeshOptions::keep_vertices
constexpr const char* kPinPointProperty = "v:surftex_pin_point";  // ... and their positions
constexpr const char* kComponentProperty = "v:surftex_component";  // ComponentTrees

// Tuning measured on the test meshes (docs/remeshing.md); not options because none of them
// needed changing between meshes.
constexpr double kPreSplit = 0.6;          // input edges are split below this x L before CGAL runs
constexpr int kCgalRelaxationSteps = 1;    // CGAL tangential relaxation steps per iteration
constexpr double kMaxDihedralDeg = 45;     // a flip may not make a dihedral sharper than this
constexpr double kOddPenalty = 1.5;        // energy of an odd interior valence in step 3
constexpr int kParityRounds = 4;
constexpr double kFaceBudget = 0.08;       // steps 2-3 keep the face count within 8 % of the target
constexpr std::int64_t kWorkingFacesPerTargetFace = 64;  // RemeshOptions::max_working_faces
// CGAL's first run starts at this multiple of the equilateral length sqrt(4 A / (sqrt(3) F)):
// its result has edges shorter than L on average, so at that length it made 8-21 % too many
// faces (the L it settled at was 1.04-1.10 times it, median 1.075, on the six shared meshes
// at 781, 3,906 and 15,625 target faces), and 17 of those 18 cases needed a second run.
constexpr double kCgalLengthFactor = 1.075;
// Boundary loops and closed crease loops shorter than this many target edge lengths keep some
// of their vertices (pin_short_loops).
constexpr double kShortLoopLengths = 8;
// ... at least this many of them (all of a loop with fewer vertices). Three made the base's
// end of a tube a triangle: teapot_unclean's spout mouth (4.9 units round, 3.2 L at 776 base
// faces) had finest faces spanning the mouth, 1.32 % of the diagonal off the input at 50k
// finest faces, K = 4; with four, 0.53 % (and 192 -> 32 flipped faces). The other shared meshes
// have no such loop (the same bases).
constexpr std::size_t kShortLoopMinPins = 4;

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

inline Vec3 vec(const Point& p) { return {p.x(), p.y(), p.z()}; }
inline Point point(const Vec3& v) { return {v.x, v.y, v.z}; }

// The smallest of the angles atan2(|u x v|, u.v) at a, b and c, in degrees. Only the angle the
// cotangents (u.v / |u x v|, compared by cross-multiplication) show to be smallest, and any other
// within 1e-9 of it, goes through atan2: the same result as taking all three (atan2 keeps the
// order of angles further apart than its rounding), at a third of the cost (atan2 was 14% of the
// remesh phase's samples).
double min_angle_deg(const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3* p[3] = {&a, &b, &c};
  double sn[3], cs[3];
  bool plain = false;
  for (int i = 0; i < 3; ++i) {
    const Vec3 u = *p[(i + 1) % 3] - *p[i], v = *p[(i + 2) % 3] - *p[i];
    sn[i] = norm(cross(u, v));
    cs[i] = dot(u, v);
    plain = plain || !(sn[i] > 0) || !std::isfinite(sn[i]) || !std::isfinite(cs[i]);
  }
  if (plain)  // a degenerate or non-finite triangle: all three
    return std::min({std::atan2(sn[0], cs[0]), std::atan2(sn[1], cs[1]), std::atan2(sn[2], cs[2])}) * 180.0 / kPi;
  // The angle at i is below the one at j when cs[i] sn[j] > cs[j] sn[i].
  int k = 0;
  for (int i = 1; i < 3; ++i)
    if (cs[i] * sn[k] > cs[k] * sn[i]) k = i;
  double best = std::atan2(sn[k], cs[k]);
  for (int j = 0; j < 3; ++j) {
    if (j == k) continue;
    const double x = cs[k] * sn[j], y = cs[j] * sn[k];
    if (x - y <= 1e-9 * (std::abs(x) + std::abs(y))) best = std::min(best, std::atan2(sn[j], cs[j]));
  }
  return best * 180.0 / kPi;
}

Vec3 tri_normal(const Vec3& a, const Vec3& b, const Vec3& c) { return normalized(cross(b - a, c - a)); }

// The input surface point met by the line through p along n (the nearer hit of the two
// directions, within max_dist), or nullopt.
std::optional<Vec3> cast_line(const FaceTree& tree, const Vec3& p, const Vec3& n, double max_dist) {
  std::optional<Vec3> best;
  double best_d = max_dist;
  for (double sign : {1.0, -1.0}) {
    const Kernel::Ray_3 ray(point(p), Kernel::Vector_3(sign * n.x, sign * n.y, sign * n.z));
    const auto hit = tree.first_intersection(ray);
    if (!hit) continue;
    if (const Point* q = boost::get<Point>(&hit->first)) {
      const double d = distance(vec(*q), p);
      if (d < best_d) {
        best_d = d;
        best = vec(*q);
      }
    }
  }
  return best;
}

// ---------------------------------------------------------------------------------------------
// Conversion.

SM to_surface_mesh(const TriMesh& m, std::vector<VI>* vertex_map = nullptr) {
  SM sm;
  std::vector<VI> map(m.num_vertices(), SM::null_vertex());
  std::vector<char> used(m.num_vertices(), 0);
  for (const auto& f : m.faces)
    for (Index v : f) used[v] = 1;
  for (Index v = 0; v < m.num_vertices(); ++v)
    if (used[v]) map[v] = sm.add_vertex(point(m.positions[v]));
  for (Index f = 0; f < m.num_faces(); ++f) {
    const auto& t = m.faces[f];
    if (sm.add_face(map[t[0]], map[t[1]], map[t[2]]) == SM::null_face())
      throw TopologyError("remesh: face " + std::to_string(f) +
                          " makes the mesh non-manifold or inconsistently oriented; load it with load_mesh, which repairs it");
  }
  if (vertex_map) *vertex_map = std::move(map);
  return sm;
}

TriMesh to_trimesh(const SM& sm) {
  TriMesh m;
  std::vector<Index> map(sm.num_vertices() + sm.number_of_removed_vertices(), kNone);
  for (VI v : sm.vertices()) {
    map[v] = m.num_vertices();
    m.positions.push_back(vec(sm.point(v)));
  }
  m.faces.reserve(sm.number_of_faces());
  for (FI f : sm.faces()) {
    const HI h = sm.halfedge(f);
    m.faces.push_back({map[sm.source(h)], map[sm.target(h)], map[sm.target(sm.next(h))]});
  }
  return m;
}

double surface_area(const SM& sm) {
  double a = 0;
  for (FI f : sm.faces()) {
    const HI h = sm.halfedge(f);
    const Vec3 p = vec(sm.point(sm.source(h))), q = vec(sm.point(sm.target(h))),
               r = vec(sm.point(sm.target(sm.next(h))));
    a += 0.5 * norm(cross(q - p, r - p));
  }
  return a;
}

// ---------------------------------------------------------------------------------------------
// Creases: sharp edges of the input (PMP::detect_sharp_edges), then two filters.
//  - Open ends are pruned, repeatedly: a crease chain that ends in the middle of the surface or
//    at a border goes. A low-polygon model or a scan has many isolated sharp edges that are
//    noise, and a loose end pins the remesh; a crease meeting a border at a shallow angle
//    leaves a wedge no triangle with angles >= the bound fits in (mech_holes: 1.8 degrees
//    with such creases kept, 26 without). What stays: closed crease loops and creases
//    between junctions of three or more creases (a box's edges).
//  - Chains shorter than min_chain_length go.
// Returns the number of crease edges kept.

// Crease edges at v.
int crease_degree(const SM& sm, const CreaseMap& crease, VI v) {
  int n = 0;
  for (HI h : sm.halfedges_around_target(sm.halfedge(v))) n += crease[sm.edge(h)];
  return n;
}

// Marks the crease edges (never a border: borders are constrained anyway) and prunes them as
// RemeshOptions::keep_sharp_creases says; returns how many stay.
Index mark_creases(SM& sm, CreaseMap crease, double angle_deg, double min_chain_length) {
  PMP::detect_sharp_edges(sm, angle_deg, crease);
  for (EI e : sm.edges())
    if (sm.is_border(e)) crease[e] = false;
  std::vector<VI> stack;
  for (VI v : sm.vertices())
    if (crease_degree(sm, crease, v) == 1) stack.push_back(v);
  while (!stack.empty()) {
    const VI v = stack.back();
    stack.pop_back();
    if (crease_degree(sm, crease, v) != 1) continue;
    for (HI h : sm.halfedges_around_target(sm.halfedge(v))) {
      if (!crease[sm.edge(h)]) continue;
      crease[sm.edge(h)] = false;
      stack.push_back(sm.source(h));
    }
  }
  // Chains = connected components of the crease edges (through shared vertices).
  std::vector<Index> parent(sm.num_vertices() + sm.number_of_removed_vertices());
  for (std::size_t i = 0; i < parent.size(); ++i) parent[i] = static_cast<Index>(i);
  auto find = [&](Index x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (EI e : sm.edges()) {
    if (!crease[e]) continue;
    const HI h = sm.halfedge(e);
    parent[find(static_cast<Index>(sm.source(h)))] = find(static_cast<Index>(sm.target(h)));
  }
  std::unordered_map<Index, double> chain_length;
  for (EI e : sm.edges()) {
    if (!crease[e]) continue;
    const HI h = sm.halfedge(e);
    chain_length[find(static_cast<Index>(sm.source(h)))] +=
        distance(vec(sm.point(sm.source(h))), vec(sm.point(sm.target(h))));
  }
  Index kept = 0;
  for (EI e : sm.edges()) {
    if (!crease[e]) continue;
    const HI h = sm.halfedge(e);
    if (chain_length[find(static_cast<Index>(sm.source(h)))] < min_chain_length)
      crease[e] = false;
    else
      ++kept;
  }
  return kept;
}

// ---------------------------------------------------------------------------------------------
// Projection for CGAL's remesher: along the vertex normal of the mesh being remeshed, else the
// closest point. The closest point of a vertex that relaxation moved off a tightly curved
// part lies elsewhere on the surface; along the normal it comes back where it belongs
// (bunny at 2000 faces: smallest angle after CGAL 15 degrees with closest points, 35 with this).

// Projection onto the vertex's own part of the input. An input of several components (each
// remeshed on its own: remesh_to_base keeps the number of components) can have parts side by
// side: teapot_unclean's lid sits half a unit inside the body's lip, and the body's vertices
// next to the lip were projected onto the lid (relaxation moved them over it, the nearer hit
// along the normal was the lid's top): base faces of the body lay on the lid, turned against
// it (2,300 of 48,500 finest faces flipped). With more than one component each gets its own
// tree, and each vertex of the mesh being remeshed carries its component (kComponentProperty;
// a vertex CGAL's splits made takes the one of a neighbour that has one).
struct ComponentTrees {
  std::vector<std::unique_ptr<FaceTree>> trees;  // one per component of src (none for one component)
  std::vector<std::vector<FI>> faces;            // the faces of each tree
  ComponentTrees(SM& src) {
    // (CGAL's edge-connected face components; a Surface_mesh vertex's faces are one fan, so a
    // vertex takes the component of any of its faces)
    auto fcomp = src.add_property_map<FI, std::size_t>("f:surftex_component", 0).first;
    const int n = static_cast<int>(PMP::connected_components(src, fcomp));
    auto comp = src.add_property_map<VI, int>(kComponentProperty, -1).first;
    for (VI v : src.vertices())
      if (!src.is_isolated(v)) {
        const HI h = src.is_border(src.halfedge(v)) ? src.opposite(src.halfedge(v)) : src.halfedge(v);
        comp[v] = static_cast<int>(fcomp[src.face(h)]);
      }
    src.remove_property_map(fcomp);
    if (n <= 1) return;
    faces.resize(static_cast<std::size_t>(n));
    for (FI f : src.faces()) faces[static_cast<std::size_t>(comp[src.target(src.halfedge(f))])].push_back(f);
    for (const auto& fs : faces) {
      trees.push_back(std::make_unique<FaceTree>(fs.cbegin(), fs.cend(), src));
      trees.back()->accelerate_distance_queries();
    }
  }
  // The component of v in `mesh` (a copy of src, remeshed), -1 for one component or none known.
  int component(const SM& mesh, VI v) const {
    if (trees.empty()) return -1;
    const auto pm = mesh.property_map<VI, int>(kComponentProperty);
    if (!pm.second) return -1;
    auto comp = pm.first;
    int c = comp[v];
    if (c < 0) {  // (a vertex CGAL made: the component of a vertex next to it, breadth first)
      std::vector<VI> front{v}, next;
      for (int depth = 0; depth < 16 && c < 0 && !front.empty(); ++depth) {
        next.clear();
        for (VI w : front) {
          for (VI u : mesh.vertices_around_target(mesh.halfedge(w))) {
            if (comp[u] >= 0) {
              c = comp[u];
              break;
            }
            next.push_back(u);
          }
          if (c >= 0) break;
        }
        front.swap(next);
      }
      if (c >= 0) comp[v] = c;
    }
    return c;
  }
  // The tree of v's component, or `all`.
  const FaceTree& of(const SM& mesh, VI v, const FaceTree& all) const {
    const int c = component(mesh, v);
    return c < 0 ? all : *trees[static_cast<std::size_t>(c)];
  }
};

struct NormalProjection {
  const SM* mesh = nullptr;
  const FaceTree* tree = nullptr;
  double max_dist = 0;
  const ComponentTrees* parts = nullptr;

  Point operator()(VI v) const {
    const FaceTree& t = parts ? parts->of(*mesh, v, *tree) : *tree;
    const Vec3 p = vec(mesh->point(v));
    Vec3 n;
    for (HI h : mesh->halfedges_around_target(mesh->halfedge(v))) {
      if (mesh->is_border(h)) continue;
      const Vec3 a = vec(mesh->point(mesh->source(h))), c = vec(mesh->point(mesh->target(mesh->next(h))));
      n += cross(p - a, c - p);
    }
    if (norm(n) > 0)
      if (const auto q = cast_line(t, p, normalized(n), max_dist)) return point(*q);
    return t.closest_point(point(p));
  }
};

// ---------------------------------------------------------------------------------------------
// Steps 2 and 3: local moves on the CGAL mesh.
//
// Valence energy: sum over vertices of (valence - optimal)^2, optimal 6 inside and 4 on a
// border, plus odd_penalty for each interior vertex of odd valence (step 3 only). Moves:
//  - valence flip: an edge flip that lowers the energy (or keeps it and raises the smaller
//    angle), a move of Alliez et al. and of CGAL's own remesher;
//  - look-ahead: a flip that keeps the energy (it moves a 5-7 pair one edge along) followed
//    by a flip next to it, when the two together lower it. Most of the gain over CGAL's
//    result comes from here: single flips stop at pairs of 5-7 pairs one step apart;
//  - valence collapse / split: an edge collapse (new valence v_p + v_q - 4, the two apexes
//    lose one) or an edge split (new vertex of valence 4, the apexes gain one) that lowers the
//    energy, within the face-count budget; with the odd penalty a split of an edge whose two
//    apexes are odd makes both even;
//  - tangential smoothing: each free vertex moves to the area-weighted mean of its faces'
//    centroids (a discrete Lloyd step) in its tangent plane, then onto the input;
//  - repair of faces with an angle below the bound: flip the longest edge, collapse the
//    shortest or split the longest, whichever makes the neighbourhood's smallest angle larger.
// No move creates an angle below min_angle_bound_deg unless the angles it replaces were
// smaller, folds a face, or makes an edge cut across the surface more than kMaxDeviation L.

struct RegularizeParams {
  double min_angle_bound_deg = 25;
  double target_length = 0;       // L
  bool slide_constrained = true;  // vertices inside a border or crease chain slide along it
  bool freeze_boundary = false;   // border vertices neither move nor go away
};

class Regularizer {
 public:
  static constexpr double kMaxDeviation = 0.2;  // chord midpoint off the surface, in units of L
  static constexpr double kMergeLength = 0.25;  // constrained vertices closer than this x L may merge

  Regularizer(SM& mesh, const SM& src, const FaceTree& tree, CreaseMap crease, const RegularizeParams& params)
      : m_(mesh), src_(src), tree_(tree), crease_(crease), params_(params) {
    if (auto pm = mesh.property_map<VI, bool>(kPinProperty); pm.second) pinned_ = pm.first;
    const auto src_crease = src.property_map<EI, bool>(kCreaseProperty).first;
    for (EI e : src.edges()) {
      if (src.is_border(e) || src_crease[e]) {
        const HI h = src.halfedge(e);
        segments_.emplace_back(src.point(src.source(h)), src.point(src.target(h)));
      }
    }
    if (!segments_.empty()) {
      segment_tree_.emplace(segments_.cbegin(), segments_.cend());
      segment_tree_->accelerate_distance_queries();
    }
  }

  Index flips = 0, splits = 0, collapses = 0;

  // ---- flips ------------------------------------------------------------------------------

  Index valence_flip_passes(double odd_penalty, bool allow_equal, int max_passes) {
    Index total = 0;
    for (int pass = 0; pass < max_passes; ++pass) {
      Index n = 0;
      for (EI e : m_.edges()) n += try_valence_flip(m_.halfedge(e), odd_penalty, allow_equal);
      total += n;
      if (n == 0) break;
    }
    return total;
  }

  Index lookahead_passes(double odd_penalty, int max_passes) {
    Index total = 0;
    for (int pass = 0; pass < max_passes; ++pass) {
      Index n = 0;
      for (EI e : m_.edges()) {
        n += try_valence_flip(m_.halfedge(e), odd_penalty, false);
        n += try_lookahead(m_.halfedge(e), odd_penalty);
      }
      total += n;
      if (n == 0) break;
    }
    return total;
  }

  // ---- valence-driven collapses and splits ------------------------------------------------

  // One pass over all edges; *face_change (+2 per split, -2 per collapse) stays in [lo, hi].
  Index topology_pass(double odd_penalty, Index* face_change, Index lo, Index hi) {
    Index n = 0;
    std::vector<EI> edges(m_.edges().begin(), m_.edges().end());
    for (EI e : edges) {
      if (m_.is_removed(e)) continue;
      const HI h = m_.halfedge(e);
      if (*face_change - 2 >= lo && try_valence_collapse(h, odd_penalty)) {
        *face_change -= 2;
        ++n;
      } else if (*face_change + 2 <= hi && !m_.is_border(e) && try_valence_split(h, odd_penalty, 0.8)) {
        *face_change += 2;
        ++n;
      }
    }
    return n;
  }

  // Step 3: splits of edges whose two apexes are odd interior vertices, at any length.
  Index parity_split_pass(double odd_penalty, Index* face_change, Index hi) {
    Index n = 0;
    std::vector<EI> edges(m_.edges().begin(), m_.edges().end());
    for (EI e : edges) {
      if (*face_change + 2 > hi) break;
      if (m_.is_removed(e) || m_.is_border(e)) continue;
      const HI h = m_.halfedge(e);
      const VI c = m_.target(m_.next(h)), d = m_.target(m_.next(m_.opposite(h)));
      if (is_boundary(c) || is_boundary(d) || valence(c) % 2 == 0 || valence(d) % 2 == 0) continue;
      if (try_valence_split(h, odd_penalty, 0.0)) {
        *face_change += 2;
        ++n;
      }
    }
    return n;
  }

  // ---- smoothing --------------------------------------------------------------------------

  // Gauss-Seidel sweeps. A free vertex moves to its Lloyd target in its tangent plane, then
  // onto the input; a vertex inside a border or crease chain moves halfway to the midpoint of
  // its two chain neighbours, then onto the input's border and crease segments; corners stay.
  // A move that would fold a face, jump to another part of the surface or make the vertex's
  // worst angle worse and below the bound is halved, then dropped.
  void smooth(int steps) {
    for (int step = 0; step < steps; ++step) {
      for (VI v : m_.vertices()) {
        const int cdeg = constrained_degree(v);
        const Vec3 p = pos(v);
        std::optional<Vec3> target;
        bool on_chain = false;
        if (cdeg == 0) {
          target = lloyd_target(v);
        } else if (cdeg == 2 && params_.slide_constrained && !(params_.freeze_boundary && is_boundary(v))) {
          Vec3 sum;
          for (HI h : m_.halfedges_around_target(m_.halfedge(v)))
            if (constrained(m_.edge(h))) sum += pos(m_.source(h));
          target = 0.5 * (p + 0.5 * sum);
          on_chain = true;
        }
        if (!target) continue;
        const double old_min = ring_min_angle(v, p);
        for (int attempt = 0; attempt < 2; ++attempt) {
          const Vec3 t = attempt == 0 ? *target : 0.5 * (p + *target);
          const Vec3 q = on_chain ? project_constraint(t) : project_surface(t);
          if (distance(q, t) > 0.5 * params_.target_length) continue;  // jumped to another sheet
          const double new_min = ring_min_angle(v, q);
          if (new_min >= 0 && new_min >= std::min(old_min, params_.min_angle_bound_deg)) {
            m_.point(v) = point(q);
            break;
          }
        }
      }
    }
  }

  // ---- repair -----------------------------------------------------------------------------

  Index fix_bad_faces(double bound, int max_passes) {
    Index total = 0;
    for (int pass = 0; pass < max_passes; ++pass) {
      Index n = 0;
      std::vector<FI> bad;
      for (FI f : m_.faces())
        if (face_min_angle(f) < bound) bad.push_back(f);
      for (FI f : bad) {
        if (m_.is_removed(f) || face_min_angle(f) >= bound) continue;
        HI shortest = m_.halfedge(f), longest = shortest;
        double lmin = std::numeric_limits<double>::infinity(), lmax = 0;
        for (HI g : m_.halfedges_around_face(m_.halfedge(f))) {
          const double l = distance(pos(m_.source(g)), pos(m_.target(g)));
          if (l < lmin) {
            lmin = l;
            shortest = g;
          }
          if (l > lmax) {
            lmax = l;
            longest = g;
          }
        }
        const double worst = face_min_angle(f);
        if (!m_.is_border(m_.opposite(longest)) && try_angle_flip(longest)) {
          ++n;
          continue;
        }
        if (try_collapse(shortest, worst) || try_refine(longest, worst)) ++n;
      }
      total += n;
      if (n == 0) break;
    }
    return total;
  }

 private:
  SM& m_;
  const SM& src_;
  const FaceTree& tree_;
  CreaseMap crease_;
  std::optional<PinMap> pinned_;  // RemeshOptions::keep_vertices: like a corner, never moved or removed
  RegularizeParams params_;
  std::vector<Segment> segments_;
  std::optional<SegmentTree> segment_tree_;
  // No border at all: no move here makes one (flips, splits and collapses of interior edges
  // keep a closed mesh closed), so no vertex is on a border. Saves Surface_mesh::is_border(v),
  // which walks every halfedge around an interior vertex (energy() asks it 8 times per flip
  // considered).
  const bool closed_ = CGAL::is_closed(m_);

  // ---- queries ----------------------------------------------------------------------------

  bool constrained(EI e) const { return m_.is_border(e) || crease_[e]; }
  bool is_pinned(VI v) const { return pinned_ && (*pinned_)[v]; }
  // (A pinned vertex counts as a corner of three chains: smoothing leaves it, a collapse keeps it.)
  int constrained_degree(VI v) const {
    int n = is_pinned(v) ? 3 : 0;
    for (HI h : m_.halfedges_around_target(m_.halfedge(v))) n += constrained(m_.edge(h));
    return n;
  }
  bool is_boundary(VI v) const { return !closed_ && m_.is_border(v); }
  int valence(VI v) const { return static_cast<int>(m_.degree(v)); }
  Vec3 pos(VI v) const { return vec(m_.point(v)); }

  double energy(VI v, int n, double odd_penalty) const {
    const double d = n - (is_boundary(v) ? 4 : 6);
    double e = d * d;
    if (!is_boundary(v) && (n % 2) != 0) e += odd_penalty;
    return e;
  }

  double face_min_angle(FI f) const {
    const HI h = m_.halfedge(f);
    return min_angle_deg(pos(m_.source(h)), pos(m_.target(h)), pos(m_.target(m_.next(h))));
  }

  Vec3 vertex_normal(VI v) const {
    Vec3 n;
    for (HI h : m_.halfedges_around_target(m_.halfedge(v))) {
      if (m_.is_border(h)) continue;
      const Vec3 p = pos(m_.source(h)), q = pos(m_.target(h)), r = pos(m_.target(m_.next(h)));
      n += cross(q - p, r - p);
    }
    return normalized(n);
  }

  Vec3 project_surface(const Vec3& p) const { return vec(tree_.closest_point(point(p))); }
  Vec3 project_constraint(const Vec3& p) const {
    return segment_tree_ ? vec(segment_tree_->closest_point(point(p))) : p;
  }

  // How far the midpoint of segment p-q lies from the input surface, in units of L.
  double chord_deviation(const Vec3& p, const Vec3& q) const {
    const Vec3 mid = 0.5 * (p + q);
    return distance(project_surface(mid), mid) / params_.target_length;
  }

  // Where a new vertex on the edge of h goes: its midpoint moved onto the surface along the
  // mean normal of its faces; when that still cuts across the surface (a chord over a tight
  // bend), the middle of the shortest path between its ends along the input's edges.
  Vec3 edge_point(HI h) const {
    const Vec3 pa = pos(m_.source(h)), pb = pos(m_.target(h));
    Vec3 n;
    for (HI g : {h, m_.opposite(h)})
      if (!m_.is_border(g)) n += tri_normal(pos(m_.source(g)), pos(m_.target(g)), pos(m_.target(m_.next(g))));
    const Vec3 mid = 0.5 * (pa + pb);
    std::optional<Vec3> x;
    if (norm(n) > 0) x = cast_line(tree_, mid, normalized(n), distance(pa, pb));
    if (!x) x = project_surface(mid);
    if (distance(*x, mid) <= kMaxDeviation * params_.target_length) return *x;
    if (const auto g = geodesic_midpoint(pa, pb)) return *g;
    return *x;
  }

  // Nearest input vertex to p (a corner of the closest input face).
  VI nearest_src_vertex(const Vec3& p) const {
    const auto hit = tree_.closest_point_and_primitive(point(p));
    const FI f = hit.second;
    VI best = SM::null_vertex();
    double best_d = std::numeric_limits<double>::infinity();
    for (VI v : src_.vertices_around_face(src_.halfedge(f))) {
      const double d = distance(vec(src_.point(v)), p);
      if (d < best_d) {
        best_d = d;
        best = v;
      }
    }
    return best;
  }

  // The point halfway along the shortest input-edge path from near a to near b (Dijkstra,
  // given up beyond 4 |ab|); nullopt when there is none.
  std::optional<Vec3> geodesic_midpoint(const Vec3& a, const Vec3& b) const {
    const VI va = nearest_src_vertex(a), vb = nearest_src_vertex(b);
    if (va == vb) return std::nullopt;
    const double limit = 4.0 * distance(a, b);
    std::unordered_map<std::uint32_t, std::pair<double, VI>> best;  // vertex -> (distance, previous)
    using Item = std::pair<double, std::uint32_t>;
    std::vector<Item> heap;
    auto push = [&](double d, VI v) {
      heap.emplace_back(d, static_cast<std::uint32_t>(v));
      std::push_heap(heap.begin(), heap.end(), std::greater<Item>());
    };
    best[static_cast<std::uint32_t>(va)] = {0.0, SM::null_vertex()};
    push(0.0, va);
    bool found = false;
    while (!heap.empty()) {
      std::pop_heap(heap.begin(), heap.end(), std::greater<Item>());
      const auto [d, vi] = heap.back();
      heap.pop_back();
      const VI v(vi);
      if (d > best[vi].first) continue;
      if (v == vb) {
        found = true;
        break;
      }
      if (d > limit) break;
      for (HI g : src_.halfedges_around_target(src_.halfedge(v))) {
        const VI u = src_.source(g);
        const double du = d + distance(vec(src_.point(u)), vec(src_.point(v)));
        auto it = best.find(static_cast<std::uint32_t>(u));
        if (it == best.end() || du < it->second.first) {
          best[static_cast<std::uint32_t>(u)] = {du, v};
          push(du, u);
        }
      }
    }
    if (!found) return std::nullopt;
    const double half = 0.5 * best[static_cast<std::uint32_t>(vb)].first;
    for (VI v = vb; v != va;) {
      const auto [dv, prev] = best[static_cast<std::uint32_t>(v)];
      const double dp = best[static_cast<std::uint32_t>(prev)].first;
      if (dp <= half) {
        const double t = dv > dp ? (half - dp) / (dv - dp) : 0.0;
        return vec(src_.point(prev)) + t * (vec(src_.point(v)) - vec(src_.point(prev)));
      }
      v = prev;
    }
    return std::nullopt;
  }

  // Smallest angle of v's faces with v at p, or -1 when a face would fold over (its normal
  // turns by more than 60 degrees) or degenerate.
  double ring_min_angle(VI v, const Vec3& p) const {
    double worst = 180;
    const Vec3 pv = pos(v);
    for (HI h : m_.halfedges_around_target(m_.halfedge(v))) {
      if (m_.is_border(h)) continue;
      const Vec3 pu = pos(m_.source(h)), pw = pos(m_.target(m_.next(h)));
      const Vec3 n_old = tri_normal(pu, pv, pw), n_new = tri_normal(pu, p, pw);
      if (norm(n_new) == 0 || dot(n_old, n_new) < 0.5) return -1;
      worst = std::min(worst, min_angle_deg(pu, p, pw));
    }
    return worst;
  }

  // Area-weighted mean of the centroids of v's faces, moved into v's tangent plane. (The
  // centroid of the Voronoi cell and the area-weighted mean of circumcentres (ODT) were
  // measured too: no better valences, worse edge-length spread for the Voronoi one.)
  std::optional<Vec3> lloyd_target(VI v) const {
    const Vec3 p = pos(v);
    Vec3 sum;
    double wsum = 0;
    for (HI h : m_.halfedges_around_target(m_.halfedge(v))) {
      if (m_.is_border(h)) continue;
      const Vec3 q = pos(m_.source(h)), r = pos(m_.target(m_.next(h)));
      const double w = 0.5 * norm(cross(q - p, r - p));
      sum += w * (p + q + r) / 3.0;
      wsum += w;
    }
    if (!(wsum > 0)) return std::nullopt;
    const Vec3 n = vertex_normal(v);
    Vec3 delta = sum / wsum - p;
    delta -= dot(delta, n) * n;
    return p + delta;
  }

  // Flip of the edge of h (a -> b, apex c on h's side, d across): is it allowed at all
  // (unconstrained, no existing edge c-d, valences stay >= 4 inside / 3 on a border, no new
  // dihedral sharper than kMaxDihedralDeg or than the old one, no fold), its smallest angle
  // before and after, and its change of energy.
  struct FlipCase {
    bool possible = false;
    double old_min = 0, new_min = 0, delta = 0;
  };
  FlipCase flip_case(HI h, double odd_penalty) const {
    FlipCase fc;
    if (constrained(m_.edge(h))) return fc;
    const HI o = m_.opposite(h);
    const VI a = m_.source(h), b = m_.target(h);
    const VI c = m_.target(m_.next(h)), d = m_.target(m_.next(o));
    if (c == d || m_.halfedge(c, d) != SM::null_halfedge()) return fc;
    const int va = valence(a), vb = valence(b), vc = valence(c), vd = valence(d);
    if (va - 1 < (is_boundary(a) ? 3 : 4) || vb - 1 < (is_boundary(b) ? 3 : 4)) return fc;
    const Vec3 pa = pos(a), pb = pos(b), pc = pos(c), pd = pos(d);
    const Vec3 n1 = tri_normal(pa, pb, pc), n2 = tri_normal(pb, pa, pd);
    const Vec3 n3 = tri_normal(pa, pd, pc), n4 = tri_normal(pb, pc, pd);
    if (norm(n3) == 0 || norm(n4) == 0) return fc;
    const double cos_bound = std::cos(kMaxDihedralDeg * kPi / 180.0);
    if (dot(n3, n4) < std::min(dot(n1, n2), cos_bound)) return fc;
    const Vec3 navg = normalized(n1 + n2);
    if (dot(n3, navg) < 0.5 || dot(n4, navg) < 0.5) return fc;
    fc.possible = true;
    fc.old_min = std::min(min_angle_deg(pa, pb, pc), min_angle_deg(pb, pa, pd));
    fc.new_min = std::min(min_angle_deg(pa, pd, pc), min_angle_deg(pb, pc, pd));
    fc.delta = energy(a, va - 1, odd_penalty) - energy(a, va, odd_penalty) + energy(b, vb - 1, odd_penalty) -
               energy(b, vb, odd_penalty) + energy(c, vc + 1, odd_penalty) - energy(c, vc, odd_penalty) +
               energy(d, vd + 1, odd_penalty) - energy(d, vd, odd_penalty);
    return fc;
  }

  // A flip must not make the mesh cut across the surface more than it did.
  bool flip_keeps_surface(HI h) const {
    const Vec3 pa = pos(m_.source(h)), pb = pos(m_.target(h));
    const Vec3 pc = pos(m_.target(m_.next(h))), pd = pos(m_.target(m_.next(m_.opposite(h))));
    const double dev_new = chord_deviation(pc, pd);
    return dev_new <= kMaxDeviation || dev_new <= chord_deviation(pa, pb);
  }

  bool angles_ok(const FlipCase& fc) const {
    return fc.new_min >= std::min(params_.min_angle_bound_deg, fc.old_min);
  }

  bool try_valence_flip(HI h, double odd_penalty, bool allow_equal) {
    const FlipCase fc = flip_case(h, odd_penalty);
    if (!fc.possible || fc.delta > 0) return false;
    if (fc.delta == 0 && !(allow_equal && fc.new_min > fc.old_min + 1e-6)) return false;
    if (!angles_ok(fc) || !flip_keeps_surface(h)) return false;
    CGAL::Euler::flip_edge(h, m_);
    ++flips;
    return true;
  }

  // Angle-driven (Delaunay-like) flip for the repair: raises the smaller angle, whatever the
  // valences.
  bool try_angle_flip(HI h) {
    const FlipCase fc = flip_case(h, 0.0);
    if (!fc.possible || fc.new_min <= fc.old_min + 1e-6 || !flip_keeps_surface(h)) return false;
    CGAL::Euler::flip_edge(h, m_);
    ++flips;
    return true;
  }

  bool try_lookahead(HI h, double odd_penalty) {
    const FlipCase fc = flip_case(h, odd_penalty);
    if (!fc.possible || fc.delta != 0 || !angles_ok(fc) || !flip_keeps_surface(h)) return false;
    const VI quad[4] = {m_.source(h), m_.target(h), m_.target(m_.next(h)), m_.target(m_.next(m_.opposite(h)))};
    CGAL::Euler::flip_edge(h, m_);
    const EI first = m_.edge(h);
    HI best = SM::null_halfedge();
    double best_delta = 0;
    for (VI v : quad) {
      for (HI g : m_.halfedges_around_target(m_.halfedge(v))) {
        if (m_.edge(g) == first) continue;
        const FlipCase fc2 = flip_case(g, odd_penalty);
        if (!fc2.possible || fc2.delta >= best_delta || !angles_ok(fc2) || !flip_keeps_surface(g)) continue;
        best = g;
        best_delta = fc2.delta;
      }
    }
    if (best == SM::null_halfedge()) {
      CGAL::Euler::flip_edge(h, m_);  // flipping the new edge gives back the old one
      return false;
    }
    CGAL::Euler::flip_edge(best, m_);
    flips += 2;
    return true;
  }

  // Would the edges from x to `ends` (replacing the edges around p and q) keep to the surface
  // as well as the old ones did, and to length <= max_len L (or the old longest)?
  bool edges_keep_surface(VI p, VI q, const Vec3& x, const std::vector<Vec3>& ends, double max_len) const {
    double old_dev = kMaxDeviation, old_len = max_len * params_.target_length;
    for (VI v : {p, q})
      for (HI g : m_.halfedges_around_target(m_.halfedge(v))) {
        const Vec3 a = pos(m_.source(g)), b = pos(v);
        old_dev = std::max(old_dev, chord_deviation(a, b));
        old_len = std::max(old_len, distance(a, b));
      }
    for (const Vec3& u : ends) {
      if (distance(u, x) > old_len) return false;
      if (chord_deviation(u, x) > old_dev + 0.05) return false;
    }
    return true;
  }

  int border_loop_length(HI border_h) const {
    int n = 0;
    for (HI g = border_h;;) {
      ++n;
      g = m_.next(g);
      if (g == border_h || n > 1000000) break;
    }
    return n;
  }

  // Collapse for the repair, when the faces around end up better than `worst_before`. Where
  // the point goes: the projected midpoint for two free vertices; the constrained endpoint
  // when only one is on a border or crease; along the chain when the edge itself is
  // constrained and one endpoint is inside its chain (it disappears into the other); for two
  // constrained vertices closer than kMergeLength L, where the more constrained one is.
  // Crease flags of the surviving edges are kept.
  bool try_collapse(HI h, double worst_before) {
    VI p = m_.source(h), q = m_.target(h);
    const EI e = m_.edge(h);
    int cp = constrained_degree(p), cq = constrained_degree(q);
    const bool edge_constrained = constrained(e);
    const bool freeze = params_.freeze_boundary;
    Vec3 x;
    if (cp == 0 && cq == 0) {
      x = project_surface(0.5 * (pos(p) + pos(q)));
    } else if (cp == 0 || cq == 0) {
      if (edge_constrained) return false;
      x = cp > 0 ? pos(p) : pos(q);
    } else if (is_pinned(p) || is_pinned(q)) {
      return false;
    } else if (distance(pos(p), pos(q)) < kMergeLength * params_.target_length &&
               !(is_boundary(p) && is_boundary(q) && (freeze || !m_.is_border(e)))) {
      const int rank_p = (is_boundary(p) ? 100 : 0) + cp, rank_q = (is_boundary(q) ? 100 : 0) + cq;
      x = rank_p > rank_q ? pos(p) : rank_q > rank_p ? pos(q) : project_constraint(0.5 * (pos(p) + pos(q)));
      if (m_.is_border(e) && border_loop_length(m_.is_border(h) ? h : m_.opposite(h)) < 5) return false;
    } else {
      if (!edge_constrained || (cp != 2 && cq != 2)) return false;
      if (cp != 2) {
        std::swap(p, q);
        std::swap(cp, cq);
      }
      if (freeze && is_boundary(p)) return false;
      x = cq == 2 && !(freeze && is_boundary(q)) ? project_constraint(0.5 * (pos(p) + pos(q))) : pos(q);
      if (m_.is_border(e) && border_loop_length(m_.is_border(h) ? h : m_.opposite(h)) < 5) return false;
    }
    if (!CGAL::Euler::does_satisfy_link_condition(e, m_)) return false;
    const HI o = m_.opposite(h);
    int new_valence = valence(p) + valence(q) - 2;
    for (HI side : {h, o}) {
      if (m_.is_border(side)) continue;
      --new_valence;
      const VI apex = m_.target(m_.next(side));
      if (valence(apex) - 1 < (is_boundary(apex) ? 3 : 4)) return false;
    }
    if (new_valence < (is_boundary(p) || is_boundary(q) ? 3 : 4)) return false;
    double worst = 180;
    std::vector<Vec3> ends;
    const FI f1 = m_.face(h), f2 = m_.face(o);
    const Vec3 region_normal = normalized(vertex_normal(p) + vertex_normal(q));
    for (VI v : {p, q}) {
      for (HI g : m_.halfedges_around_target(m_.halfedge(v))) {
        if (m_.is_border(g)) continue;
        const FI f = m_.face(g);
        if (f == f1 || f == f2) continue;
        const VI u = m_.source(g), w = m_.target(m_.next(g));
        const Vec3 pu = (u == p || u == q) ? x : pos(u);
        const Vec3 pw = (w == p || w == q) ? x : pos(w);
        // A sliver's own normal says little: compare with the neighbourhood's instead.
        const bool sliver = min_angle_deg(pos(u), pos(v), pos(w)) < 10;
        const Vec3 n_old = sliver ? region_normal : tri_normal(pos(u), pos(v), pos(w));
        const Vec3 n_new = tri_normal(pu, x, pw);
        if (norm(n_new) == 0 || dot(n_old, n_new) < (sliver ? 0.0 : 0.3)) return false;
        worst = std::min(worst, min_angle_deg(pu, x, pw));
        if (u != p && u != q) ends.push_back(pu);
      }
    }
    if (worst <= worst_before || !edges_keep_surface(p, q, x, ends, 1.5)) return false;
    collapse(e, x);
    return true;
  }

  void collapse(EI e, const Vec3& x) {
    const HI h = m_.halfedge(e);
    const VI p = m_.source(h), q = m_.target(h);
    std::vector<VI> crease_ends;
    for (VI v : {p, q})
      for (HI g : m_.halfedges_around_target(m_.halfedge(v)))
        if (crease_[m_.edge(g)] && m_.source(g) != p && m_.source(g) != q) crease_ends.push_back(m_.source(g));
    const bool pin = is_pinned(p) || is_pinned(q);
    const VI kept = CGAL::Euler::collapse_edge(e, m_);
    m_.point(kept) = point(x);
    if (pin) (*pinned_)[kept] = true;  // (x is the pinned vertex's position: try_collapse)
    for (VI u : crease_ends) {
      const HI g = m_.halfedge(kept, u);
      if (g != SM::null_halfedge()) crease_[m_.edge(g)] = true;
    }
    ++collapses;
  }

  // Split for the repair: the longest edge of a bad face (unconstrained, longer than L) when
  // the four faces made are better than `worst_before`.
  bool try_refine(HI h, double worst_before) {
    if (constrained(m_.edge(h)) || m_.is_border(m_.opposite(h))) return false;
    const VI a = m_.source(h), b = m_.target(h);
    const VI c = m_.target(m_.next(h)), d = m_.target(m_.next(m_.opposite(h)));
    const Vec3 pa = pos(a), pb = pos(b), pc = pos(c), pd = pos(d);
    if (distance(pa, pb) < params_.target_length) return false;
    const Vec3 mid = edge_point(h);
    const double new_min = std::min({min_angle_deg(pa, mid, pc), min_angle_deg(mid, pb, pc),
                                     min_angle_deg(pb, mid, pd), min_angle_deg(mid, pa, pd)});
    if (new_min <= worst_before) return false;
    split(h, mid);
    return true;
  }

  // Splits the edge of h at x; both faces become two.
  void split(HI h, const Vec3& x) {
    const HI hnew = CGAL::Euler::split_edge(h, m_);  // hnew: source -> new vertex, then h
    m_.point(m_.target(hnew)) = point(x);
    if (!m_.is_border(h)) CGAL::Euler::split_face(hnew, m_.next(h), m_);
    const HI o = m_.opposite(h), onew = m_.opposite(hnew);
    if (!m_.is_border(o)) CGAL::Euler::split_face(o, m_.next(onew), m_);
    ++splits;
  }

  bool try_valence_collapse(HI h, double odd_penalty) {
    const VI p = m_.source(h), q = m_.target(h);
    if (is_boundary(p) || is_boundary(q) || m_.is_border(m_.edge(h))) return false;
    if (constrained_degree(p) > 0 || constrained_degree(q) > 0) return false;
    const VI c = m_.target(m_.next(h)), d = m_.target(m_.next(m_.opposite(h)));
    const int vp = valence(p), vq = valence(q), vc = valence(c), vd = valence(d);
    const int vn = vp + vq - 4;
    if (vn < 4 || vc - 1 < (is_boundary(c) ? 3 : 4) || vd - 1 < (is_boundary(d) ? 3 : 4)) return false;
    const double delta = energy(p, vn, odd_penalty) - energy(p, vp, odd_penalty) - energy(q, vq, odd_penalty) +
                         energy(c, vc - 1, odd_penalty) - energy(c, vc, odd_penalty) + energy(d, vd - 1, odd_penalty) -
                         energy(d, vd, odd_penalty);
    if (delta >= 0) return false;
    const EI e = m_.edge(h);
    if (!CGAL::Euler::does_satisfy_link_condition(e, m_)) return false;
    const Vec3 x = project_surface(0.5 * (pos(p) + pos(q)));
    double worst_old = 180, worst_new = 180;
    std::vector<Vec3> ends;
    for (VI v : {p, q}) {
      for (HI g : m_.halfedges_around_target(m_.halfedge(v))) {
        const FI f = m_.face(g);
        worst_old = std::min(worst_old, face_min_angle(f));
        if (f == m_.face(h) || f == m_.face(m_.opposite(h))) continue;
        const VI u = m_.source(g), w = m_.target(m_.next(g));
        const Vec3 pu = (u == p || u == q) ? x : pos(u);
        const Vec3 pw = (w == p || w == q) ? x : pos(w);
        if (u != p && u != q) ends.push_back(pu);
        const Vec3 n_old = tri_normal(pos(u), pos(v), pos(w)), n_new = tri_normal(pu, x, pw);
        if (norm(n_new) == 0 || dot(n_old, n_new) < 0.5) return false;
        worst_new = std::min(worst_new, min_angle_deg(pu, x, pw));
      }
    }
    if (worst_new < std::min(worst_old, params_.min_angle_bound_deg)) return false;
    if (!edges_keep_surface(p, q, x, ends, 1.5)) return false;
    collapse(e, x);
    return true;
  }

  bool try_valence_split(HI h, double odd_penalty, double min_length) {
    if (constrained(m_.edge(h))) return false;
    const VI a = m_.source(h), b = m_.target(h);
    const VI c = m_.target(m_.next(h)), d = m_.target(m_.next(m_.opposite(h)));
    const Vec3 pa = pos(a), pb = pos(b), pc = pos(c), pd = pos(d);
    if (distance(pa, pb) < min_length * params_.target_length) return false;
    const int vc = valence(c), vd = valence(d);
    const double delta = energy(c, vc + 1, odd_penalty) - energy(c, vc, odd_penalty) + energy(d, vd + 1, odd_penalty) -
                         energy(d, vd, odd_penalty) + 4.0;  // + the new vertex of valence 4
    if (delta >= 0) return false;
    const Vec3 mid = edge_point(h);
    const double new_min = std::min({min_angle_deg(pa, mid, pc), min_angle_deg(mid, pb, pc),
                                     min_angle_deg(pb, mid, pd), min_angle_deg(mid, pa, pd)});
    if (new_min < params_.min_angle_bound_deg) return false;
    split(h, mid);
    return true;
  }
};

void check_options(const RemeshOptions& o) {
  auto fail = [](const std::string& what) { throw InvalidArgument("remesh: " + what); };
  if (o.target_faces <= 0) fail("target_faces must be > 0 (got " + std::to_string(o.target_faces) + ")");
  if (o.target_faces > 50'000'000)
    fail("target_faces must be <= 50,000,000 (got " + std::to_string(o.target_faces) + ")");
  if (!(o.face_tolerance > 0 && o.face_tolerance < 1)) fail("face_tolerance must be in (0, 1)");
  if (o.max_length_corrections < 0 || o.max_length_corrections > 50) fail("max_length_corrections must be in [0, 50]");
  if (o.iterations < 1 || o.iterations > 100) fail("iterations must be in [1, 100]");
  if (!(o.crease_angle_deg > 0 && o.crease_angle_deg < 180)) fail("crease_angle_deg must be in (0, 180)");
  if (!(o.crease_min_length >= 0)) fail("crease_min_length must be >= 0");
  if (o.regularize_rounds < 0 || o.regularize_rounds > 1000) fail("regularize_rounds must be in [0, 1000]");
  if (o.smoothing_steps < 0 || o.smoothing_steps > 1000) fail("smoothing_steps must be in [0, 1000]");
  if (!(o.min_angle_bound_deg >= 0 && o.min_angle_bound_deg <= 60)) fail("min_angle_bound_deg must be in [0, 60]");
  if (o.max_working_faces < 0) fail("max_working_faces must be >= 0 (0: never simplify)");
}

std::string topology_string(const Topology& t) {
  return "genus " + std::to_string(t.genus) + ", " + std::to_string(t.boundary_loops) + " boundary loops, " +
         std::to_string(t.components) + " components";
}

// Step 1: CGAL isotropic remeshing at L, with secant corrections of L in log-log space
// (F ~ L^-slope, slope 2 to start) until the face count is within the tolerance; the run
// closest to the target is kept.
SM cgal_remesh(const SM& src, const FaceTree& src_tree, const ComponentTrees& parts, const RemeshOptions& opts, double L,
               RemeshReport& rep) {
  const double target = static_cast<double>(opts.target_faces);
  std::optional<SM> best;
  double best_err = std::numeric_limits<double>::infinity();
  double prev_logL = 0, prev_logF = 0;
  bool have_prev = false;
  for (int run = 0; run <= opts.max_length_corrections; ++run) {
    SM work = src;
    CreaseMap crease = work.property_map<EI, bool>(kCreaseProperty).first;
    // Start finer than L everywhere: isotropic remeshing leaves edges inside [4/5 L, 4/3 L]
    // alone, so an input already near L would keep its face count whatever L says (the
    // sphere stayed at 1,620 faces for a target of 2,000 without this).
    PMP::split_long_edges(edges(work), kPreSplit * L, work, PMP::parameters::edge_is_constrained_map(crease));
    NormalProjection proj{&work, &src_tree, L, &parts};
    const auto params = PMP::parameters::number_of_iterations(opts.iterations)
                            .edge_is_constrained_map(crease)
                            .protect_constraints(opts.keep_boundary_vertices)
                            .relax_constraints(opts.protect_boundaries && !opts.keep_boundary_vertices)
                            .number_of_relaxation_steps(kCgalRelaxationSteps)
                            .projection_functor(proj);
    if (const auto pins = work.property_map<VI, bool>(kPinProperty); pins.second) {  // (keep_vertices)
      PMP::isotropic_remeshing(faces(work), L, work, params.vertex_is_constrained_map(pins.first));
      // CGAL 5.5's tangential relaxation step ignores vertex_is_constrained_map (its own map
      // only looks at patch borders), so the kept vertices slide; they go back to their place
      // (splits, collapses and projection did respect the map: they are still there).
      const auto home = work.property_map<VI, Point>(kPinPointProperty).first;
      for (VI v : work.vertices())
        if (pins.first[v]) work.point(v) = home[v];
    } else {
      PMP::isotropic_remeshing(faces(work), L, work, params);
    }
    work.collect_garbage();
    ++rep.remesh_runs;
    const double F = static_cast<double>(work.number_of_faces());
    const double err = std::abs(F - target) / target;
    if (err < best_err) {
      best_err = err;
      rep.target_edge_length = L;
      best = std::move(work);
    }
    if (err <= opts.face_tolerance) break;
    const double logL = std::log(L), logF = std::log(F);
    // The measured slope when it is plausible (F ~ L^-slope, 1 to 3), else the equilateral 2: a
    // regular input makes F step with L (the sphere at 8,000 faces: fewer faces at a shorter
    // L), and clamping such a slope to 1 doubled the next correction and overshot.
    double slope = 2.0;
    if (have_prev && std::abs(logL - prev_logL) > 1e-9) {
      const double measured = -(logF - prev_logF) / (logL - prev_logL);
      if (measured >= 1.0 && measured <= 3.0) slope = measured;
    }
    prev_logL = logL;
    prev_logF = logF;
    have_prev = true;
    L = std::exp(logL + (logF - std::log(target)) / slope);
  }
  return std::move(*best);
}

// CGAL's relaxation slides border vertices along the remeshed border (chords of the input's
// border curve), and the projection then cannot bring a point off an open surface's edge back:
// on mech_holes at 1,250 faces, border vertices ended up to 0.75 L beyond the input's rims.
// Each border vertex goes to the nearest point of the input's border edges that run its way
// (oriented_border.h: teapot_unclean's body rim was put onto the lid's rim, half a unit
// inside it, by the nearest edge alone); the later steps keep it on them: they move border
// vertices only along the input's border segments.
void snap_border_to_input(SM& mesh, const SM& src) {
  std::vector<Segment> border;  // (each in its face's orientation)
  for (EI e : src.edges())
    if (src.is_border(e)) {
      HI h = src.halfedge(e);
      if (src.is_border(h)) h = src.opposite(h);
      border.emplace_back(src.point(src.source(h)), src.point(src.target(h)));
    }
  if (border.empty()) return;
  SegmentTree tree(border.cbegin(), border.cend());
  tree.accelerate_distance_queries();
  const auto bb = CGAL::bbox_3(src.points().begin(), src.points().end());
  const double scale = std::hypot(bb.xmax() - bb.xmin(), bb.ymax() - bb.ymin(), bb.zmax() - bb.zmin());
  std::vector<std::pair<VI, Point>> moved;
  for (VI v : mesh.vertices()) {
    if (!mesh.is_border(v)) continue;
    // The border halfedge (no face) into v runs u -> v; its face runs v -> u, and the one out
    // of v (v -> w) has its face running w -> v: the tangent in face orientation is u - w.
    Vec3 dir;
    for (HI h : mesh.halfedges_around_target(mesh.halfedge(v)))
      if (mesh.is_border(h)) {
        dir = vec(mesh.point(mesh.source(h))) - vec(mesh.point(mesh.target(mesh.next(h))));
        break;
      }
    moved.emplace_back(v, border_detail::closest_along(tree, border, mesh.point(v), dir, scale, scale));
  }
  for (const auto& [v, q] : moved) mesh.point(v) = q;
}

// CGAL's relaxation of constrained vertices (relax_constraints) moves them to the mean of their
// neighbours along the remeshed polyline, off the input's curve and inward where it bends: the
// 44-unit crease ring on top of teapot_unclean's lip (radius 7) came out at radius 5.9, on top
// of the lid, and the faces between it and the body spanned the gap (the later steps slide
// crease vertices along the nearest crease segment, which was then the lid's). Each crease
// vertex (not on a border: snap_border_to_input has those; not pinned) goes to the nearest
// point of the input's crease edges of its own component (ComponentTrees).
void snap_creases_to_input(SM& mesh, const SM& src, const ComponentTrees& parts) {
  const auto mc = mesh.property_map<EI, bool>(kCreaseProperty);
  const auto sc = src.property_map<EI, bool>(kCreaseProperty);
  if (!mc.second || !sc.second) return;
  const auto src_comp = src.property_map<VI, int>(kComponentProperty);
  std::vector<std::vector<Segment>> segs(1);
  for (EI e : src.edges()) {
    if (!sc.first[e] || src.is_border(e)) continue;
    const HI h = src.halfedge(e);
    const int c = parts.trees.empty() || !src_comp.second ? 0 : src_comp.first[src.source(h)];
    if (c < 0) continue;
    if (static_cast<std::size_t>(c) >= segs.size()) segs.resize(static_cast<std::size_t>(c) + 1);
    segs[static_cast<std::size_t>(c)].emplace_back(src.point(src.source(h)), src.point(src.target(h)));
  }
  std::vector<std::unique_ptr<SegmentTree>> trees(segs.size());
  for (std::size_t c = 0; c < segs.size(); ++c)
    if (!segs[c].empty()) {
      trees[c] = std::make_unique<SegmentTree>(segs[c].cbegin(), segs[c].cend());
      trees[c]->accelerate_distance_queries();
    }
  const auto pins = mesh.property_map<VI, bool>(kPinProperty);
  std::vector<std::pair<VI, Point>> moved;
  for (VI v : mesh.vertices()) {
    if (mesh.is_isolated(v) || mesh.is_border(v) || (pins.second && pins.first[v])) continue;
    bool on_crease = false;
    for (HI h : mesh.halfedges_around_target(mesh.halfedge(v))) on_crease = on_crease || mc.first[mesh.edge(h)];
    if (!on_crease) continue;
    const int c = std::max(0, parts.component(mesh, v));
    if (static_cast<std::size_t>(c) >= trees.size() || !trees[static_cast<std::size_t>(c)]) continue;
    moved.emplace_back(v, trees[static_cast<std::size_t>(c)]->closest_point(mesh.point(v)));
  }
  for (const auto& [v, q] : moved) mesh.point(v) = q;
}

// Pins `vertices` of `sm` where they are: kPinProperty (the remesher keeps them, like a corner)
// and kPinPointProperty (their place, to put them back after CGAL's relaxation: cgal_remesh).
void pin_vertices(SM& sm, const std::vector<VI>& vertices) {
  if (vertices.empty()) return;
  PinMap pin = sm.add_property_map<VI, bool>(kPinProperty, false).first;
  auto home = sm.add_property_map<VI, Point>(kPinPointProperty, Point(0, 0, 0)).first;
  for (VI v : vertices) {
    pin[v] = true;
    home[v] = sm.point(v);
  }
}

// A boundary loop or a closed crease loop shorter than a few target edges (a scan's small hole,
// the crease ring round a teapot's knob) has no room for constrained edges of length L: CGAL's
// collapses and its relaxation along the loop's chords slid the three vertices of a 3-vertex
// hole in the bunny together (0.0004-degree base faces, 0.002 degrees at the finest level;
// issue 19, item 4), and two vertices of teapot_unclean's 4 L knob crease to 0.006 apart. Such a
// loop keeps max(kShortLoopMinPins = 4, perimeter / L) of its vertices (all of a shorter
// loop), evenly spaced by arc length, exactly where
// they are (pinned like RemeshOptions::keep_vertices); its other vertices may still be
// collapsed into them.
void pin_short_loops(SM& sm, const CreaseMap& crease, double L) {
  const double max_perimeter = kShortLoopLengths * L;
  std::vector<VI> pins;
  std::vector<VI> loop;
  std::vector<double> arc;  // arc length at each vertex of the loop
  auto consider = [&]() {
    const std::size_t n = loop.size();
    arc.assign(n, 0);
    double perimeter = 0;
    for (std::size_t i = 0; i < n; ++i) {
      arc[i] = perimeter;
      perimeter += std::sqrt(CGAL::squared_distance(sm.point(loop[i]), sm.point(loop[(i + 1) % n])));
    }
    if (!(perimeter < max_perimeter)) return;
    const std::size_t keep = std::min(n, std::max<std::size_t>(kShortLoopMinPins, static_cast<std::size_t>(std::lround(perimeter / L))));
    if (keep == n) {
      pins.insert(pins.end(), loop.begin(), loop.end());
      return;
    }
    // The loop vertices nearest the arc lengths a + k * perimeter / keep, for the start a (one of
    // at most 64 loop vertices) whose choice has the largest smallest gap along the loop.
    auto at = [&](std::size_t j) { return arc[j % n] + perimeter * static_cast<double>(j / n); };  // unrolled
    std::vector<std::size_t> pick, best;
    double best_gap = -1;
    const std::size_t step = std::max<std::size_t>(1, n / 64);
    for (std::size_t s0 = 0; s0 < n; s0 += step) {
      pick.clear();
      std::size_t i = s0;
      for (std::size_t k = 0; k < keep; ++k) {
        const double t = arc[s0] + perimeter * static_cast<double>(k) / static_cast<double>(keep);
        while (i + 1 < s0 + n && std::abs(at(i + 1) - t) <= std::abs(at(i) - t)) ++i;
        if (pick.empty() || pick.back() != i) pick.push_back(i);
      }
      double gap = std::numeric_limits<double>::infinity();
      for (std::size_t k = 0; k < pick.size(); ++k)
        gap = std::min(gap, at(k + 1 < pick.size() ? pick[k + 1] : pick[0] + n) - at(pick[k]));
      if (gap > best_gap) best_gap = gap, best = pick;
    }
    for (std::size_t j : best) pins.push_back(loop[j % n]);
  };
  // Boundary loops.
  std::vector<char> seen(sm.number_of_halfedges(), 0);
  for (HI h0 : sm.halfedges()) {
    if (!sm.is_border(h0) || seen[h0.idx()]) continue;
    loop.clear();
    HI h = h0;
    do {
      seen[h.idx()] = 1;
      loop.push_back(sm.source(h));
      h = sm.next(h);
    } while (h != h0);
    consider();
  }
  // Closed crease loops: cycles of crease edges (mark_creases: never borders) through vertices
  // on exactly two.
  std::vector<char> done(sm.number_of_edges(), 0);
  for (EI e0 : sm.edges()) {
    if (!crease[e0] || done[e0.idx()]) continue;
    loop.clear();
    HI h = sm.halfedge(e0);
    bool closed = false;
    while (true) {
      done[sm.edge(h).idx()] = 1;
      loop.push_back(sm.source(h));
      const VI v = sm.target(h);
      if (v == loop.front()) {
        closed = true;
        break;
      }
      if (crease_degree(sm, crease, v) != 2) break;
      HI next = SM::null_halfedge();
      for (HI g : sm.halfedges_around_target(sm.halfedge(v)))  // (g ends at v: its opposite leaves it)
        if (sm.edge(g) != sm.edge(h) && crease[sm.edge(g)]) next = sm.opposite(g);
      if (next == SM::null_halfedge() || done[sm.edge(next).idx()]) break;
      h = next;
    }
    if (closed && crease_degree(sm, crease, loop.front()) == 2) consider();
  }
  pin_vertices(sm, pins);
}

}  // namespace

TriMesh remesh_to_base(const TriMesh& input, const RemeshOptions& opts, RemeshReport* report) {
  const auto t_start = std::chrono::steady_clock::now();
  check_options(opts);
  if (input.num_faces() == 0) throw TopologyError("remesh: the input mesh has no faces");
  const Topology input_topo = topology(input, Connectivity(input));  // throws TopologyError when not manifold

  RemeshReport rep;
  rep.target_faces = opts.target_faces;
  // A huge input is remeshed from a simplified working copy (RemeshOptions::max_working_faces).
  const std::int64_t working = std::max(opts.max_working_faces, kWorkingFacesPerTargetFace * opts.target_faces);
  std::optional<TriMesh> simplified;
  std::vector<Index> keep = opts.keep_vertices;  // (numbered as the working copy's vertices)
  if (opts.max_working_faces > 0 && input.num_faces() > working) {
    std::vector<Index> to_copy;  // (decimate refuses a keep_vertices index out of range)
    simplified = decimate(input, {.target_faces = working, .crease_angle_deg = opts.crease_angle_deg, .keep_vertices = keep},
                          &to_copy);
    for (Index& v : keep) v = to_copy[static_cast<std::size_t>(v)];
    rep.working_faces = simplified->num_faces();
  }
  auto record = [&](const char* name, const SM& sm, double secs) {
    if (!opts.record_stages) return;
    RemeshStage st{name, {}, to_trimesh(sm)};
    st.stats = compute_mesh_stats(st.mesh);
    st.stats.seconds = secs;
    rep.stages.push_back(std::move(st));
  };

  std::vector<VI> src_vertex;
  const TriMesh& work_input = simplified ? *simplified : input;
  SM src = to_surface_mesh(work_input, &src_vertex);
  std::vector<VI> kept;
  for (Index v : keep) {
    if (v < 0 || v >= work_input.num_vertices() || src_vertex[static_cast<std::size_t>(v)] == SM::null_vertex())
      throw InvalidArgument("remesh: keep_vertices has " + std::to_string(v) + ", not a vertex of a face of the input");
    kept.push_back(src_vertex[static_cast<std::size_t>(v)]);
  }
  pin_vertices(src, kept);
  simplified.reset();  // (src has the working copy now)
  const double area = surface_area(src);
  if (!(area > 0)) throw TopologyError("remesh: the input mesh has zero area");
  const double target = static_cast<double>(opts.target_faces);
  const double L0 = std::sqrt(4.0 * area / (std::sqrt(3.0) * target));
  CreaseMap src_crease = src.add_property_map<EI, bool>(kCreaseProperty, false).first;
  if (opts.keep_sharp_creases)
    rep.crease_edges = mark_creases(src, src_crease, opts.crease_angle_deg, opts.crease_min_length * L0);
  pin_short_loops(src, src_crease, L0);
  FaceTree src_tree(faces(src).first, faces(src).second, src);
  src_tree.accelerate_distance_queries();
  const ComponentTrees parts(src);

  auto t_step = std::chrono::steady_clock::now();
  SM mesh = cgal_remesh(src, src_tree, parts, opts, kCgalLengthFactor * L0, rep);
  snap_border_to_input(mesh, src);
  snap_creases_to_input(mesh, src, parts);
  record("cgal", mesh, seconds_since(t_step));

  if (opts.valence_improvement) {
    t_step = std::chrono::steady_clock::now();
    RegularizeParams params;
    params.min_angle_bound_deg = opts.min_angle_bound_deg;
    params.target_length = rep.target_edge_length;
    params.slide_constrained = opts.protect_boundaries;
    params.freeze_boundary = opts.keep_boundary_vertices;
    Regularizer reg(mesh, src, src_tree, mesh.property_map<EI, bool>(kCreaseProperty).first, params);
    const double bound = opts.min_angle_bound_deg;
    Index face_change = 0;
    const Index F0 = static_cast<Index>(mesh.number_of_faces());
    const Index hi = static_cast<Index>(std::floor(target * (1 + kFaceBudget))) - F0;
    const Index lo = static_cast<Index>(std::ceil(target * (1 - kFaceBudget))) - F0;
    auto round = [&](double penalty) {
      reg.valence_flip_passes(penalty, true, 10);
      reg.lookahead_passes(penalty, 5);
      reg.topology_pass(penalty, &face_change, lo, hi);
      reg.smooth(opts.smoothing_steps);
      reg.fix_bad_faces(bound, 2);
    };
    // Step 2: regularisation.
    reg.fix_bad_faces(bound, 5);
    for (int r = 0; r < opts.regularize_rounds; ++r) round(0.0);
    reg.valence_flip_passes(0.0, false, 10);
    reg.fix_bad_faces(bound, 5);
    mesh.collect_garbage();
    record("regularize", mesh, seconds_since(t_step));

    // Step 3: parity (odd valences cost kOddPenalty more).
    if (opts.even_valence) {
      t_step = std::chrono::steady_clock::now();
      for (int r = 0; r < kParityRounds; ++r) {
        reg.parity_split_pass(kOddPenalty, &face_change, hi);
        round(kOddPenalty);
      }
      reg.valence_flip_passes(kOddPenalty, false, 10);
      reg.fix_bad_faces(bound, 5);
      mesh.collect_garbage();
      record("parity", mesh, seconds_since(t_step));
    }
    rep.flips = reg.flips;
    rep.splits = reg.splits;
    rep.collapses = reg.collapses;
  }

  mesh.collect_garbage();
  TriMesh out = to_trimesh(mesh);
  const Connectivity out_conn(out);  // throws TopologyError if a move broke manifoldness
  const Topology out_topo = topology(out, out_conn);
  if (out_topo.genus != input_topo.genus || out_topo.boundary_loops != input_topo.boundary_loops ||
      out_topo.components != input_topo.components)
    throw TopologyError("remesh: the topology changed (input " + topology_string(input_topo) + ", result " +
                        topology_string(out_topo) + "); ask for more target faces");
  rep.faces = out.num_faces();
  rep.seconds = seconds_since(t_start);
  if (report) *report = std::move(rep);
  return out;
}

}  // namespace surftex
