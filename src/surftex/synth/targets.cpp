#include "surftex/synth/targets.h"

#include <cmath>
#include <string>

#include "surftex/core/error.h"
#include "surftex/image/raster.h"

namespace surftex {

FaceHierarchy plane_target(int n, int levels) {
  if (n < 1) throw InvalidArgument("--plane needs a positive size (got " + std::to_string(n) + ")");
  if (levels < 1) throw InvalidArgument("levels must be at least 1");
  const int unit = 1 << (levels - 1);
  const int rows = (n + unit - 1) / unit;
  const double height = static_cast<double>(rows) * unit;
  const double side0 = 2.0 * unit / std::sqrt(3.0);  // side of a base triangle, in pixels
  return FaceHierarchy::planar_grid(rows, -side0, 0.0, n + side0, height, levels);
}

PlaneRender parse_plane_render(const std::string& name) {
  if (name == "nearest") return PlaneRender::kNearest;
  if (name == "inverse") return PlaneRender::kInverse;
  throw InvalidArgument("unknown --render '" + name + "': use nearest or inverse");
}

Image plane_image(const FaceHierarchy& plane, const FaceSignal& finest, int n, PlaneRender render) {
  // The grid's rows start at y = 0; the image shows its bottom n rows.
  if (render == PlaneRender::kInverse) return rasterise_level_inverse(plane.finest(), finest, n, n);
  return rasterise_level(plane.finest(), finest, n, n, 0.0, 0.0);
}

}  // namespace surftex
