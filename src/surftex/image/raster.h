// Images <-> per-face signals of planar hierarchy levels (paper section 4.6, docs/method.md
// "Sample image to triangular grids").
//
// Geometry convention (that of FaceHierarchy::planar_grid): x to the right, y UP, z = 0, one
// geometry unit = one pixel. An image of W x H pixels occupies [0, W] x [0, H]; its row 0 (the
// top row) is the strip y in [H - 1, H]. Geometry point (x, y) is therefore at image pixel
// coordinates (x, H - y) in the sense of sample_bilinear. z is ignored.
#pragma once

#include <cstdint>
#include <vector>

#include "surftex/core/types.h"
#include "surftex/hierarchy/face_hierarchy.h"
#include "surftex/image/image.h"

namespace surftex {

/// One value per face of `level`: the bilinear interpolation of `img` at the face centroid
/// (clamp-to-edge outside the image). \throw InvalidArgument for an empty image.
FaceSignal sample_image_onto_level(const Image& img, const HierarchyLevel& level);

/// Rasterises `signal` (one value per face of `level`) into a width x height image that shows
/// the geometry window [x0, x0 + width] x [y0, y0 + height]: pixel (i, j) (row 0 at the top)
/// has its centre at geometry (x0 + i + 0.5, y0 + height - j - 0.5) and takes the value of the
/// face that contains that centre.
///
/// Tie rule: a centre exactly on an edge belongs to the face for which that edge is a top or
/// left edge (the usual top-left rule, here with y up). Edge functions are evaluated with the
/// edge's endpoints in one canonical order, so two faces sharing an edge get exactly opposite
/// values and each centre goes to exactly one of them. Where faces overlap (a level that is not
/// a planar tiling) the face with the smallest index wins.
///
/// Pixels covered by no face (the zig-zag left and right borders of a triangular grid) take
/// the value of the nearest covered pixel, found by a breadth-first dilation over 4-neighbours
/// seeded by all covered pixels in row-major order (so city-block nearest, ties resolved by
/// that order: deterministic). If `covered` is given it receives width * height flags, 1 where
/// a face covered the pixel centre.
/// \throw InvalidArgument signal.size() != level.num_faces(), width or height < 1, or no
///        pixel centre inside any face.
Image rasterise_level(const HierarchyLevel& level, const FaceSignal& signal, int width, int height,
                      double x0 = 0, double y0 = 0, std::vector<std::uint8_t>* covered = nullptr);

/// The inverse of sample_image_onto_level: the width x height image I (showing the geometry
/// window [0, width] x [0, height]) whose section-4.6 resampling (bilinear at the face
/// centroids, clamp-to-edge) is nearest `signal` in least squares, over the faces whose
/// centroid lies in the window:
///
///     I = argmin sum_f |bilinear(I, centroid_f) - signal_f|^2,   per channel,
///
/// clamped to [0, 1]. Solved by conjugate gradients on the normal equations (CGLS: Hestenes &
/// Stiefel 1952, in the form of Bjorck 1996, section 7.4), started from rasterise_level's
/// image, until the normal-equation residual falls below 1e-7 of its start or after
/// `max_iterations`. On the planar grids of section 4.6 (about 1.7 faces per pixel) the system
/// is overdetermined and well conditioned: the image that was resampled comes back (to float
/// precision in a dozen iterations), where rasterise_level's nearest face blurs and jitters it
/// (docs/metrics.md, "The grid round trip"). Sequential: the same bytes on any thread count.
/// \throw InvalidArgument as rasterise_level, or no face centroid in the window.
Image rasterise_level_inverse(const HierarchyLevel& level, const FaceSignal& signal, int width, int height,
                              int max_iterations = 200);

}  // namespace surftex
