// Mesh readers: assimp for OBJ/STL/glTF/GLB, CGAL's polygon-soup readers for PLY/OFF (see the
// note in io.h for why), with cheap pre-checks that catch truncation the libraries miss or
// that would make them allocate absurd amounts. No parsing of mesh data is done here.
#include "surftex/mesh/io.h"

#include <assimp/BaseImporter.h>
#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <CGAL/IO/OFF.h>
#include <CGAL/IO/PLY.h>
#include <CGAL/Simple_cartesian.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <new>
#include <sstream>
#include <utility>

#include "surftex/core/error.h"
#include "surftex/mesh/repair.h"

namespace surftex {

namespace {

namespace fs = std::filesystem;
using Colour = std::array<std::uint8_t, 3>;
using CgalPoint = CGAL::Simple_cartesian<double>::Point_3;

[[noreturn]] void fail(const std::string& path, const std::string& problem, const std::string& todo) {
  throw FormatError("mesh file '" + path + "': " + problem + "; " + todo);
}

/// One line, bounded: library messages may hold newlines.
std::string one_line(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r' || c == '\t') c = ' ';
  if (s.size() > 200) s = s.substr(0, 200) + "...";
  return s;
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

/// Bytes [offset, offset + n) of the file (fewer at its end).
std::string read_bytes(const std::string& path, std::uintmax_t offset, std::size_t n) {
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
  std::size_t skipped = 0;      // points, lines, polygons with fewer than 3 vertices
};

Index checked_index(const std::string& path, std::size_t n, const char* what) {
  if (n > static_cast<std::size_t>(std::numeric_limits<Index>::max() / 4))
    fail(path, "too many " + std::string(what) + " (" + std::to_string(n) + ")",
         "split the mesh; surftex indexes with 32-bit integers");
  return static_cast<Index>(n);
}

/// Fan-triangulates polygon soups (PLY, OFF), checking indices and copying face colours.
template <class Polygons>
void add_polygons(const std::string& path, const Polygons& polygons, const std::vector<CGAL::IO::Color>& colours,
                  Soup& soup) {
  const std::size_t nv = soup.positions.size();
  const bool coloured = !colours.empty() && colours.size() == polygons.size();
  for (std::size_t f = 0; f < polygons.size(); ++f) {
    const auto& poly = polygons[f];
    for (std::size_t k = 0; k < poly.size(); ++k)
      if (static_cast<std::size_t>(poly[k]) >= nv)
        fail(path, "face " + std::to_string(f) + " refers to vertex " + std::to_string(poly[k]) + " but there are only " +
                       std::to_string(nv) + " vertices (indices out of range)",
             "the file is corrupt: re-export it");
    if (poly.size() < 3) {
      ++soup.skipped;
      continue;
    }
    for (std::size_t k = 1; k + 1 < poly.size(); ++k) {
      soup.triangles.push_back({static_cast<Index>(poly[0]), static_cast<Index>(poly[k]), static_cast<Index>(poly[k + 1])});
      if (coloured) soup.colours.push_back({colours[f].red(), colours[f].green(), colours[f].blue()});
    }
  }
}

void add_points(const std::string& path, const std::vector<CgalPoint>& points, Soup& soup) {
  checked_index(path, points.size(), "vertices");
  soup.positions.reserve(points.size());
  for (const auto& p : points) soup.positions.emplace_back(p.x(), p.y(), p.z());
}

// ---- PLY (CGAL) ------------------------------------------------------------------------------

/// Checks the header lines before CGAL parses them: CGAL's PLY_reader::init dereferences the
/// last element for a "property" line that comes before any "element" (a SIGSEGV found by
/// fuzzing), skips properties of unknown types (misreading all the data after them), and
/// resizes each list to its count before reading its items (so a 32-bit count could allocate
/// gigabytes).
void check_ply_header(const std::string& path, const std::string& head) {
  static const char* scalar_types[] = {"char",   "int8",  "uchar", "uint8",  "short",   "int16",  "ushort", "uint16",
                                       "int",    "int32", "uint",  "uint32", "float",   "float32", "double", "float64"};
  static const char* count_types[] = {"char", "int8", "uchar", "uint8", "short", "int16", "ushort", "uint16"};
  auto is_one_of = [](const std::string& t, const auto& list) {
    return std::any_of(std::begin(list), std::end(list), [&](const char* x) { return t == x; });
  };
  std::istringstream lines(head);
  std::string line;
  int number = 0;
  bool in_element = false;
  while (std::getline(lines, line) && !lines.eof()) {  // a last line without '\n' may be cut
    ++number;
    std::istringstream tok(line);
    std::string keyword;
    tok >> keyword;
    const std::string where = "PLY header line " + std::to_string(number);
    if (number == 1) continue;  // "ply", checked by the caller
    if (number == 2) {
      std::string format, version;
      tok >> format >> version;
      if (keyword != "format" || (format != "ascii" && format != "binary_little_endian" && format != "binary_big_endian") ||
          version.empty())
        fail(path, where + " is not 'format ascii|binary_little_endian|binary_big_endian 1.0'", "check the file");
      continue;
    }
    if (keyword.empty() || keyword == "comment" || keyword == "obj_info") continue;
    if (keyword == "end_header") return;
    if (keyword == "element") {
      std::string name, count;
      tok >> name >> count;
      if (name.empty() || count.empty() || !std::all_of(count.begin(), count.end(), [](char c) { return c >= '0' && c <= '9'; }))
        fail(path, where + ": 'element' needs a name and a non-negative count", "check the file");
      in_element = true;
    } else if (keyword == "property") {
      if (!in_element) fail(path, where + ": 'property' before any 'element'", "check the file");
      std::string type, a, b;
      tok >> type >> a >> b;
      if (type == "list") {
        if (!is_one_of(a, count_types))
          fail(path, where + ": list count type '" + a + "' (only 8- and 16-bit counts are read)",
               "re-save the PLY with 'property list uchar int vertex_indices'");
        if (!is_one_of(b, scalar_types)) fail(path, where + ": unknown list item type '" + b + "'", "check the file");
      } else if (!is_one_of(type, scalar_types) || a.empty()) {
        fail(path, where + ": unknown property type '" + type + "'", "check the file");
      }
    } else {
      fail(path, where + ": unknown keyword '" + one_line(keyword.substr(0, 40)) + "'", "check the file");
    }
  }
  fail(path, "no 'end_header' line in the first 64 KiB (header cut off, or not a PLY file)", "re-export the file");
}

void read_ply(const std::string& path, Soup& soup) {
  const std::string head = read_bytes(path, 0, 1 << 16);
  if (head.rfind("ply", 0) != 0)
    fail(path, "does not start with 'ply' (not a PLY file, or garbage)", "check the file or its extension");
  check_ply_header(path, head);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("mesh file '" + path + "': cannot be opened for reading; check its permissions");
  CGAL::IO::set_mode(in, CGAL::IO::BINARY);
  std::vector<CgalPoint> points;
  std::vector<std::vector<std::size_t>> polygons;
  std::vector<CGAL::IO::Color> face_colours, vertex_colours;
  bool ok = false;
  try {
    ok = CGAL::IO::read_PLY(in, points, polygons, face_colours, vertex_colours, false);
  } catch (const std::bad_alloc&) {
    fail(path, "PLY data asks for more memory than available (corrupt counts)", "re-export the file");
  } catch (const std::exception& e) {
    fail(path, "PLY reader failed: " + one_line(e.what()), "re-export the file");
  }
  if (!ok)
    fail(path,
         "PLY data is truncated or malformed (stopped after " + std::to_string(points.size()) + " vertices and " +
             std::to_string(polygons.size()) + " faces; needs 'vertex' x y z and a 'face' vertex_indices list of int/uint)",
         "re-export the file");
  add_points(path, points, soup);
  add_polygons(path, polygons, face_colours, soup);
}

// ---- OFF (CGAL) ------------------------------------------------------------------------------

// CGAL's OFF reader resizes each polygon to the count it reads from the file: this polygon type
// refuses counts that the file cannot hold, instead of allocating them.
thread_local std::size_t t_max_polygon = 0;
struct PolygonTooLarge {
  std::size_t n;
};
struct BoundedPolygon {
  using value_type = std::size_t;
  std::vector<std::size_t> v;
  void resize(std::size_t n) {
    if (n > t_max_polygon) throw PolygonTooLarge{n};
    v.resize(n);
  }
  std::size_t size() const { return v.size(); }
  std::size_t& operator[](std::size_t i) { return v[i]; }
  const std::size_t& operator[](std::size_t i) const { return v[i]; }
  auto begin() const { return v.begin(); }
  auto end() const { return v.end(); }
};

void read_off(const std::string& path, std::uintmax_t file_size, Soup& soup) {
  {
    std::ifstream hin(path, std::ios::binary);
    if (!hin) throw IoError("mesh file '" + path + "': cannot be opened for reading; check its permissions");
    CGAL::File_scanner_OFF scanner(hin, false);
    if (hin.fail()) fail(path, "no valid OFF header (\"OFF\", then vertex, face and edge counts)", "check the file");
    // Each vertex takes at least 6 bytes ("0 0 0\n"), each face at least 8 ("3 0 1 2\n").
    const double need = 6.0 * static_cast<double>(scanner.size_of_vertices()) +
                        8.0 * static_cast<double>(scanner.size_of_facets());
    if (need > static_cast<double>(file_size))
      fail(path,
           "header announces " + std::to_string(scanner.size_of_vertices()) + " vertices and " +
               std::to_string(scanner.size_of_facets()) + " faces, more than its " + std::to_string(file_size) +
               " bytes can hold (truncated, or a wrong header)",
           "re-export the file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("mesh file '" + path + "': cannot be opened for reading; check its permissions");
  std::vector<CgalPoint> points;
  std::vector<BoundedPolygon> polygons;
  t_max_polygon = static_cast<std::size_t>(file_size / 2);
  bool ok = false;
  try {
    ok = CGAL::IO::read_OFF(in, points, polygons, CGAL::parameters::verbose(false));
  } catch (const PolygonTooLarge& e) {
    fail(path, "a face claims " + std::to_string(e.n) + " vertices, more than the file can hold", "the file is corrupt");
  } catch (const std::bad_alloc&) {
    fail(path, "OFF data asks for more memory than available (corrupt counts)", "re-export the file");
  } catch (const std::exception& e) {
    fail(path, "OFF reader failed: " + one_line(e.what()), "re-export the file");
  }
  if (!ok)
    fail(path,
         "OFF data is truncated or malformed (fewer vertices or faces than the header says, a bad number, "
         "or an index out of range)",
         "re-export the file");
  add_points(path, points, soup);
  add_polygons(path, polygons, {}, soup);
}

// ---- assimp (OBJ, STL, glTF, GLB) ----------------------------------------------------------

std::vector<std::string> split_ws(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  std::string t;
  while (in >> t) out.push_back(t);
  return out;
}

bool full_number(const std::string& t) {
  char* end = nullptr;
  std::strtod(t.c_str(), &end);
  return end != t.c_str() && *end == '\0';
}

/// A file cut in the middle of a line leaves a last line without newline: refuse it when it is
/// a vertex or face record that is visibly incomplete.
void check_obj_tail(const std::string& path, std::uintmax_t size) {
  const std::size_t n = static_cast<std::size_t>(std::min<std::uintmax_t>(size, 4096));
  const std::string tail = read_bytes(path, size - n, n);
  if (tail.empty() || tail.back() == '\n' || tail.back() == '\r') return;
  const std::size_t nl = tail.find_last_of('\n');
  if (nl == std::string::npos && n < size) return;  // a last line longer than 4 KiB: leave it to assimp
  const std::vector<std::string> tok = split_ws(nl == std::string::npos ? tail : tail.substr(nl + 1));
  if (tok.empty()) return;
  bool complete = true;
  if (tok[0] == "v") {
    complete = tok.size() >= 4 && full_number(tok[1]) && full_number(tok[2]) && full_number(tok[3]);
  } else if (tok[0] == "f") {
    complete = tok.size() >= 4;
    for (std::size_t k = 1; k < tok.size() && complete; ++k) {
      const std::string& t = tok[k];
      complete = !t.empty() && t.back() != '/' && (std::isdigit(static_cast<unsigned char>(t[0])) || t[0] == '-');
    }
  }
  if (!complete)
    fail(path, "the last line ('" + one_line(tok[0]) + "' record) is incomplete: the file was cut off",
         "re-export or re-download the file");
}

void check_stl(const std::string& path, std::uintmax_t size) {
  const std::string head = read_bytes(path, 0, 84);
  std::size_t p = 0;
  while (p < head.size() && std::isspace(static_cast<unsigned char>(head[p]))) ++p;
  const bool says_solid = lower(head.substr(p, 5)) == "solid";
  if (head.size() == 84) {
    std::uint32_t count = 0;
    std::memcpy(&count, head.data() + 80, 4);  // little-endian on every platform we build for
    const std::uintmax_t need = 84 + 50 * static_cast<std::uintmax_t>(count);
    if (need == size) return;  // binary (even when its header starts with "solid")
    if (!says_solid) {
      if (need < size) return;  // binary with trailing bytes: assimp reads the counted triangles
      fail(path,
           "binary STL header announces " + std::to_string(count) + " triangles (" + std::to_string(need) +
               " bytes) but the file has " + std::to_string(size) + " bytes (truncated, or not an STL file)",
           "re-export the file");
    }
  } else if (!says_solid) {
    fail(path, "too short for a binary STL (" + std::to_string(size) + " bytes) and not an ascii one",
         "check the file");
  }
  const std::size_t n = static_cast<std::size_t>(std::min<std::uintmax_t>(size, 1024));
  if (lower(read_bytes(path, size - n, n)).find("endsolid") == std::string::npos)
    fail(path, "ascii STL without a final 'endsolid' (the file was cut off)", "re-export the file");
}

/// Parses the glTF JSON before assimp: a cut or garbled JSON is refused with a clear message, and
/// line-loop primitives are refused: assimp 5.2.5 dereferences null in its LINE_LOOP code when
/// the indices are out of range (SIGSEGV, found by fuzzing), and lines are no surface anyway.
void check_gltf_json(const std::string& path, const std::string& text) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object())
    fail(path, "its glTF JSON does not parse (truncated or garbage)", "re-export the file");
  const auto meshes = j.find("meshes");
  if (meshes == j.end() || !meshes->is_array()) return;
  for (const auto& mesh : *meshes) {
    if (!mesh.is_object() || !mesh.contains("primitives") || !mesh["primitives"].is_array()) continue;
    for (const auto& prim : mesh["primitives"])
      if (prim.is_object() && prim.contains("mode") && prim["mode"].is_number() && prim["mode"] == 2)
        fail(path, "has a line-loop primitive (mode 2), which assimp 5.2.5 cannot read safely",
             "remove line primitives from the file: only triangles are read");
  }
}

void check_gltf(const std::string& path, std::uintmax_t size) {
  const std::string head = read_bytes(path, 0, 4);
  if (head == "glTF") return;  // binary content under .gltf: assimp reads it as GLB
  check_gltf_json(path, read_bytes(path, 0, static_cast<std::size_t>(size)));
}

void check_glb(const std::string& path, std::uintmax_t size) {
  const std::string head = read_bytes(path, 0, 20);
  if (head.size() < 12 || head.compare(0, 4, "glTF") != 0) {
    fail(path, "no 'glTF' magic at the start (not a binary glTF)", "check the file or its extension");
  }
  std::uint32_t version = 0, length = 0;
  std::memcpy(&version, head.data() + 4, 4);
  std::memcpy(&length, head.data() + 8, 4);
  if (length > size)
    fail(path,
         "GLB header announces " + std::to_string(length) + " bytes but the file has " + std::to_string(size) +
             " (truncated)",
         "re-export the file");
  if (version != 2) return;  // glTF 1.0 binary: left to assimp
  std::uint32_t json_length = 0, json_type = 0;
  if (head.size() == 20) {
    std::memcpy(&json_length, head.data() + 12, 4);
    std::memcpy(&json_type, head.data() + 16, 4);
  }
  if (head.size() < 20 || json_type != 0x4E4F534Au || 20 + static_cast<std::uintmax_t>(json_length) > size)
    fail(path, "GLB without a complete JSON chunk after its header (truncated or corrupt)", "re-export the file");
  check_gltf_json(path, read_bytes(path, 20, json_length));
}

/// assimp falls back to sniffing the content with every importer when the one for the extension
/// refuses a file: a truncated PLY named .gltf then reached assimp's PLY loader and an ai_assert
/// abort() (found by fuzzing). Only the importers that claim the extension stay registered.
void keep_only_importers_for(Assimp::Importer& importer, const std::string& ext) {
  std::vector<Assimp::BaseImporter*> others;
  for (std::size_t i = 0; i < importer.GetImporterCount(); ++i) {
    const aiImporterDesc* desc = importer.GetImporterInfo(i);
    bool claims = false;
    if (desc && desc->mFileExtensions) {
      std::istringstream list(desc->mFileExtensions);
      std::string e;
      while (list >> e) claims |= lower(e) == ext;
    }
    if (!claims) others.push_back(importer.GetImporter(i));
  }
  // UnregisterLoader hands the importer back without deleting it.
  for (Assimp::BaseImporter* b : others)
    if (b && importer.UnregisterLoader(b) == AI_SUCCESS) delete b;
}

void read_with_assimp(const std::string& path, const std::string& ext, const std::string& format, Soup& soup) {
  Assimp::Importer importer;
  keep_only_importers_for(importer, ext);
  const aiScene* scene = nullptr;
  try {
    // No aiProcess_Triangulate: on malformed meshes it hit an ai_assert that abort()s (Debian's
    // build keeps assertions); polygons are fan-triangulated below, as for PLY and OFF.
    scene = importer.ReadFile(path, aiProcess_ValidateDataStructure);
  } catch (const std::exception& e) {
    fail(path, "assimp failed: " + one_line(e.what()), "check that the file is a valid " + format + " file");
  }
  if (!scene)
    fail(path, "cannot be read as " + format + " (assimp: " + one_line(importer.GetErrorString()) + ")",
         "check that the file is a valid " + format + " file, or re-export it");

  // Walk the node tree, applying each node's accumulated transform to its meshes.
  std::vector<std::pair<const aiNode*, aiMatrix4x4>> stack;
  if (scene->mRootNode) stack.emplace_back(scene->mRootNode, scene->mRootNode->mTransformation);
  std::size_t visited = 0;
  bool any_mesh_placed = false;
  auto add_mesh = [&](const aiMesh* mesh, const aiMatrix4x4& m) {
    const std::size_t base = soup.positions.size();
    checked_index(path, base + mesh->mNumVertices, "vertices");
    for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
      const aiVector3D p = m * mesh->mVertices[v];
      soup.positions.emplace_back(p.x, p.y, p.z);
    }
    const bool mirrored = m.Determinant() < 0;  // a mirroring transform reverses orientation
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices < 3 || !face.mIndices) {
        ++soup.skipped;  // points and lines
        continue;
      }
      for (unsigned k = 0; k < face.mNumIndices; ++k)
        if (face.mIndices[k] >= mesh->mNumVertices)
          fail(path, "a face index is out of range", "the file is corrupt: re-export it");
      for (unsigned k = 1; k + 1 < face.mNumIndices; ++k) {
        std::array<Index, 3> t{static_cast<Index>(base + face.mIndices[0]), static_cast<Index>(base + face.mIndices[k]),
                               static_cast<Index>(base + face.mIndices[k + 1])};
        if (mirrored) std::swap(t[1], t[2]);
        soup.triangles.push_back(t);
      }
    }
  };
  while (!stack.empty()) {
    auto [node, m] = stack.back();
    stack.pop_back();
    if (++visited > 1000000) fail(path, "more than a million scene nodes", "the file is corrupt or far too complex");
    for (unsigned k = 0; k < node->mNumMeshes; ++k)
      if (node->mMeshes[k] < scene->mNumMeshes) {
        add_mesh(scene->mMeshes[node->mMeshes[k]], m);
        any_mesh_placed = true;
      }
    for (unsigned c = 0; c < node->mNumChildren; ++c)
      if (node->mChildren[c]) stack.emplace_back(node->mChildren[c], m * node->mChildren[c]->mTransformation);
  }
  if (!any_mesh_placed)  // no node references a mesh: take them as they are
    for (unsigned k = 0; k < scene->mNumMeshes; ++k) add_mesh(scene->mMeshes[k], aiMatrix4x4());
}

}  // namespace

