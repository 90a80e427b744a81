// Synthesis targets that are not surfaces: a planar grid covering an N x N image.
#pragma once

#include <string>

#include "surftex/hierarchy/face_hierarchy.h"
#include "surftex/image/image.h"

namespace surftex {

/// A planar triangular grid for an n x n output at the sample's own texel scale: the finest
/// level has rows of height one pixel, like the sample's finest analysis grid (section 4.6).
/// The grid covers [-margin, n + margin] horizontally so that every pixel centre of the
/// n x n image lies inside a face, and ceil(n / 2^(K-1)) * 2^(K-1) rows vertically.
FaceHierarchy plane_target(int n, int levels);

/// How a planar result's faces become pixels (docs/metrics.md, "The grid round trip").
enum class PlaneRender {
  kNearest,  ///< each pixel the face under its centre (rasterise_level): blurs the top octave
  kInverse,  ///< the image whose section-4.6 resampling is the faces (rasterise_level_inverse); the jobs' default
};

/// "nearest" or "inverse". \throw InvalidArgument anything else.
PlaneRender parse_plane_render(const std::string& name);

/// The finest level of a plane_target hierarchy, rasterised back to an n x n image.
Image plane_image(const FaceHierarchy& plane, const FaceSignal& finest, int n,
                  PlaneRender render = PlaneRender::kNearest);

}  // namespace surftex
