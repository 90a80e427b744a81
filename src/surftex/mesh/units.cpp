#include "surftex/mesh/units.h"

#include <algorithm>
#include <cmath>

namespace surftex {

int unit_exponent(const TriMesh& mesh) {
  if (mesh.positions.empty()) return 0;
  Vec3 lo, hi;
  bounding_box(mesh, lo, hi);
  // Halved before subtracting: hi - lo may overflow for coordinates near the double range.
  const double half = std::max({hi.x / 2 - lo.x / 2, hi.y / 2 - lo.y / 2, hi.z / 2 - lo.z / 2});
  if (!(half > 0) || !std::isfinite(half)) return 0;
  const int e = std::ilogb(half) + 1;  // largest side = 2 * half in [2^e, 2^(e+1))
  return (e >= -kUnitRangeLog2 && e <= kUnitRangeLog2) ? 0 : e;
}

void scale_by_power_of_two(TriMesh& mesh, int exponent) {
  if (exponent == 0) return;
  for (Vec3& p : mesh.positions) p = {std::ldexp(p.x, exponent), std::ldexp(p.y, exponent), std::ldexp(p.z, exponent)};
}

}  // namespace surftex
