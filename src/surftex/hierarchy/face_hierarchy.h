// FaceHierarchy: the one multiresolution structure of surftex (paper sections 4.3-4.6).
//
// Level 0 is the coarsest triangulation (the remeshed base G_0 on a surface, or the r-row grid
// of a sample); level k+1 is the 1-to-4 subdivision of level k, so fine face 4f is the centre
// child of coarse face f and 4f+1+i its corner child at corner i (see mesh/subdivide.h).
// The same class carries the analysis side (planar triangular grids made from the sample)
// and the synthesis side (the subdivided surface): convolution, reduce/project, Laplacian
// transforms and ordered neighbourhoods are written once, against this class.
#pragma once

#include <cstdint>
#include <vector>

#include "surftex/mesh/displace.h"
#include "surftex/mesh/subdivide.h"
#include "surftex/mesh/trimesh.h"

namespace surftex {

/// Two-colouring of faces (section 4.4): the centre child takes the parent's colour, the
/// corner children the opposite one. White children receive their parent's value on upsampling.
enum class FaceColour : std::uint8_t { kWhite = 0, kBlack = 1 };

struct HierarchyLevel {
  TriMesh mesh;
  Connectivity conn;
  std::vector<Vec3> centroid;
  std::vector<double> area;
  std::vector<FaceColour> colour;
  /// Largest centroid distance between edge-adjacent faces (section 4.5).
  double sigma = 0;
  /// Edges whose two faces have the same colour.
  Index colour_conflicts = 0;

  Index num_faces() const { return mesh.num_faces(); }
};

/// How from_base builds the levels above the base.
struct HierarchyOptions {
  /// The surface the levels sample (Lee, Moreton and Hoppe 2000; mesh/displace.h): when set,
  /// each level is subdivided from the one before and its new vertices are then displaced onto
  /// this surface (SurfaceReference::displace), so every level lies on the user's surface and
  /// centroids, areas and sigma are those of the displaced positions. Null: plain subdivision
  /// (the planar sample grids, and callers whose base is the whole surface).
  const SurfaceReference* reference = nullptr;
  /// Crease flags per base halfedge for the displacement; empty: the reference's
  /// crease_halfedges of the base.
  std::vector<char> base_creases;
  /// Receives one report per displaced level (levels 1..K-1) when not null.
  std::vector<DisplaceReport>* reports = nullptr;
};

class FaceHierarchy {
 public:
  FaceHierarchy() = default;

  /// Builds K levels from a base triangulation by repeated subdivision with `rule`.
  /// The base colouring is the proper two-colouring where one exists, else a colouring with
  /// few conflicting edges (greedy plus local improvement); see base_colour_conflicts().
  /// Throws TopologyError for a non-manifold base, InvalidArgument for levels < 1.
  static FaceHierarchy from_base(TriMesh base, int levels, SubdivisionRule rule);
  /// The same, with the levels displaced onto opts.reference when it is set.
  static FaceHierarchy from_base(TriMesh base, int levels, SubdivisionRule rule, const HierarchyOptions& opts);

  /// A hierarchy whose levels are given (coarsest first), positions included: level k+1 must
  /// have the faces of the 1-to-4 subdivision of level k in surftex's numbering, and the
  /// coarse vertices first (as from_base makes them, displaced or not). Colours as from_base.
  /// Throws InvalidArgument when a level does not follow the numbering, TopologyError for a
  /// non-manifold base.
  static FaceHierarchy from_levels(std::vector<TriMesh> levels);

  /// A planar regular triangular grid (section 4.6, docs/method.md "Sample image to triangular
  /// grids"): `base_rows` rows of equilateral triangles of height (y1 - y0) / base_rows covering
  /// the rectangle [x0, x1] x [y0, y1] in the z = 0 plane (every triangle of the lattice whose
  /// vertices lie in the rectangle), refined by midpoint splits into K levels, so level k has
  /// base_rows * 2^k rows. Faces are counter-clockwise seen from +z.
  static FaceHierarchy planar_grid(int base_rows, double x0, double y0, double x1, double y1, int levels);

  int num_levels() const { return static_cast<int>(levels_.size()); }
  const HierarchyLevel& level(int k) const { return levels_[k]; }
  const HierarchyLevel& finest() const { return levels_.back(); }
  Index base_colour_conflicts() const { return levels_.empty() ? 0 : levels_[0].colour_conflicts; }

 private:
  static FaceHierarchy build(std::vector<TriMesh> given, int levels, SubdivisionRule rule, const HierarchyOptions& opts);
  std::vector<HierarchyLevel> levels_;
};

/// A two-colouring of the faces of a mesh with as few conflicting edges as can be found:
/// breadth-first colouring, then flips of single faces while a flip reduces conflicts.
/// Exact (0 conflicts) whenever the dual graph is bipartite.
std::vector<FaceColour> two_colour(const Connectivity& conn, Index num_faces, Index* conflicts);

/// Number of edges whose faces share a colour.
Index count_colour_conflicts(const Connectivity& conn, const std::vector<FaceColour>& colour);

}  // namespace surftex
