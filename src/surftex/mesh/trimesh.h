// Triangle meshes with implicit halfedge connectivity.
//
// Halfedge h = 3 * f + i runs from vertex faces[f][i] to faces[f][(i + 1) % 3]; next and prev
// stay inside the face, opposite crosses the edge (kNone on a boundary). Faces are oriented
// counter-clockwise seen from outside. This layout makes "the face's first halfedge" and
// "corner i of the face" the same index everywhere (neighbourhood stencils rely on it).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "surftex/core/types.h"

namespace surftex {

using Index = std::int32_t;
inline constexpr Index kNone = -1;

struct TriMesh {
  std::vector<Vec3> positions;
  std::vector<std::array<Index, 3>> faces;

  Index num_vertices() const { return static_cast<Index>(positions.size()); }
  Index num_faces() const { return static_cast<Index>(faces.size()); }
};

inline constexpr Index he_face(Index h) { return h / 3; }
inline constexpr Index he_next(Index h) { return h - h % 3 + (h % 3 + 1) % 3; }
inline constexpr Index he_prev(Index h) { return h - h % 3 + (h % 3 + 2) % 3; }

/// Halfedge adjacency of a manifold, consistently oriented triangle mesh.
class Connectivity {
 public:
  Connectivity() = default;
  /// Builds the adjacency. Throws TopologyError when an edge has more than two faces, or two
  /// faces traverse an edge in the same direction (inconsistent orientation).
  explicit Connectivity(const TriMesh& mesh);

  Index num_halfedges() const { return static_cast<Index>(opposite_.size()); }
  Index opposite(Index h) const { return opposite_[h]; }
  bool is_boundary(Index h) const { return opposite_[h] == kNone; }
  Index source(Index h) const { return source_[h]; }
  Index target(Index h) const { return source_[he_next(h)]; }
  /// The face across halfedge h, or kNone.
  Index across(Index h) const { return opposite_[h] == kNone ? kNone : he_face(opposite_[h]); }

  /// One halfedge leaving v; for a boundary vertex the boundary halfedge leaving it, whose face
  /// is first in counter-clockwise order around v. kNone for an isolated vertex. Rotating
  /// counter-clockwise around source(h): opposite(prev(h)).
  Index vertex_halfedge(Index v) const { return vertex_he_[v]; }
  /// Number of edges at v (faces + 1 on a boundary vertex).
  int valence(Index v) const;
  bool is_boundary_vertex(Index v) const;
  /// Number of undirected edges; boundary edges.
  Index num_edges() const { return num_edges_; }
  Index num_boundary_edges() const { return num_boundary_edges_; }
  /// Number of boundary loops.
  Index num_boundary_loops() const;
  /// Edge-connected components of faces: label per face, and the count.
  std::vector<Index> face_components(Index* count) const;

 private:
  std::vector<Index> source_;  // source vertex of each halfedge (a copy: no pointer into the mesh)
  std::vector<Index> opposite_;
  std::vector<Index> vertex_he_;
  Index num_edges_ = 0;
  Index num_boundary_edges_ = 0;
};

/// Face centroid and area.
/// The axis-aligned bounding box of all positions (lo = hi = origin for a mesh without any).
void bounding_box(const TriMesh& m, Vec3& lo, Vec3& hi);
Vec3 face_centroid(const TriMesh& m, Index f);
double face_area(const TriMesh& m, Index f);
Vec3 face_normal(const TriMesh& m, Index f);  // unit, zero for a degenerate face
/// Whether the edge between halfedge h and its opposite o is a crease: both faces non-degenerate
/// and their unit normals' dot product below cos_angle (the cosine of the crease angle).
bool is_crease_edge(const TriMesh& m, Index h, Index o, double cos_angle);

/// Topological summary of a mesh (manifold meshes only).
struct Topology {
  Index vertices = 0, faces = 0, edges = 0, components = 0, boundary_loops = 0;
  int euler = 0;  ///< V - E + F
  int genus = 0;  ///< (2C - chi - loops) / 2
};
Topology topology(const TriMesh& m, const Connectivity& c);

}  // namespace surftex
