// Texture coordinates per face corner (a mesh's UV layout), as read from a file or made by the
// atlas (bake/atlas.h). Per corner, not per vertex: a UV seam is an edge whose two faces give
// its vertices different coordinates, while the 3-D vertex stays one.
//
// Convention: OpenGL / OBJ / assimp, u to the right, v UP, (0, 0) the image's bottom-left
// corner. The glTF writer stores 1 - v (glTF puts (0, 0) at the top-left).
#pragma once

#include <array>
#include <vector>

#include "surftex/mesh/trimesh.h"

namespace surftex {

using UV = std::array<float, 2>;
/// corner_uvs[f][i]: the coordinates of corner i of face f (empty: the mesh has none).
using CornerUVs = std::vector<std::array<UV, 3>>;

/// Carries per-corner UVs from `raw` (as read: faces and UVs in the file's order) to
/// `repaired` (the same mesh after repair_mesh: faces dropped, reordered, flipped, vertices
/// split or removed, positions unchanged). Each repaired face is matched to the first raw face
/// with the same three positions (bit for bit, any order), and its corners take that face's
/// UVs corner by corner, so a flipped face keeps each vertex's coordinates.
/// \throw InvalidArgument raw_uvs.size() != raw.num_faces(), or a repaired face that matches
///                        no raw face (it was not made by repair_mesh from raw).
CornerUVs carry_corner_uvs(const TriMesh& raw, const CornerUVs& raw_uvs, const TriMesh& repaired);

}  // namespace surftex
