// Limits on what an input file may make surftex allocate. Every reader of a user's file (images,
// meshes, glTF buffers) checks the counts a file's header claims against these before it
// allocates anything, and refuses with a one-line error that names the limit and the flag that
// raises it. docs/security.md lists every check.
#pragma once

#include <cstdint>

namespace surftex {

struct InputLimits {
  /// Pixels (width x height) of an image file. Decoding costs up to ~30 bytes per pixel (stb's
  /// buffers, then 12 bytes of float RGB), so the default (2^25 = 33.5 Mpx, e.g. 8192 x 4096)
  /// stays near 1 GiB. CLI: --max-pixels.
  std::int64_t max_pixels = std::int64_t(1) << 25;
  /// Faces of a mesh file, after fan triangulation (vertices may number 3x as many, as in an
  /// unwelded STL). CLI: --max-faces-in.
  std::int64_t max_faces = 10'000'000;
  /// Decoded bytes of one data: URI inside a glTF (JSON text is parsed whole; larger buffers
  /// belong in a .glb or an external .bin). Not a CLI flag.
  std::int64_t max_data_uri_bytes = std::int64_t(16) << 20;
};

}  // namespace surftex
