#pragma once
// Edge-collapse simplification of a mesh far finer than the base it is remeshed into
// (docs/remeshing.md, "Working copy of a huge input"). CGAL Surface_mesh_simplification; the
// one translation unit that includes it is decimate.cpp.

#include <cstdint>
#include <vector>

#include "surftex/mesh/trimesh.h"

namespace surftex {

struct DecimateOptions {
  /// Stop once the mesh has about this many faces (> 0): CGAL stops below 3/2 of it in edges.
  std::int64_t target_faces = 0;
  /// Edges whose dihedral angle is above this (degrees) are never collapsed, nor are boundary
  /// edges: rims and sharp creases stay exactly where the input has them.
  double crease_angle_deg = 60;
  /// Input vertices that stay, exactly where they are (no collapse touches them).
  std::vector<Index> keep_vertices;
};

/// The input simplified by edge collapses, shortest edge first, each to its midpoint (CGAL's
/// Edge_length_cost and Midpoint_placement: of the policies tried the fastest, 50 s of CPU for
/// 5M -> 180k faces against 92 s for Garland and Heckbert's quadrics, and it keeps the faces
/// even-sized, which is what the remesher wants of its input), stopped at opts.target_faces or
/// when no edge may collapse. CGAL refuses collapses that would break the link condition, so
/// genus, components and boundary loops are kept; boundary and crease edges never collapse and
/// their vertices never move (nor merge); no collapse turns a face over (CGAL's
/// Bounded_normal_change_filter: the normal condition of Lee, Moreton and Hoppe 2000, at 90
/// degrees). `input`: manifold and consistently oriented (as load_mesh returns
/// it). Deterministic.
/// `vertex_map`, if given, gets each input vertex's index in the result (kNone if collapsed away).
/// Throws InvalidArgument for a keep_vertices index out of range.
TriMesh decimate(const TriMesh& input, const DecimateOptions& opts, std::vector<Index>* vertex_map = nullptr);

}  // namespace surftex
