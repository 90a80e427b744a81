// The result side of eval: a synthesised texture as per-face colours on a face hierarchy,
// read from a surftex PLY (coarse levels rebuilt from the face numbering) or from a planar
// image (resampled onto triangular grids like the sample's).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "surftex/core/limits.h"
#include "surftex/hierarchy/face_hierarchy.h"
#include "surftex/image/image.h"

namespace surftex {

/// A result to evaluate.
struct ResultTexture {
  /// K levels when the hierarchy is known (`multilevel`), else only the finest level.
  FaceHierarchy hierarchy;
  /// One or more colourings of hierarchy.finest() (an image gives two: as is and turned by 90
  /// degrees, exactly like the sample's two grids; a mesh gives one).
  std::vector<FaceSignal> signals;
  bool multilevel = false;
  /// Why the result is finest-level only (empty when multilevel).
  std::string note;
  std::string source;  ///< "mesh" or "image"
  /// Image results only: per level, 1 for the faces whose centroid lies on the image (the grid
  /// is wider than the image, like the sample's, and the faces beyond it hold clamp-to-edge
  /// values, not the result). Empty: every face counts.
  std::vector<std::vector<std::uint8_t>> on_image;
  /// Image results only: the (centre-cropped, square) image itself, for the pixel metrics.
  Image image;
};

/// 1 for each face of `level` whose centroid lies in [0, m] x [0, m] (the rule by which the
/// Exemplar keeps faces off its image out of the candidates and of face_values).
std::vector<std::uint8_t> faces_on_square(const HierarchyLevel& level, double m);

/// Rebuilds the coarser levels of a mesh whose faces follow surftex's numbering contract
/// (mesh/subdivide.h: fine face 4f is the centre child of coarse face f, 4f+1+i its corner
/// child at corner i, whose first vertex is the coarse face's vertex i; old vertices keep their
/// indices), as surftex's PLY outputs do: coarse face f = (F[4f+1][0], F[4f+2][0], F[4f+3][0]),
/// coarse vertices = the first max-index + 1 vertices. Each step is verified: subdividing the
/// rebuilt coarse level must give back exactly the finer level's faces (vertex indices and
/// order) and vertex count. Returns `levels` meshes, coarsest first, or an empty vector with
/// the reason in `why_not` when the contract does not hold.
std::vector<TriMesh> rebuild_levels(const TriMesh& finest, int levels, std::string* why_not = nullptr);

/// The subdivision rule whose new vertex positions reproduce `fine` from `coarse` (within 1e-5
/// of the bounding box diagonal, the rounding of positions stored as float), checking the
/// butterfly rule first; false when neither does.
bool detect_subdivision_rule(const TriMesh& coarse, const TriMesh& fine, SubdivisionRule* rule);

/// A result mesh with one colour per finest face. With the contract verified (rebuild_levels
/// and detect_subdivision_rule), the hierarchy is FaceHierarchy::from_base of the rebuilt base
/// with the detected rule, whose finest level is the mesh itself; otherwise a one-level
/// hierarchy of the mesh (finest-level metrics only) and the reason in `note`.
/// \throw InvalidArgument colours.size() != number of faces, levels < 1.
/// \throw TopologyError   the mesh is not manifold and consistently oriented.
ResultTexture result_from_mesh(const TriMesh& finest, const FaceSignal& colours, int levels);

/// A planar result image: centre-cropped to the largest square whose side m is a multiple of
/// 2^(K-1) (cropped, not resampled, so that no detail is blurred), then treated exactly as the
/// sample is (exemplar.cpp): a planar_grid with one pixel per row at the finest level, one base
/// triangle wider than the image on each side, the image and the image turned by 90 degrees
/// sampled at face centroids, and `on_image` marking the faces on the image.
/// \throw InvalidArgument an image smaller than kMinBaseRows * 2^(K-1) pixels.
ResultTexture result_from_image(const Image& img, int levels);

/// result_from_mesh of a PLY (face colours required) or result_from_image of a PNG/JPEG, by
/// extension. \throw IoError, FormatError (a PLY without face colours, an unknown type).
/// The files are read within `limits` (core/limits.h).
ResultTexture load_result(const std::string& path, int levels, const InputLimits& limits = {});

}  // namespace surftex
