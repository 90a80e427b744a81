// The limits of surftex, in one place.
// - The ranges of the numbers a user sets (flags of `surftex synth`, `info`, `eval`), each
//   checked once, here, by the library's validate functions; the command line only translates
//   flags. Every check throws InvalidArgument with a one-line message naming the flag.
// - What an input file may make surftex allocate (InputLimits). Every reader of a user's file
//   (images, meshes, glTF buffers) checks the counts a file's header claims against these
//   before it allocates anything, and refuses with a one-line error that names the limit and
//   the flag that raises it. docs/security.md lists every check.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>

#include "surftex/core/error.h"

namespace surftex {

inline constexpr int kMaxLevels = 8;                       ///< --levels K
inline constexpr std::int64_t kMaxFinestFaces = 50'000'000;  ///< --faces
inline constexpr int kMaxPlane = 16384;                    ///< --plane N (pixels)
inline constexpr int kMaxPasses = 16;                      ///< --passes
inline constexpr double kMaxPenaltyBase = 1e6;             ///< --penalty
inline constexpr double kMaxCoherence = 100;               ///< --coherence
inline constexpr int kMaxOptimise = 16;                    ///< --optimise (iterations per level)

inline void check_levels(int levels, const char* flag = "--levels") {
  if (levels < 1 || levels > kMaxLevels)
    throw InvalidArgument(std::string(flag) + " must be between 1 and " + std::to_string(kMaxLevels) + " (got " +
                          std::to_string(levels) + ")");
}

/// A finest face count: positive and at most kMaxFinestFaces.
inline void check_faces(std::int64_t faces) {
  if (faces <= 0) throw InvalidArgument("--faces must be positive (got " + std::to_string(faces) + ")");
  if (faces > kMaxFinestFaces)
    throw InvalidArgument("--faces " + std::to_string(faces) + " is too many (at most " + std::to_string(kMaxFinestFaces) + ")");
}

inline void check_range(double value, double lo, double hi, const std::string& what) {
  if (!(value >= lo && value <= hi))  // (NaN fails too)
  {
    char got[32];
    std::snprintf(got, sizeof got, "%g", value);
    throw InvalidArgument(what + " (got " + got + ")");
  }
}

struct InputLimits {
  /// Pixels (width x height) of an image file. Decoding costs up to ~30 bytes per pixel (stb's
  /// buffers, then 12 bytes of float RGB), so the default (2^25 = 33.5 Mpx, e.g. 8192 x 4096)
  /// stays near 1 GiB. CLI: --max-pixels.
  std::int64_t max_pixels = std::int64_t(1) << 25;
  /// Pixels of the sample's centre square (min(w, h)^2, what prepare_sample crops it to). The
  /// exemplar and its search structures take about 7 KB per sample pixel (peak RSS of `synth
  /// --plane 64`: 0.50 GB at 256^2, 1.75 GiB at 512^2, 4.1 GB at 768^2, 7.2 GB at 1024^2), so the
  /// default, 2^18 = 512 x 512, keeps a synthesis under 2 GiB. CLI: --max-sample-pixels.
  std::int64_t max_sample_pixels = std::int64_t(1) << 18;
  /// Faces of a mesh file, after fan triangulation (vertices may number 3x as many, as in an
  /// unwelded STL). CLI: --max-faces-in. The default keeps a run under 2 GiB on any file of
  /// 100 MB or less (docs/security.md): a 95 MB binary PLY of 5M faces peaks at 1.5 GiB in
  /// `synth`, an OBJ of 5M faces (assimp holds ~280 bytes per face) at 1.4 GB when read, one
  /// of 9.9M faces at 2.8 GB.
  std::int64_t max_faces = 5'000'000;
  /// Decoded bytes of one data: URI inside a glTF (JSON text is parsed whole; larger buffers
  /// belong in a .glb or an external .bin). Not a CLI flag.
  std::int64_t max_data_uri_bytes = std::int64_t(16) << 20;
};

inline void check_limits(const InputLimits& l) {
  if (l.max_pixels <= 0) throw InvalidArgument("--max-pixels must be positive (got " + std::to_string(l.max_pixels) + ")");
  if (l.max_sample_pixels <= 0)
    throw InvalidArgument("--max-sample-pixels must be positive (got " + std::to_string(l.max_sample_pixels) + ")");
  if (l.max_faces <= 0) throw InvalidArgument("--max-faces-in must be positive (got " + std::to_string(l.max_faces) + ")");
  if (l.max_data_uri_bytes <= 0) throw InvalidArgument("the data URI limit must be positive");
}

}  // namespace surftex
