// Direction fields on a face hierarchy, for oriented synthesis (docs/direction.md).
//
// The field says, per face of every level, where the sample's rightward axis should point.
// It is an n-direction field (n = the sample's rotational symmetry, 1, 2, 4 or 6): a
// direction and its turns by 360/n degrees are the same. Each face carries a tangent frame
// (face_frame: e0 towards the midpoint of the face's halfedge 0, e1 = n x e0) and the field
// is stored as one angle in that frame. Internally a direction at angle t is the unit complex
// number exp(i n t), so that the n equivalent directions are one number and averaging is
// addition (the standard representation of n-RoSy fields: Ray, Vallet, Li, Levy, "N-Symmetry
// Direction Field Design", ACM TOG 2008; Knoeppel, Crane, Pinkall, Schroeder, "Globally
// Optimal Direction Fields", SIGGRAPH 2013), carried between edge-adjacent faces by the
// discrete Levi-Civita connection (the angle of the shared edge in both frames).
//
// Filling and smoothing follow Turk 2001 ("Texture Synthesis on Surfaces", section 3): the
// user's vectors, given on the finest level, are pulled down the hierarchy (a parent sums its
// children), diffused on the coarsest level until every face has a direction, and pushed back
// up (a child starts from its parent), with a few smoothing sweeps per level. Where the
// topology forces singularities (a world axis projected on a sphere vanishes at two poles),
// the diffusion fills the faces around them from their neighbours.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "surftex/hierarchy/face_hierarchy.h"

namespace surftex {

enum class DirectionKind {
  kNone,     ///< isotropic synthesis (no field)
  kAxis,     ///< a world axis projected onto each face's tangent plane
  kAngle,    ///< planes: the rightward axis turned `angle_deg` counter-clockwise (as seen)
  kVectors,  ///< user vectors at points (a JSON file or a PLY's per-vertex vectors), filled over the surface
  kCurvature,  ///< the direction of least curvature (smoothed principal directions; even symmetry)
};

struct DirectionVector {
  Vec3 point, vector;
};

struct DirectionSpec {
  DirectionKind kind = DirectionKind::kNone;
  int axis = 0;            ///< kAxis: 0 x, 1 y, 2 z
  double angle_deg = 0;    ///< kAngle
  std::vector<DirectionVector> vectors;  ///< kVectors
  int symmetry = 1;        ///< 1, 2, 4 or 6
  /// kVectors read from a PLY: its number of vertices, which must be the input mesh's
  /// (check_vertex_count); -1 otherwise.
  std::int64_t vertex_count = -1;

  bool enabled() const { return kind != DirectionKind::kNone; }
};

/// Parses the --direction argument: "x", "y", "z", "curvature", a number of degrees, the path
/// of a JSON file holding a list of {"point": [x, y, z], "vector": [x, y, z]}, or of a PLY
/// whose vertices carry properties vx, vy, vz (read_ply_vertex_vectors; `vertex_count` is the
/// number of its vertices). \throw InvalidArgument (one line) for anything else, IoError for
/// an unreadable file, FormatError for a malformed one.
DirectionSpec parse_direction(const std::string& arg, int symmetry = 1);

/// Throws InvalidArgument unless s is 1, 2, 4 or 6.
void check_symmetry(int s);

/// Per-vertex vectors of a PLY (properties vx, vy, vz, float or double, beside x, y, z),
/// read with CGAL's PLY reader (direction_ply.cpp): one {position, vector} per vertex with a
/// non-zero vector. \throw IoError unreadable, FormatError not a PLY or without vx vy vz.
std::vector<DirectionVector> read_ply_vertex_vectors(const std::string& path, std::int64_t* vertex_count);

/// A spec read from a PLY must have one vertex per vertex of the input mesh: \throw
/// InvalidArgument (one line) when `spec.vertex_count` (>= 0) differs from `mesh_vertices`.
void check_vertex_count(const DirectionSpec& spec, std::int64_t mesh_vertices);

/// The tangent frame of face f: e0 the unit vector from the centroid towards the midpoint of
/// halfedge 0, n the unit normal (counter-clockwise orientation), e1 = n x e0.
void face_frame(const HierarchyLevel& L, Index f, Vec3& e0, Vec3& e1, Vec3& n);

/// Angle (radians) of vector v in face f's frame, after projection onto the tangent plane.
double angle_in_frame(const HierarchyLevel& L, Index f, const Vec3& v);

struct DirectionFieldOptions {
  int coarsest_sweeps = 200;  ///< diffusion sweeps on level 0
  int level_sweeps = 3;       ///< smoothing sweeps on every finer level after the push
  double data_weight = 4.0;   ///< weight of a face's own data against its neighbours' sum
};

/// One n-direction field per level of the hierarchy.
struct DirectionField {
  int symmetry = 1;
  /// angle[k][f]: the field's direction in face f's frame (radians, one of the n equivalent
  /// ones, in [0, 2 pi / n)); NaN where no direction could be found (no data on the face's
  /// component).
  std::vector<std::vector<float>> angle;

  /// The field at face f of level k as a unit 3-D tangent vector (zero where undefined).
  Vec3 vector(const FaceHierarchy& H, int k, Index f) const;
};

/// Computes the field of `spec` on every level of `H` (pull / diffuse / push). Deterministic,
/// whatever the number of threads. \throw InvalidArgument for a spec that does not apply
/// (kNone; kAngle on a surface that is not the z = 0 plane; no user vectors; kCurvature with
/// symmetry 1, or on a surface without curvature anywhere).
///
/// kCurvature (Rusinkiewicz, "Estimating Curvatures and Their Derivatives on Triangle Meshes",
/// 3DPVT 2004, section 3): per finest face the second fundamental form II = [e f; f g] in the
/// face's frame, the least-squares fit of II (p_j - p_i) = n_j - n_i over its three edges
/// (vertex normals: area-weighted face normals). Its eigenvectors are the principal directions;
/// the data is the one of smaller |curvature| (along a trunk, a table leg or any tube: the axis,
/// where grain runs), weighted by the anisotropy (|k_big| - |k_small|) / (|k_big| + |k_small| + k0),
/// k0 = 1 / the bounding box diagonal (flat and umbilic regions get no say and are filled from
/// their neighbours); then pull, diffuse, push as for any data.
DirectionField compute_direction_field(const FaceHierarchy& H, const DirectionSpec& spec,
                                       const DirectionFieldOptions& options = {});

}  // namespace surftex
