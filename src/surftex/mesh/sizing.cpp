#include "surftex/mesh/sizing.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "surftex/core/error.h"

namespace surftex {

std::int64_t base_target_faces(std::int64_t finest_faces, int levels) {
  if (levels < 1) throw InvalidArgument("base_target_faces: levels must be >= 1 (got " + std::to_string(levels) + ")");
  if (levels > 16) throw InvalidArgument("base_target_faces: levels must be <= 16 (got " + std::to_string(levels) + ")");
  if (finest_faces <= 0)
    throw InvalidArgument("base_target_faces: finest_faces must be > 0 (got " + std::to_string(finest_faces) + ")");
  const double base = static_cast<double>(finest_faces) / std::pow(4.0, levels - 1);
  return std::max<std::int64_t>(kMinBaseFaces, std::llround(base));
}

std::int64_t faces_for_scale(const TriMesh& surface, double sample_width_on_surface, int sample_px) {
  if (!(sample_width_on_surface > 0) || !std::isfinite(sample_width_on_surface))
    throw InvalidArgument("faces_for_scale: the sample width on the surface (--scale) must be > 0 and finite");
  if (sample_px <= 0) throw InvalidArgument("faces_for_scale: sample_px must be > 0 (got " + std::to_string(sample_px) + ")");
  double area = 0;
  for (Index f = 0; f < surface.num_faces(); ++f) area += face_area(surface, f);
  if (!(area > 0)) throw InvalidArgument("faces_for_scale: the surface has zero area");
  const double texel = sample_width_on_surface / sample_px;
  const double faces = area / (texel * texel * std::sqrt(3.0) / 3.0);
  if (!(faces < 9e18)) throw InvalidArgument("faces_for_scale: --scale is so small that the face count overflows");
  return std::max<std::int64_t>(1, std::llround(faces));
}

}  // namespace surftex
