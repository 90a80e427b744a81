// Orientation of a texture image (surftex eval, docs/direction.md "How it is measured"): the
// structure tensor of the grey image, averaged over the image,
//     J = mean over pixels of [gx^2, gx gy; gx gy, gy^2]
// (derivatives of a Gaussian of 1 px: the grey image smoothed, then central differences, so
// that pixel noise does not read as isotropic structure; the mean of a smoothed tensor is the mean of the tensor, so no window
// is needed for one figure per image). Its eigenvalues l1 >= l2 give the coherence
// (l1 - l2) / (l1 + l2): 0 for an isotropic texture, 1 for perfect stripes. The stripes run
// across the dominant gradient: their angle, counter-clockwise as seen, in [0, 180), is the
// gradient's angle 0.5 atan2(2 Jxy, Jxx - Jyy) plus 90 degrees (Bigun and Granlund 1987;
// Kass and Witkin 1987).
#pragma once

#include <optional>

#include "surftex/hierarchy/face_hierarchy.h"
#include "surftex/image/image.h"

namespace surftex {

struct StructureOrientation {
  double angle_deg = 0;  ///< the stripes' direction, counter-clockwise as seen, [0, 180)
  double coherence = 0;  ///< (l1 - l2) / (l1 + l2), 0 for a flat image
};

/// \throw InvalidArgument for an image smaller than 3 x 3.
StructureOrientation structure_orientation(const Image& img);

struct OrientationReport {
  double angle_deg_result = 0, angle_deg_sample = 0;
  /// |result - (sample + asked)| mod 180, asked = the --direction DEG of the run (0 when none).
  double angle_error_deg = 0;
  double coherence_result = 0, coherence_sample = 0, coherence_ratio = 0;
  std::optional<double> asked_deg;
};

OrientationReport compare_orientation(const Image& result, const Image& sample, std::optional<double> asked_deg);

/// The same measure on a mesh, in the frame the direction field gives each face
/// (docs/direction.md "How it is measured"): per face f with a defined field angle a_f, the
/// frame u = the field's direction (the sample's rightward axis), v = n x u; the grey gradient
/// there is the least-squares fit of grey(g) - grey(f) = grad . (c_g - c_f) over the faces g
/// sharing a vertex with f (centroid offsets projected onto f's tangent plane). The tensor
/// J = sum over faces of area * grad grad^T, accumulated in these frames, gives angle and
/// coherence as on an image: the angle is the stripes' direction relative to the field, as the
/// sample's is relative to its rightward axis. Faces without a field angle (NaN) or with a
/// degenerate fit are left out. 	hrow InvalidArgument sizes that do not match the level.
StructureOrientation mesh_structure_orientation(const HierarchyLevel& level, const FaceSignal& colours,
                                                const std::vector<float>& field_angle);

/// A mesh result against the sample: mesh_structure_orientation against structure_orientation
/// of the sample (asked_deg stays empty: the field is the asked direction).
OrientationReport compare_mesh_orientation(const HierarchyLevel& level, const FaceSignal& colours,
                                           const std::vector<float>& field_angle, const Image& sample);

}  // namespace surftex
