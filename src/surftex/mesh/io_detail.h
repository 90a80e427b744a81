// Internal to the mesh readers (io.cpp, io_soup.cpp): the triangle soup every reader fills,
// and the helpers that word their one-line errors. Not part of the library's interface.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "surftex/core/error.h"
#include "surftex/core/limits.h"
#include "surftex/core/types.h"
#include "surftex/mesh/trimesh.h"
#include "surftex/mesh/uv.h"

namespace surftex::io_detail {

using Colour = std::array<std::uint8_t, 3>;

[[noreturn]] inline void fail(const std::string& path, const std::string& problem, const std::string& todo) {
  throw FormatError("mesh file '" + path + "': " + problem + "; " + todo);
}

/// One line, bounded: library messages may hold newlines.
inline std::string one_line(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r' || c == '\t') c = ' ';
  if (s.size() > 200) s = s.substr(0, 200) + "...";
  return s;
}

/// Bytes [offset, offset + n) of the file (fewer at its end).
inline std::string read_bytes(const std::string& path, std::uintmax_t offset, std::size_t n) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("mesh file '" + path + "': cannot be opened for reading; check its permissions");
  in.seekg(static_cast<std::streamoff>(offset));
  std::string buf(n, '\0');
  in.read(buf.data(), static_cast<std::streamsize>(n));
  buf.resize(static_cast<std::size_t>(in.gcount()));
  return buf;
}

/// Triangles from any reader, before welding.
struct Soup {
  std::vector<Vec3> positions;
  std::vector<std::array<Index, 3>> triangles;
  std::vector<Colour> colours;  // per triangle, or empty
  CornerUVs corner_uvs;         // per triangle (assimp's mTextureCoords[0]), or empty
  std::size_t skipped = 0;      // points, lines, polygons with fewer than 3 vertices
};

inline Index checked_index(const std::string& path, std::size_t n, const char* what) {
  if (n > static_cast<std::size_t>(std::numeric_limits<Index>::max() / 4))
    fail(path, "too many " + std::string(what) + " (" + std::to_string(n) + ")",
         "split the mesh; surftex indexes with 32-bit integers");
  return static_cast<Index>(n);
}

/// Refuses counts over the limits (faces after triangulation; vertices up to 3x as many).
inline void check_counts(const std::string& path, std::uintmax_t vertices, std::uintmax_t faces,
                         const InputLimits& limits, const char* where) {
  const auto max_faces = static_cast<std::uintmax_t>(std::max<std::int64_t>(limits.max_faces, 0));
  if (faces > max_faces)
    fail(path, std::string(where) + " claims " + std::to_string(faces) + " faces, over the limit of " +
                   std::to_string(max_faces),
         "raise it with --max-faces-in (InputLimits::max_faces) if the file is genuine");
  if (vertices > 3 * max_faces)
    fail(path, std::string(where) + " claims " + std::to_string(vertices) + " vertices, over the limit of " +
                   std::to_string(3 * max_faces) + " (3x the face limit)",
         "raise it with --max-faces-in (InputLimits::max_faces) if the file is genuine");
}

/// PLY and OFF through CGAL's polygon-soup readers (io_soup.cpp, compiled in the library's one
/// CGAL translation unit), with checks before and after that catch what CGAL misses.
void read_ply(const std::string& path, std::uintmax_t file_size, const InputLimits& limits, Soup& soup);
void read_off(const std::string& path, std::uintmax_t file_size, const InputLimits& limits, Soup& soup);
/// The checks of a PLY header (`head`: the file's first bytes) that CGAL's PLY reader needs
/// before it parses (fuzzing found crashes without them); throws FormatError (fail).
void check_ply_header(const std::string& path, const std::string& head, std::uintmax_t file_size,
                      const InputLimits& limits);

}  // namespace surftex::io_detail
