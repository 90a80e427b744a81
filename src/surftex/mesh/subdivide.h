// 1-to-4 subdivision with explicit parent/child maps.
//
// This work is based on:
//   D. Zorin, P. Schroeder, W. Sweldens, "Interpolating Subdivision for Meshes with Arbitrary
//   Topology", SIGGRAPH 1996 (the modified butterfly scheme), as used in section 4.3 of the
//   paper the project implements.
//
// Decision: written here rather than taken from OpenMesh's ModifiedButterFlyT because the
// face hierarchy needs, for every fine face, its parent and which child it is, and OpenMesh
// gives that only through undocumented face numbering. Here the numbering is the contract:
//   fine face 4f     = centre child of coarse face f (vertices m0, m1, m2),
//   fine face 4f+1+i = corner child at corner i of f (vertices v_i, m_i, m_{i-1}),
// where m_i is the new vertex on halfedge i (from v_i to v_{i+1}). Old vertices keep their
// indices and positions (the scheme is interpolating); new vertices follow, one per edge.
#pragma once

#include "surftex/mesh/trimesh.h"

namespace surftex {

enum class SubdivisionRule {
  kButterfly,  ///< modified butterfly (surfaces)
  kMidpoint,   ///< new vertex at the edge midpoint (planar grids: keeps rows straight)
};

inline constexpr Index child_centre(Index f) { return 4 * f; }
inline constexpr Index child_corner(Index f, int i) { return 4 * f + 1 + i; }
inline constexpr Index parent_of(Index fine) { return fine / 4; }
/// 0 for the centre child, 1 + i for the corner child at the parent's corner i.
inline constexpr int child_slot(Index fine) { return fine % 4; }

/// Subdivides once. `conn` must be the connectivity of `coarse`.
TriMesh subdivide(const TriMesh& coarse, const Connectivity& conn, SubdivisionRule rule);

}  // namespace surftex
