// Statistics of a base triangulation G_0: compute_mesh_stats (mesh/mesh_stats.h) plus what
// needs the face hierarchy's two-colouring (section 4.4), so that mesh/ does not depend on
// hierarchy/.
#pragma once

#include "surftex/mesh/mesh_stats.h"

namespace surftex {

/// compute_mesh_stats(mesh) with coloring_conflicts filled in (the edges whose two faces get
/// the same colour under two_colour) when the mesh is manifold; -1 otherwise.
MeshStats compute_base_stats(const TriMesh& mesh);

}  // namespace surftex
