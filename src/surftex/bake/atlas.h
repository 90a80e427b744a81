// A texture atlas for a mesh without UVs: charts, each flattened, packed into one square.
//
//  1. Charts by normal-cone region growing: from the lowest-numbered free face, faces join
//     across edges, the one closest in normal to the chart's area-weighted mean first (a
//     priority queue), while their normal stays within max_normal_angle_deg of that mean,
//     and only where the chart stays a topological disk (a face joins along one edge with a
//     new third vertex, or along two edges), which is what the flattening needs. A nearly
//     flat chart flattens with little stretch. Then the boundaries are smoothed: a face with
//     two edges on another chart moves there (within that chart's cone, both staying disks).
//  1b. Merging (with merge_max_stretch > 0): the charts after step 2's splitting (at
//     convexity max(split_below_convexity, merge_min_convexity)) are merged pairwise while the
//     union stays a disk that LSCM flattens without a fold or a self-crossing boundary, with
//     L2 stretch <= merge_max_stretch and convexity >= merge_min_convexity, and its padded
//     footprint (convex hull grown by the gutter, estimated at the final scale) is smaller
//     than its parts' together: every chart costs a gutter around it, which at small
//     textures eats much of the square. Two layouts are made, without and with a cap on a
//     merged chart's span (0.35 of the square's side), and the one that covers more is kept.
//  2. Each chart is flattened with CGAL's LSCM (Levy et al., "Least squares conformal maps
//     for automatic texture atlas generation", SIGGRAPH 2002; CGAL Surface_mesh_
//     parameterization), falling back to the orthographic projection on its mean-normal
//     plane when LSCM fails or folds a triangle, and scaled so that its 2-D area equals its
//     3-D area: every chart gets the same texel density. A chart far from convex (UV area
//     below split_below_convexity of its convex hull's: a curved band, as on a tube, whose
//     bend no other chart fills) is split in two between its two farthest faces (geodesic
//     Voronoi on the face graph) and the halves flattened again, recursively.
//  3. Each chart is turned to its smallest bounding box (5-degree steps); the charts' padded
//     footprints (the cells of a 512 x 512 grid whose centres lie close enough to
//     the chart that two disjoint footprints keep the charts gutter_texels apart) are packed
//     bottom-left-fill on an occupancy bitmap, largest footprint first, each at the lowest
//     then leftmost place where one of its four quarter turns meets no occupied cell (charts
//     nest into each other's concavities), with other orders (longest side, box area,
//     shortest side, half perimeter) where the first fails; the common scale is the largest
//     that fits (bisection), and the layout is then scaled up to fill the square (u and v by
//     factors that differ by at most max_anisotropy).
//
// The quality measure is Sander et al.'s L2 stretch ("Texture mapping progressive meshes",
// SIGGRAPH 2001, section 3), normalised so that 1 is an isometry up to one global scale.
#pragma once

#include <cstdint>
#include <vector>

#include "surftex/mesh/trimesh.h"
#include "surftex/mesh/uv.h"

namespace surftex {

struct AtlasOptions {
  int texture_size = 1024;           ///< the texture the atlas is made for (gutters are in its texels)
  int gutter_texels = 2;             ///< empty texels at least between two charts' footprints
  double max_normal_angle_deg = 40;  ///< the normal cone of a chart (half angle)
  double split_below_convexity = 0.7;  ///< charts whose UV area / hull area is lower are split
  Index split_min_faces = 16;          ///< charts with fewer faces are never split
  double merge_max_stretch = 1.08;     ///< neighbouring charts merge while their L2 stretch stays below (0: never)
  double merge_min_convexity = 0.8;    ///< ... and their UV area / hull area stays above
  double max_anisotropy = 1.2;         ///< the final scale-up's u and v factors may differ by this (1: uniform)
};

struct AtlasReport {
  Index charts = 0;
  Index projected_charts = 0;   ///< flattened by projection (LSCM failed or folded)
  Index split_charts = 0;       ///< charts split in two for being far from convex
  Index merged_charts = 0;      ///< merges of two neighbouring charts (step 1b)
  double coverage = 0;          ///< the charts' UV area / the unit square
  double l2_stretch = 0;        ///< l2_stretch() of the result
  double density_min = 0, density_max = 0;  ///< per chart sqrt(UV area / 3-D area), / their mean
  double seconds = 0;
};

/// Charts of `mesh` (step 1): a chart id per face, ids 0..count-1 in order of their first face.
std::vector<Index> segment_charts(const TriMesh& mesh, double max_normal_angle_deg, Index* count);

/// Makes the atlas (steps 1-3). The mesh must be manifold (Connectivity).
/// \throw InvalidArgument an empty mesh, texture_size < 16, gutter_texels < 0, an angle
///        outside (0, 90); TopologyError a non-manifold mesh.
CornerUVs make_atlas(const TriMesh& mesh, const AtlasOptions& options = {}, AtlasReport* report = nullptr,
                     std::vector<Index>* chart_of_face = nullptr);

/// Sander et al. 2001 L2 stretch of the whole layout, normalised: sqrt(sum_T A(T) L2(T)^2 /
/// sum_T A(T)) * sqrt(sum_T A'(T) / sum_T A(T)), A the 3-D and A' the UV areas, L2(T) =
/// sqrt((a + c) / 2) with a, c the squared lengths of the 3-D derivatives along u and v.
/// Faces with a zero-area UV triangle are left out. \throw InvalidArgument sizes differ.
double l2_stretch(const TriMesh& mesh, const CornerUVs& uvs);

}  // namespace surftex
