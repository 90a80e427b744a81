// Quality and topology statistics of a triangle mesh, for `surftex info`, tests and reports.
//
// What the paper (section 4.2) asks of a base mesh, each as a number: near-equilateral faces
// (min_angle_deg), near-equal areas (area_cv), even edge lengths (edge_length_cv), most
// vertices of valence 6 (valence_histogram), even valences so the faces can be two-coloured
// (odd_valence, coloring_conflicts), topology kept (components, boundary_loops, genus).
#pragma once

#include <map>
#include <string>

#include "surftex/mesh/displace.h"
#include "surftex/mesh/trimesh.h"

namespace surftex {

struct MeshStats {
  Index vertices = 0;  ///< referenced vertices (unreferenced ones are not counted)
  Index faces = 0;
  /// Topology; -1 where the mesh is not manifold (Connectivity refused it).
  Index components = -1;
  Index boundary_loops = -1;
  int genus = -1;
  bool manifold = false;
  /// Interior vertices only: valence -> number of vertices (empty for a non-manifold mesh).
  std::map<int, Index> valence_histogram;
  Index interior_vertices = 0;
  /// Fraction of interior vertices with valence 6 (0 when there are none).
  double valence6_fraction = 0;
  /// Interior vertices of odd valence: each one forces a two-colouring conflict nearby.
  Index odd_valence = 0;
  /// Edges whose two faces get the same colour under surftex::two_colour. -1 (not computed)
  /// from compute_mesh_stats, which is below the hierarchy; compute_base_stats
  /// (hierarchy/base_stats.h) fills it in for a manifold mesh.
  Index coloring_conflicts = -1;
  /// Smallest and largest interior angle over all faces, degrees.
  double min_angle_deg = 0;
  double max_angle_deg = 0;
  /// Coefficient of variation (standard deviation / mean) of edge lengths and face areas.
  double edge_length_cv = 0;
  double area_cv = 0;
  double mean_edge_length = 0;
  double total_area = 0;
  /// Time spent producing the mesh (loading or remeshing), filled in by the caller; not
  /// measured by compute_mesh_stats.
  double seconds = 0;
};

/// Computes every field but `seconds` and `coloring_conflicts` (see compute_base_stats). Never
/// throws on a non-manifold mesh: the topological fields are then -1 and `manifold` is false;
/// the geometric ones are still filled.
MeshStats compute_mesh_stats(const TriMesh& mesh);

/// One JSON object with the keys vertices, faces, components, boundary_loops, genus,
/// manifold, valence_histogram (object: "valence" -> count), interior_vertices,
/// valence6_fraction, odd_valence, coloring_conflicts, min_angle_deg, max_angle_deg,
/// edge_length_cv, area_cv, mean_edge_length, total_area, seconds. Fields that are -1
/// (not defined for a non-manifold mesh) are written as null.
std::string mesh_stats_json(const MeshStats& stats, int indent = 2);

/// The finest level against the input (displace.h): {"faces", "min_angle_deg",
/// "flipped_faces", "fidelity": {"mean_pct", "max_pct", "input_to_result_max_pct",
/// "result_to_input_max_pct"}, "seconds"}.
std::string surface_fit_json(const SurfaceFit& fit, int indent = 2);

/// The object printed by `surftex info MESH [--faces N] [--json]`: {"input": {...}} and, when
/// `remeshed` is given, "remeshed": {...}, each as in mesh_stats_json; with `finest` (the
/// hierarchy's finest level, `--levels K`), "finest": {...} as in surface_fit_json.
std::string info_json(const MeshStats& input, const MeshStats* remeshed, int indent = 2,
                      const SurfaceFit* finest = nullptr);

/// The same content as a few human-readable lines (one block per mesh), ending in a newline.
std::string mesh_stats_text(const MeshStats& stats, const std::string& title);
std::string info_text(const MeshStats& input, const MeshStats* remeshed, const SurfaceFit* finest = nullptr);

}  // namespace surftex
