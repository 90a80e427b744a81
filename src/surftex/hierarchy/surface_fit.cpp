#include "surftex/hierarchy/surface_fit.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "surftex/core/error.h"

namespace surftex {

namespace {

double finest_min_angle(const TriMesh& m) {
  double worst = 180;
  for (const auto& t : m.faces)
    for (int i = 0; i < 3; ++i) {
      const Vec3 u = m.positions[t[(i + 1) % 3]] - m.positions[t[i]], w = m.positions[t[(i + 2) % 3]] - m.positions[t[i]];
      worst = std::min(worst, std::atan2(norm(cross(u, w)), dot(u, w)) * 180.0 / 3.14159265358979323846);
    }
  return worst;
}

}  // namespace

// hierarchy/surface_fit.h has what this does and why; docs/remeshing.md, "A base that keeps the
// tips", the figures. The idea of making the base's vertices input vertices where the input
// turns sharply is that of Lee, Moreton and Hoppe, "Displaced subdivision surfaces", SIGGRAPH
// 2000: their control mesh is the input simplified by edge collapses (the seed lecture's
// "Simplifying the Control Mesh"), so its vertices are input vertices.
FaceHierarchy fit_surface_hierarchy(const SurfaceReference& reference, const RemeshOptions& remesh,
                                    const SurfaceFitOptions& opts, SurfaceFitReport* report) {
  if (opts.tip_rounds < 0 || opts.tip_rounds > 20) throw InvalidArgument("fit_surface_hierarchy: tip_rounds must be in [0, 20]");
  if (!(opts.tip_distance_pct > 0) || !(opts.tip_spacing >= 0) || !(opts.max_tip_fraction >= 0) ||
      !(opts.max_base_to_input_faces > 0))
    throw InvalidArgument("fit_surface_hierarchy: tip_distance_pct and max_base_to_input_faces must be > 0, tip_spacing "
                          "and max_tip_fraction >= 0");
  const TriMesh& input = reference.mesh();
  RemeshOptions ro = remesh;
  SurfaceFitReport rep;
  HierarchyOptions ho;
  ho.reference = &reference;
  TriMesh base = remesh_to_base(input, ro, &rep.remesh);
  FaceHierarchy H = FaceHierarchy::from_base(base, opts.levels, SubdivisionRule::kButterfly, ho);
  rep.rounds = 1;
  if (opts.tip_rounds == 0 || base.num_faces() >= opts.max_base_to_input_faces * input.num_faces()) {
    // (the remesher's base as it is, no check: asked for, or as fine as the input)
    if (report) *report = std::move(rep);
    return H;
  }
  const double min_distance = 0.01 * opts.tip_distance_pct * reference.diagonal();
  // Each round's hierarchy is judged by the largest distance either way (far_input_vertices'
  // max_distance); the best one is kept (a round can be worse than the one before: a pin
  // changes the whole remesh), unless its finest level has a smaller angle than
  // opts.min_angle_deg (or the first round's) or more flipped faces than
  // opts.max_flipped_fraction (or the first round's).
  FaceHierarchy best;
  double best_max = std::numeric_limits<double>::infinity();
  double angle_floor = 0;
  Index flipped_ceiling = 0;
  SurfaceFitReport best_rep;
  double spacing = opts.tip_spacing;
  constexpr double kMinSpacing = 0.25;
  for (int round = 0;; ++round) {
    const Index budget = static_cast<Index>(std::floor(opts.max_tip_fraction * base.num_vertices())) -
                         static_cast<Index>(ro.keep_vertices.size() - remesh.keep_vertices.size());
    double worst = 0;
    Index flipped = 0;
    const TriMesh& fine = H.finest().mesh;
    std::vector<Index> tips = far_input_vertices(reference, fine, min_distance, spacing * rep.remesh.target_edge_length,
                                                 ro.keep_vertices, std::max<Index>(budget, 0), &worst, &flipped);
    // Nothing new at this spacing, yet far places are left (next to tips kept before, which the
    // remesh around them did not mend): halve the spacing, down to kMinSpacing base edges.
    while (tips.empty() && worst > min_distance && budget > 0 && round < opts.tip_rounds &&
           spacing > kMinSpacing) {
      spacing *= 0.5;
      tips = far_input_vertices(reference, fine, min_distance, spacing * rep.remesh.target_edge_length, ro.keep_vertices,
                                budget, nullptr, nullptr);
    }
    const double angle = finest_min_angle(fine);
    rep.max_distance_pct = 100.0 * worst / reference.diagonal();
    rep.min_angle_deg = angle;
    rep.flipped_faces = flipped;
    rep.history_pct.push_back(rep.max_distance_pct);
    if (round == 0) {
      angle_floor = std::min(opts.min_angle_deg, angle);
      flipped_ceiling = std::max(flipped, static_cast<Index>(opts.max_flipped_fraction * fine.num_faces()));
    }
    if (worst < best_max && angle >= angle_floor && flipped <= flipped_ceiling) {
      best_max = worst;
      best = std::move(H);
      best_rep = rep;
    }
    if (round == opts.tip_rounds || tips.empty()) break;
    ro.keep_vertices.insert(ro.keep_vertices.end(), tips.begin(), tips.end());
    rep.tips.insert(rep.tips.end(), tips.begin(), tips.end());
    base = remesh_to_base(input, ro, &rep.remesh);
    H = FaceHierarchy::from_base(base, opts.levels, SubdivisionRule::kButterfly, ho);
    ++rep.rounds;
  }
  best_rep.rounds = rep.rounds;
  best_rep.history_pct = rep.history_pct;
  if (report) *report = std::move(best_rep);
  return best;
}

}  // namespace surftex
