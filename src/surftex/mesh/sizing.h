// Hierarchy sizing: how many faces the base G_0 gets, from the finest level's face count or
// from the sample's scale on the surface (docs/remeshing.md, "Face counts from the command line").
// Plain C++ (no CGAL): the remesher (remesh.h) only receives the number.
#pragma once

#include <cstdint>

#include "surftex/mesh/trimesh.h"

namespace surftex {

/// Smallest base face count base_target_faces returns: an icosahedron.
inline constexpr std::int64_t kMinBaseFaces = 20;

/// Base faces for a hierarchy of `levels` levels whose finest level has about `finest_faces`
/// faces: finest_faces / 4^(levels - 1), rounded, at least kMinBaseFaces.
/// Throws InvalidArgument for levels < 1 or finest_faces <= 0.
std::int64_t base_target_faces(std::int64_t finest_faces, int levels);

/// Finest face count for `--scale S`: the sample image (sample_px pixels wide) covers a width
/// S of the surface (mesh units), so one pixel is s = S / sample_px long on the surface. The
/// finest analysis grid has rows one pixel high, so a sample face is an equilateral triangle
/// of side 2 / sqrt(3) px and area sqrt(3) / 3 px^2; one finest surface face should have that
/// area: faces = surface area / (s^2 sqrt(3) / 3), rounded, at least 1.
/// Throws InvalidArgument for S <= 0, sample_px <= 0 or a surface of zero area.
std::int64_t faces_for_scale(const TriMesh& surface, double sample_width_on_surface, int sample_px);

}  // namespace surftex
