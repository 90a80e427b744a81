// Edge-collapse simplification (decimate.h): CGAL Surface_mesh_simplification, shortest edge
// first, collapsed to its midpoint. The only translation unit that includes it.

#include "surftex/mesh/decimate.h"

#include <cmath>
#include <string>
#include <vector>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Count_stop_predicate.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Bounded_normal_change_filter.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Constrained_placement.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Edge_length_cost.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Midpoint_placement.h>
#include <CGAL/Surface_mesh_simplification/edge_collapse.h>

#include "surftex/core/error.h"

namespace surftex {
namespace decimate_detail {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using SM = CGAL::Surface_mesh<K::Point_3>;
using VI = SM::Vertex_index;
namespace SMS = CGAL::Surface_mesh_simplification;

using Constrained = SM::Property_map<SM::Edge_index, bool>;

bool on_constrained(VI v, const SM& sm, const Constrained& c) {
  for (auto h : CGAL::halfedges_around_target(v, sm))
    if (c[sm.edge(h)]) return true;
  return false;
}

// Refuses a collapse that would merge two vertices of constrained edges (two rim vertices
// across a chord, a rim and a crease vertex): Constrained_placement keeps one of them where it
// is, which moves the other off its rim or crease.
// It also refuses every collapse of a kept vertex (DecimateOptions::keep_vertices).
struct KeepConstrainedApart {
  Constrained c;
  SM::Property_map<VI, bool> kept;
  template <class Profile>
  boost::optional<typename Profile::Point> operator()(const Profile& p, boost::optional<typename Profile::Point> op) const {
    if (!op) return op;
    if (kept[p.v0()] || kept[p.v1()]) return {};
    if (on_constrained(p.v0(), p.surface_mesh(), c) && on_constrained(p.v1(), p.surface_mesh(), c)) return {};
    return op;
  }
};

}  // namespace decimate_detail

TriMesh decimate(const TriMesh& input, const DecimateOptions& opts, std::vector<Index>* vertex_map) {
  using namespace decimate_detail;
  if (opts.target_faces <= 0) throw InvalidArgument("decimate: target_faces must be > 0");
  if (!(opts.crease_angle_deg > 0 && opts.crease_angle_deg < 180))
    throw InvalidArgument("decimate: crease_angle_deg must be in (0, 180)");
  const Connectivity conn(input);  // throws TopologyError when not manifold
  SM sm;
  sm.reserve(static_cast<SM::size_type>(input.num_vertices()), static_cast<SM::size_type>(conn.num_halfedges() / 2 + 1),
             static_cast<SM::size_type>(input.num_faces()));
  std::vector<VI> map(static_cast<std::size_t>(input.num_vertices()));
  for (Index v = 0; v < input.num_vertices(); ++v) {
    const Vec3& p = input.positions[v];
    map[v] = sm.add_vertex({p.x, p.y, p.z});
  }
  for (Index f = 0; f < input.num_faces(); ++f) {
    const auto& t = input.faces[f];
    if (sm.add_face(map[t[0]], map[t[1]], map[t[2]]) == SM::null_face())
      throw TopologyError("decimate: face " + std::to_string(f) + " makes the mesh non-manifold");
  }
  auto kept = sm.add_property_map<VI, bool>("v:surftex_kept", false).first;
  for (Index v : opts.keep_vertices) {
    if (v < 0 || v >= input.num_vertices())
      throw InvalidArgument("decimate: keep_vertices has " + std::to_string(v) + ", not a vertex of the input");
    kept[map[static_cast<std::size_t>(v)]] = true;
  }
  // Boundary and crease edges are constrained (never collapsed, their vertices never moved).
  auto constrained = sm.add_property_map<SM::Edge_index, bool>("e:surftex_constrained", false).first;
  const double cos_crease = std::cos(opts.crease_angle_deg * 3.14159265358979323846 / 180.0);
  for (Index h = 0; h < conn.num_halfedges(); ++h) {
    const Index o = conn.opposite(h);
    if (o != kNone && o < h) continue;
    if (o != kNone && !is_crease_edge(input, h, o, cos_crease)) continue;
    const auto hh = sm.halfedge(map[conn.source(h)], map[conn.target(h)]);
    if (hh != SM::null_halfedge()) constrained[sm.edge(hh)] = true;
  }
  {
    // (CGAL 5.5 counts edges: a closed mesh of F faces has 3F/2 of them)
    SMS::Count_stop_predicate<SM> stop(static_cast<std::size_t>(opts.target_faces) * 3 / 2);
    // A vertex on a constrained edge stays where it is (Constrained_placement).
    using Placement = SMS::Constrained_placement<SMS::Midpoint_placement<SM>, decltype(constrained)>;
    SMS::edge_collapse(sm, stop,
                       CGAL::parameters::get_cost(SMS::Edge_length_cost<SM>())
                           .get_placement(Placement(constrained))
                           .edge_is_constrained_map(constrained)
                           .filter(SMS::Bounded_normal_change_filter<KeepConstrainedApart>(KeepConstrainedApart{constrained, kept})));
  }
  TriMesh out;
  std::vector<Index> index(sm.num_vertices() + sm.number_of_removed_vertices(), kNone);
  out.positions.reserve(sm.number_of_vertices());
  for (VI v : sm.vertices()) {
    index[v] = out.num_vertices();
    const auto& p = sm.point(v);
    out.positions.push_back({p.x(), p.y(), p.z()});
  }
  if (vertex_map) {
    vertex_map->assign(static_cast<std::size_t>(input.num_vertices()), kNone);
    for (Index v = 0; v < input.num_vertices(); ++v) {
      const VI u = map[static_cast<std::size_t>(v)];
      if (!sm.is_removed(u)) (*vertex_map)[static_cast<std::size_t>(v)] = index[u];
    }
  }
  out.faces.reserve(sm.number_of_faces());
  for (auto f : sm.faces()) {
    std::array<Index, 3> t{};
    int i = 0;
    for (VI v : CGAL::vertices_around_face(sm.halfedge(f), sm)) t[static_cast<std::size_t>(i++)] = index[v];
    out.faces.push_back(t);
  }
  return out;
}

}  // namespace surftex
