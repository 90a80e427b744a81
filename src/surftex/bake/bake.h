// Baking a surface signal into a texture map of a mesh's UV layout.
//
// The signal lives on the synthesis surface (the finest level of the face hierarchy, one
// colour per face); the texture belongs to another mesh, the user's, with its own UVs. Each
// texel of the layout is one point of the user's surface (barycentric in its UV triangle); it
// takes the signal at the closest point of the synthesis surface (AABB tree,
// bake/closest_point.h), interpolated smoothly across the synthesis faces: each synthesis
// vertex carries the area-weighted mean of its faces' colours, and a point the barycentric
// blend of its face's three vertex colours (so nothing is faceted under magnification).
//
// Rasterisation is conservative: a texel whose square touches a UV triangle belongs to it even
// when its centre lies outside (its surface point is then the triangle's closest point to the
// centre), so texels along UV edges are covered from both sides of a seam, each with its own
// 3-D point, and a seam's two sides show the same colours. Where two triangles claim a texel,
// the one containing its centre wins (nearest first, then the lower face index): with
// overlapping or mirrored-onto-each-other islands one surface point wins and the overlap is
// counted (BakeReport::overlapping_texels; the job warns).
//
// Texels no triangle touches are filled by dilation (gutter_texels rings, each texel the mean
// of its already-filled 8-neighbours), so that mipmapping and bilinear filtering never pull
// the background into a seam; anything left takes the mean colour of the covered texels.
//
// Closest points (the fast path, the default): the texels of each UV triangle are grouped in
// tiles of 8 x 8 texels. For a tile with centre c (of its texels' surface points) and radius
// rad, every texel point p has its closest synthesis point within d(c) + |p - c| of p (the
// distance to a surface is 1-Lipschitz), so within R = d(c) + 2 rad of c: the synthesis faces
// that meet the box c +- R (one AABB box query per tile, plus one exact query for d(c)) and
// whose bounding box lies within R of c are a complete candidate set. They are sorted by that
// bounding-box distance; each texel takes the exact minimum over them (squared distance, then
// the lower face index), trying the previous texel's face first and stopping once the sorted
// bound exceeds the best distance. The reference path (BakeOptions::reference) asks the AABB
// tree once per texel; the two can differ only where two faces are equally close (an edge or
// vertex, where the interpolated colour agrees up to rounding) and in the last bits of the
// point, so a channel may round the other way (by 1, on 0.16 % of the texels of the sphere
// test in tests/test_bake.cpp; on none of the 11.8 million of the 1M-face bench).
//
// Deterministic: the same inputs give the same bytes on any number of threads (a texel's
// owner is a minimum over triangles; its closest point a minimum over a per-triangle
// candidate set, or in the reference path hints that run along rows only).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "surftex/core/types.h"
#include "surftex/mesh/trimesh.h"
#include "surftex/mesh/uv.h"

namespace surftex {

/// An 8-bit RGB texture, row 0 at the top (v = 1), as PNG stores it.
struct TextureImage {
  int width = 0, height = 0;
  std::vector<std::array<std::uint8_t, 3>> texels;  ///< row-major, width * height
};

struct BakeOptions {
  int size = 1024;         ///< texture width = height, a power of two in [16, kMaxTextureSize]
  int gutter_texels = 16;  ///< dilation rings around the covered texels
  /// The straightforward path: one AABB closest-point query per texel (with the previous
  /// texel of its row as the hint). Kept as the reference the fast path is tested against.
  bool reference = false;
};

struct BakeReport {
  std::int64_t covered_texels = 0;      ///< texels of some UV triangle (conservative)
  std::int64_t overlapping_texels = 0;  ///< texel centres strictly inside two or more triangles
  Index degenerate_uv_faces = 0;        ///< faces with a zero-area UV triangle (not baked)
  double max_distance = 0;              ///< largest surface-to-synthesis-surface distance
  double seconds = 0;
};

inline constexpr int kMaxTextureSize = 8192;

/// Throws InvalidArgument (one line) unless size is a power of two in [16, kMaxTextureSize].
void check_texture_size(int size);

/// About one texel per finest face: the smallest power of two N with N * N >= faces, within
/// [256, kMaxTextureSize].
int default_texture_size(std::int64_t finest_faces);

/// Per-vertex colours: the area-weighted mean of the colours of the faces around each vertex
/// (an isolated vertex gets 0).
/// \throw InvalidArgument colours.size() != mesh.num_faces().
std::vector<RGB> vertex_colours_from_faces(const TriMesh& mesh, const FaceSignal& colours);

/// Bakes `colours` (one per face of `surface`, channels in [0, 1]) into the UV layout
/// `uvs` of `mesh`. Colours are quantised like to_face_colours (clamp, v * 255 + 0.5).
/// \throw InvalidArgument uvs.size() != mesh.num_faces(), colours.size() !=
///        surface.num_faces(), an empty mesh or surface, a non-finite UV, or a bad size.
TextureImage bake_texture(const TriMesh& mesh, const CornerUVs& uvs, const TriMesh& surface,
                          const FaceSignal& colours, const BakeOptions& options = {},
                          BakeReport* report = nullptr);

/// The texture as PNG file bytes (stb_image_write, 8-bit RGB).
std::string encode_png(const TextureImage& image);

/// The texture as baseline JPEG file bytes (stb_image_write; it subsamples the chroma 4:2:0 at
/// quality 90 and below), quality in [1, 100]: for a textured GLB much smaller than the PNG
/// (glTF 2.0 allows image/jpeg for a baseColorTexture).
/// \throw InvalidArgument quality outside [1, 100] or an empty image.
std::string encode_jpeg(const TextureImage& image, int quality);

}  // namespace surftex
