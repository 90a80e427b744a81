// Meshes in any unit: a power-of-two rescaling that brings absurd coordinates (a model 1e30
// units across, or 1e-30) into a range where the remesher (CGAL's filtered predicates) and the
// method's own geometry (squared lengths and areas, float centroids) neither overflow nor
// underflow, and back. Scaling by 2^k is exact in binary floating point (no rounding, barring
// overflow or subnormals), so mapping back gives the positions the method computed, in the
// file's units, bit for bit; and meshes of ordinary size are not touched at all.
#pragma once

#include "surftex/mesh/trimesh.h"

namespace surftex {

/// Meshes whose bounding box's largest side lies in [2^-kUnitRangeLog2, 2^kUnitRangeLog2] are
/// left as they are.
inline constexpr int kUnitRangeLog2 = 20;

/// The exponent k such that positions * 2^-k have a largest bounding-box side in [1, 2), or 0
/// when the mesh is of ordinary size (above) or has no extent. \pre finite positions.
int unit_exponent(const TriMesh& mesh);

/// positions *= 2^exponent (std::ldexp: exact).
void scale_by_power_of_two(TriMesh& mesh, int exponent);

}  // namespace surftex