MeshData read_mesh_file(const std::string& path, MeshReadReport* report) {
  MeshReadReport local;
  MeshReadReport& r = report ? *report : local;
  r = MeshReadReport{};

  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw IoError("mesh file '" + path + "' does not exist; check the path");
  if (fs::is_directory(st)) throw IoError("mesh file '" + path + "' is a directory; give the path of a mesh file");
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec) throw IoError("mesh file '" + path + "': cannot read its size (" + ec.message() + "); check the file");
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) throw IoError("mesh file '" + path + "': cannot be opened for reading; check its permissions");
  }

  const std::string ext = lower(fs::path(path).extension().string());
  static const char* known[] = {".obj", ".ply", ".off", ".stl", ".gltf", ".glb"};
  if (std::none_of(std::begin(known), std::end(known), [&](const char* k) { return ext == k; }))
    fail(path, "unknown extension '" + ext + "'", "use .obj, .ply, .off, .stl, .gltf or .glb");
  r.format = ext.substr(1);
  if (size == 0) fail(path, "the file is empty", "re-export it");

  Soup soup;
  if (r.format == "ply") {
    read_ply(path, soup);
  } else if (r.format == "off") {
    read_off(path, size, soup);
  } else {
    if (r.format == "obj") check_obj_tail(path, size);
    if (r.format == "stl") check_stl(path, size);
    if (r.format == "glb") check_glb(path, size);
    if (r.format == "gltf") check_gltf(path, size);
    static const std::pair<const char*, const char*> names[] = {
        {"obj", "Wavefront OBJ"}, {"stl", "STL"}, {"gltf", "glTF"}, {"glb", "GLB"}};
    std::string name = r.format;
    for (const auto& [k, v] : names)
      if (r.format == k) name = v;
    read_with_assimp(path, ext.substr(1), name, soup);
  }

  for (std::size_t v = 0; v < soup.positions.size(); ++v) {
    const Vec3& p = soup.positions[v];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      fail(path, "vertex " + std::to_string(v) + " has a NaN or infinite coordinate", "fix or re-export the file");
  }
  if (soup.triangles.empty())
    fail(path, "no triangles (" + std::to_string(soup.positions.size()) + " vertices, no faces)",
         "the file must hold a surface, not only points or lines");
  if (soup.skipped > 0)
    r.warnings.push_back("ignored " + std::to_string(soup.skipped) + " points, lines or faces with fewer than 3 vertices");

  MeshData data;
  data.mesh.positions = std::move(soup.positions);
  data.mesh.faces = std::move(soup.triangles);
  data.face_colours = std::move(soup.colours);
  r.raw_vertices = checked_index(path, data.mesh.positions.size(), "vertices");
  r.raw_faces = checked_index(path, data.mesh.faces.size(), "faces");
  r.welded_vertices = weld_duplicate_vertices(data.mesh);
  return data;
}

MeshData load_mesh_data(const std::string& path, const MeshReadOptions& options, MeshReadReport* report) {
  MeshReadReport local;
  MeshReadReport& r = report ? *report : local;
  MeshData data = read_mesh_file(path, &r);
  try {
    repair_mesh(data.mesh, &data.face_colours, options, &r);
    Connectivity check(data.mesh);  // the contract of the result; throws if repair missed a case
  } catch (const TopologyError& e) {
    throw TopologyError("mesh file '" + path + "': " + e.what());
  }
  return data;
}

TriMesh load_mesh(const std::string& path, const MeshReadOptions& options, MeshReadReport* report) {
  return load_mesh_data(path, options, report).mesh;
}

}  // namespace surftex
