// The work of each fuzz target on one input file, shared by the libFuzzer entries (fuzz/*.cpp)
// and by the regression test that replays tests/regress/ (tests/test_untrusted.cpp). Each reader
// runs under small limits (so that one input costs little: no repair, no remeshing) and its
// result is checked against the reader's contract. A surftex::Error is a clean refusal; the
// functions return "" for a clean answer, else what broke the contract. Any other exception
// escapes (a finding, like a crash or a sanitizer report).
#pragma once

#include <cmath>
#include <cstdint>
#include <string>

#include "surftex/core/error.h"
#include "surftex/eval/result.h"
#include "surftex/image/image.h"
#include "surftex/mesh/io.h"

namespace surftex::fuzz {

inline InputLimits fuzz_limits() {
  InputLimits l;
  l.max_faces = 20000;
  l.max_pixels = 1 << 16;
  l.max_data_uri_bytes = 1 << 20;
  return l;
}

/// read_mesh_file (format by the path's extension).
inline std::string check_mesh_file(const std::string& path) {
  const InputLimits limits = fuzz_limits();
  MeshData got;
  try {
    got = read_mesh_file(path, limits);
  } catch (const Error&) {
    return "";
  }
  const TriMesh& m = got.mesh;
  if (m.num_faces() <= 0 || m.num_faces() > limits.max_faces) return "face count out of range";
  for (const auto& f : m.faces)
    for (int k = 0; k < 3; ++k)
      if (f[k] < 0 || f[k] >= m.num_vertices()) return "face index out of range";
  for (const Vec3& p : m.positions)
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) return "non-finite position";
  if (!got.face_colours.empty() && got.face_colours.size() != m.faces.size()) return "colours do not match faces";
  return "";
}

/// load_image.
inline std::string check_image_file(const std::string& path) {
  const InputLimits limits = fuzz_limits();
  Image img;
  try {
    img = load_image(path, limits);
  } catch (const Error&) {
    return "";
  }
  if (img.empty() || img.pixels.size() != static_cast<std::size_t>(img.width) * img.height) return "bad image size";
  if (static_cast<std::int64_t>(img.pixels.size()) > limits.max_pixels) return "over the pixel limit";
  for (const RGB& p : img.pixels)
    for (int c = 0; c < 3; ++c)
      if (!(p[c] >= 0.f && p[c] <= 1.f)) return "channel outside [0, 1]";
  return "";
}

/// load_result with two levels (a PLY with face colours or a planar PNG, by extension).
inline std::string check_result_file(const std::string& path) {
  InputLimits limits = fuzz_limits();
  limits.max_faces = 4096;
  limits.max_pixels = 128 * 128;
  ResultTexture r;
  try {
    r = load_result(path, 2, limits);
  } catch (const Error&) {
    return "";
  }
  if (r.signals.empty()) return "no signal";
  for (const FaceSignal& s : r.signals)
    if (s.size() != static_cast<std::size_t>(r.hierarchy.finest().num_faces())) return "signal size != faces";
  return "";
}

}  // namespace surftex::fuzz
