// The base and hierarchy of a user's surface, fitted so that the finest level keeps the input's
// tips (issue 19, item 2: "a base that makes the displacement well defined").
//
// Displacement (mesh/displace.h) puts every new vertex of every level on the input, along the
// domain normal of the level below. Where the input has a part narrower than the base's edges
// (an ear tip, a tusk, a horn), the domain there is a blunt cap across it and its normals fan
// out onto the part's sides: every ray hits, yet the tip between the rays is cut off (bunny at
// 50,000 finest faces from a 736-face base: 2.0 % of the diagonal at the ear tips). Lee,
// Moreton and Hoppe (2000) avoid it by building the base by simplification of the input,
// so the base's vertices are input vertices where the input turns sharply. Here the remesher's
// base is kept (its valences and two-colouring) and the tips are given to it: after a
// hierarchy is built, the input vertices farthest from its finest level (local maxima of the
// input -> result distance, above `tip_distance_pct` of the diagonal; SurfaceReference's
// far_input_vertices) become base vertices (RemeshOptions::keep_vertices), the base is
// remeshed with them, and the hierarchy rebuilt; a few rounds, each adding the tips the
// rounds before still miss. docs/remeshing.md, "A base that keeps the tips", has the figures.
#pragma once

#include <cstdint>
#include <vector>

#include "surftex/hierarchy/face_hierarchy.h"
#include "surftex/mesh/displace.h"
#include "surftex/mesh/remesh.h"

namespace surftex {

struct SurfaceFitOptions {
  int levels = 4;  ///< K
  /// Rounds of tip keeping after the first build; 0: the remesher's base as it is.
  int tip_rounds = 3;
  /// An input vertex farther than this from the finest level (% of the input's bounding-box
  /// diagonal), and farther than its input neighbours, is a tip for the next round.
  double tip_distance_pct = 0.4;
  /// Tips kept in one round are at least this many base edge lengths apart (and from those
  /// kept before): one tip may stand for its neighbourhood, and pins much closer than a base
  /// edge leave the remesher no room for good triangles. A round that finds no new tip while
  /// places farther than tip_distance_pct are left halves it, down to 0.25 base edges (those
  /// places lie next to tips kept before; at one base edge the elephant's rounds stopped at
  /// 1.3 % of the diagonal, at half of one it reaches 0.95 %; docs/remeshing.md).
  double tip_spacing = 0.5;
  /// At most this fraction of the base's vertices are tips (over all rounds).
  double max_tip_fraction = 0.1;
  /// No check and no rounds when the remesher's base has at least this many times the input's
  /// faces: its vertices are then as dense as the input's, and the check is not free (bunny at
  /// 1M finest faces, a 15.5k-face base for a 3.7k-face input: 4 s on the loaded 2 cores, with
  /// nothing found; docs/remeshing.md).
  double max_base_to_input_faces = 1.0;
  /// A round's hierarchy is kept only when its finest level's smallest angle is at least this
  /// (or the first round's, when that is smaller) and at most this fraction of its faces are
  /// flipped (or the first round's count, when that is larger); among those, the one with the
  /// smallest max_distance_pct.
  double min_angle_deg = 5;
  double max_flipped_fraction = 0.01;
};

struct SurfaceFitReport {
  int rounds = 0;                  ///< hierarchies built (1 + tip rounds that found tips)
  std::vector<Index> tips;         ///< the input vertices kept as base vertices (of the hierarchy returned)
  double max_distance_pct = 0;     ///< its largest distance either way (far_input_vertices), % of the diagonal
  double min_angle_deg = 0;        ///< its finest level's smallest angle
  Index flipped_faces = 0;         ///< its finest faces that point against the input
  std::vector<double> history_pct; ///< the same for each round's hierarchy
  RemeshReport remesh;             ///< of the base that was kept
};

/// Remeshes `input` (the mesh `reference` holds) into a base of `remesh.target_faces` faces,
/// builds the displaced butterfly hierarchy on it (FaceHierarchy::from_base with
/// `reference`), and keeps the input's tips as SurfaceFitOptions says. remesh.keep_vertices,
/// when set, are kept too. Throws as remesh_to_base and from_base do.
FaceHierarchy fit_surface_hierarchy(const SurfaceReference& reference, const RemeshOptions& remesh,
                                    const SurfaceFitOptions& opts = {}, SurfaceFitReport* report = nullptr);

}  // namespace surftex
