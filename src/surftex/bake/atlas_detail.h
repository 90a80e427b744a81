// Internal to the atlas (atlas.cpp, atlas_cgal.cpp): not part of the library's interface.
#pragma once

#include <array>
#include <vector>

#include "surftex/mesh/trimesh.h"

namespace surftex::atlas_detail {

/// LSCM (CGAL) of a chart given as its own small mesh (a topological disk): one (u, v) per
/// vertex. False when CGAL fails; the caller checks for folds.
bool flatten_lscm(const TriMesh& chart, std::vector<std::array<double, 2>>& uv);

}  // namespace surftex::atlas_detail
