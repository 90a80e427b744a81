// Writing coloured meshes for people to open: binary PLY (MeshLab) and glTF 2.0 binary (GLB:
// Blender, three.js, any glTF viewer), both with one colour per face, the synthesised signal;
// and a mesh with its UV layout and a texture image (bake/bake.h): OBJ + MTL + PNG, or a GLB
// with TEXCOORD_0 and the image embedded as its baseColorTexture.
//
// Both writers are atomic (core/atomic_file.h): a failure never leaves a half-written file or
// replaces a good one.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "surftex/core/types.h"
#include "surftex/mesh/trimesh.h"
#include "surftex/mesh/uv.h"

namespace surftex {

/// One 8-bit colour per face, in the encoding of the sample image (sRGB for PNG/JPEG samples).
using FaceColours = std::vector<std::array<std::uint8_t, 3>>;

/// A face signal (channels in [0, 1]) as 8-bit colours: clamped to [0, 1], then rounded
/// (v * 255 + 0.5, truncated). NaN becomes 0.
FaceColours to_face_colours(const FaceSignal& signal);

/// Writes `mesh` as binary little-endian PLY: vertices `float x y z` (positions rounded to
/// float) followed by `uchar red green blue` (vertex_colours_from_faces: the area-weighted mean
/// of the colours of the faces around the vertex, rounded), faces `list uchar int
/// vertex_indices` followed by `uchar red green blue`, one colour per face. MeshLab shows the
/// face colours; Blender's PLY importer keeps only the vertex colours (a smoothed version).
/// \throw InvalidArgument face_colours.size() != mesh.num_faces(), a face index out of range,
///                        or a position that is not finite in float.
/// \throw IoError         the directory does not exist or is not writable, or the write fails.
void write_ply(const std::string& path, const TriMesh& mesh, const FaceColours& face_colours);

/// Writes `mesh` as glTF 2.0 binary (.glb) through tinygltf: one scene, one node, one mesh with
/// one triangle primitive, and one material (metallic 0, roughness 0.8; double-sided when the
/// mesh has a boundary, whose holes show its inside, single-sided when it is closed).
/// Faces are unwelded (three vertices per face, no index buffer) so that the colour and the
/// normal stay constant over each face. Attributes, all float: POSITION (with min/max),
/// NORMAL (the flat face normal; +Z for a degenerate face, which has none), and COLOR_0 (VEC3).
/// glTF defines COLOR_0 as linear, so the 8-bit colours are taken as sRGB and decoded to linear
/// floats (exactly invertible: re-encoding and rounding gives the bytes back).
/// \throw InvalidArgument as write_ply, and an empty mesh (glTF has no empty accessors), or a
///                        mesh too large for a GLB (total length over 4 GiB).
/// \throw IoError         as write_ply.
void write_glb(const std::string& path, const TriMesh& mesh, const FaceColours& face_colours);

/// Area-weighted mean of the colours of each vertex's faces, rounded (0 for an isolated vertex).
FaceColours vertex_colours_from_faces(const TriMesh& mesh, const FaceColours& face_colours);

/// Writes a textured mesh as Wavefront OBJ: `obj_path` (v: positions in shortest round-trip
/// decimal, so a reader gets the same doubles back; vt: the UVs in shortest round-trip float,
/// the same floats back; f v/vt; `mtllib` and `usemtl`), its material NAME.mtl (map_Kd
/// NAME.png) and the texture NAME.png (`png_bytes`, already encoded), NAME being obj_path
/// without its extension. Each file is written atomically, the texture first and the OBJ last.
/// 	hrow InvalidArgument uvs.size() != mesh.num_faces(), a bad index, a non-finite position
///                        or UV, empty png_bytes.
/// 	hrow IoError         as write_ply.
void write_textured_obj(const std::string& obj_path, const TriMesh& mesh, const CornerUVs& uvs,
                        const std::string& png_bytes);

/// Writes a textured mesh as GLB: one vertex per distinct (vertex, UV) pair of the corners (a
/// UV seam splits a vertex, nothing else does), indexed triangles (UNSIGNED_INT), POSITION,
/// NORMAL (area-weighted vertex normals of the mesh, shared across UV seams, so the shading is
/// smooth), TEXCOORD_0 (v flipped to glTF's top-left origin: 1 - v), a material whose
/// baseColorTexture (sRGB, as glTF defines it) is `png_bytes`, embedded in the binary chunk
/// (image/png, or image/jpeg when the bytes start with a JPEG's FF D8 FF: bake/encode_jpeg),
/// sampled with linear mipmaps and clamped to the edge. Metallic 0, roughness 0.8, double-sided
/// as write_glb.
/// 	hrow as write_textured_obj, and a mesh too large for one GLB.
void write_textured_glb(const std::string& path, const TriMesh& mesh, const CornerUVs& uvs,
                        const std::string& png_bytes);

}  // namespace surftex
