// Remeshing a surface into the base triangulation G_0 of the face hierarchy (paper section 4.2).
//
// The paper re-tiles the input with Turk's method: near-equilateral triangles of near-equal
// area, most vertices of valence 6, even valences where possible (so the faces can be
// two-coloured, section 4.4), topology kept, holes allowed. surftex gets there in steps:
//   1. CGAL isotropic remeshing (Botsch & Kobbelt 2004, "A remeshing approach to
//      multiresolution modeling") at the edge length L = sqrt(4 A / (sqrt(3) F)), with secant
//      corrections of L until the face count is within `face_tolerance` of the target;
//   2. regularisation: rounds of valence-driven edge flips (with a depth-2 look-ahead that
//      moves 5-7 pairs until they cancel), valence-driven edge collapses and splits, and
//      tangential Lloyd smoothing projected back onto the input surface, never creating an
//      angle below a bound;
//   3. parity: the same moves with odd valences penalised, plus edge splits that make two odd
//      vertices even, so fewer two-colouring conflicts remain.
// docs/remeshing.md has what each step gives on the test meshes.
//
// This work is based on:
//   G. Turk, "Re-tiling polygonal surfaces", SIGGRAPH 1992 (the goal);
//   M. Botsch, L. Kobbelt, "A remeshing approach to multiresolution modeling", SGP 2004;
//   P. Alliez et al., "Isotropic surface remeshing", SMI 2003 (valence-driven flips, Lloyd
//   relaxation on the surface).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "surftex/mesh/mesh_stats.h"
#include "surftex/mesh/sizing.h"  // base_target_faces, faces_for_scale (callers of remesh_to_base need them)
#include "surftex/mesh/trimesh.h"

namespace surftex {

struct RemeshOptions {
  /// Wanted number of faces of the result (> 0).
  std::int64_t target_faces = 0;
  /// Step 1 corrects L (secant steps) until CGAL's face count is within this relative
  /// tolerance of the target, or max_length_corrections runs were made, and keeps the closest
  /// run. Steps 2 and 3 then change the count by at most 8 % of the target (the result is
  /// within 10 % on every test mesh; docs/remeshing.md).
  double face_tolerance = 0.05;
  int max_length_corrections = 6;
  /// Iterations of CGAL isotropic remeshing per run (split, collapse, flip, relax, project).
  int iterations = 8;
  /// Boundary loops always stay on the input's boundary curves: their vertices are the input's
  /// boundary polyline resampled at about L (CGAL splits and collapses border edges along it;
  /// no flip, smoothing or collapse moves a vertex off it). With protect_boundaries the
  /// boundary vertices also slide along the curve during relaxation and smoothing, which
  /// evens out their spacing; false leaves them where splits and collapses put them.
  bool protect_boundaries = true;
  /// Keep the input's boundary (and crease) vertices exactly: border edges are only split, never
  /// collapsed (CGAL protect_constraints), and no later step moves or removes a border vertex.
  /// Worse triangles where the input's boundary edges are much shorter than L.
  bool keep_boundary_vertices = false;
  /// Edges with a dihedral angle above crease_angle_deg are kept as creases: constrained like
  /// boundaries (split and collapsed along the crease, never flipped; their vertices slide
  /// along it). Only crease networks survive: chains with an open end (in the middle of the
  /// surface or at a border) are pruned away repeatedly, and chains shorter than
  /// crease_min_length x the target edge length are dropped, because on scans and low-polygon
  /// models such sharp edges are noise, and a crease that meets a border at a shallow angle
  /// leaves a wedge no good triangle fits in (docs/remeshing.md). A box's edges stay.
  bool keep_sharp_creases = true;
  double crease_angle_deg = 60;
  double crease_min_length = 3;
  /// Step 2, regularisation: rounds of valence-driven flips (with a depth-2 look-ahead),
  /// valence-driven collapses and splits (face count kept within 8 % of the target),
  /// tangential Lloyd smoothing projected onto the input, and repair of faces with an angle
  /// below the bound. false gives CGAL's result (and skips step 3).
  bool valence_improvement = true;
  int regularize_rounds = 12;
  int smoothing_steps = 3;  ///< smoothing sweeps per round
  /// No flip, split, collapse or smoothing move may create an angle below this bound (degrees)
  /// unless the angles it replaces were already smaller.
  double min_angle_bound_deg = 25;
  /// Step 3, parity: the same moves with odd interior valences penalised, plus splits of edges
  /// whose two apexes are odd (both become even, the new vertex has valence 4).
  bool even_valence = true;
  /// Input vertices (indices into input.positions) that the result keeps as vertices, exactly
  /// where they are: no step moves or removes them (CGAL's vertex_is_constrained_map, then
  /// like a crease corner). For tips the base would cut off (fit_surface_hierarchy in
  /// hierarchy/surface_fit.h picks them). Out-of-range indices throw InvalidArgument.
  std::vector<Index> keep_vertices;
  /// Record MeshStats after each step in RemeshReport::stages (costs a little time).
  bool record_stages = false;
  /// An input with more faces than max(max_working_faces, 64 x target_faces) is first
  /// simplified to that many (decimate.h: shortest edges first; rims, creases and
  /// keep_vertices kept) and
  /// remeshed from the simplified copy: the remesher holds several copies of its input (about
  /// 400 bytes per input face) and spends most of its time collapsing it. The displacement
  /// (displace.h) still samples the full input. 0: never.
  std::int64_t max_working_faces = 1'000'000;
};

struct RemeshStage {
  std::string name;  ///< "cgal", "regularize", "parity"
  MeshStats stats;   ///< compute_mesh_stats of `mesh`; stats.seconds = time of this step alone
  TriMesh mesh;      ///< the mesh after this step (for statistics computed elsewhere)
};

struct RemeshReport {
  std::int64_t target_faces = 0;
  Index faces = 0;                  ///< faces of the result
  double target_edge_length = 0;    ///< the L of the run that was kept
  int remesh_runs = 0;              ///< CGAL runs made (1 + corrections)
  Index crease_edges = 0;           ///< input edges kept as creases (after dropping short chains)
  Index working_faces = 0;          ///< faces of the simplified working copy, 0 when none was made
  Index flips = 0, splits = 0, collapses = 0;  ///< moves of steps 2 and 3 (a look-ahead counts 2 flips)
  std::vector<RemeshStage> stages;  ///< when RemeshOptions::record_stages
  double seconds = 0;
};

/// Remeshes `input` (manifold, consistently oriented, as load_mesh returns it) into a base
/// triangulation for FaceHierarchy::from_base. The result is manifold, oriented as the input
/// (outward), has no unreferenced vertices, and the same number of components, boundary loops
/// and genus as the input.
/// Throws InvalidArgument for target_faces <= 0 or out-of-range options, TopologyError for a
/// non-manifold input or when the topology changed (e.g. a target too coarse for the genus).
TriMesh remesh_to_base(const TriMesh& input, const RemeshOptions& opts, RemeshReport* report = nullptr);

}  // namespace surftex
