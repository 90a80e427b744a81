// Validation and repair of triangle soups read from files, so that the method gets a manifold,
// consistently oriented mesh (the contract of Connectivity, mesh/trimesh.h).
//
// repair_mesh() runs, in this order:
//   1. degenerate faces (a repeated vertex, or zero area relative to the face's size) dropped;
//   2. duplicate faces (the same three vertices, in any order or orientation) dropped, the
//      first one kept;
//   3. non-manifold edges (more than two faces) and vertices (more than one edge-connected fan
//      of faces) split: on an edge with k > 2 faces, pairs of faces that traverse it in opposite
//      directions stay glued and the others are detached; then every vertex gets one copy per
//      fan of its faces. Where that does not make every edge manifold (a fan that meets the
//      same edge twice), or with MeshReadOptions::repair_nonmanifold off, TopologyError names
//      the count and one position;
//   4. orientation made consistent per edge-connected component (breadth-first, flipping the
//      smaller side), and closed components turned outward (signed volume > 0); a
//      non-orientable component (Moebius-like) throws TopologyError;
//   5. components with fewer than drop_components_below * (all faces) faces dropped;
//   6. unreferenced vertices removed (positions keep their relative order).
// Per-face colours, when given, follow their faces through every step.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "surftex/mesh/io.h"
#include "surftex/mesh/trimesh.h"

namespace surftex {

/// Merges vertices with bit-identical positions (-0 and +0 count as equal) and renumbers the
/// faces; the first occurrence keeps its place. Returns how many vertices were merged.
/// \pre positions are finite.
Index weld_duplicate_vertices(TriMesh& mesh);

/// Removes vertices no face uses and renumbers the faces. Returns how many were removed.
Index remove_unreferenced_vertices(TriMesh& mesh);

/// Runs the steps above in place. face_colours may be null or empty; otherwise it must hold
/// one colour per face and is filtered along with the faces. Counts go into report (may be null).
/// \throw InvalidArgument for options out of range or colours of the wrong size.
/// \throw TopologyError when the mesh cannot be made manifold and orientable, or nothing is left.
void repair_mesh(TriMesh& mesh, std::vector<std::array<std::uint8_t, 3>>* face_colours,
                 const MeshReadOptions& options = {}, MeshReadReport* report = nullptr);

}  // namespace surftex
