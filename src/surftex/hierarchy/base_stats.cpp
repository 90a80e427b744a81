#include "surftex/hierarchy/base_stats.h"

#include "surftex/core/error.h"
#include "surftex/hierarchy/face_hierarchy.h"

namespace surftex {

MeshStats compute_base_stats(const TriMesh& mesh) {
  MeshStats s = compute_mesh_stats(mesh);
  if (!s.manifold) return s;
  const Connectivity conn(mesh);
  Index conflicts = 0;
  two_colour(conn, mesh.num_faces(), &conflicts);
  s.coloring_conflicts = conflicts;
  return s;
}

}  // namespace surftex
