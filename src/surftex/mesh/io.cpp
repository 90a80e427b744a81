// Mesh readers: assimp for OBJ/STL/glTF/GLB, CGAL's polygon-soup readers for PLY/OFF (see the
// note in io.h for why), with cheap pre-checks that catch truncation the libraries miss or
// that would make them allocate absurd amounts. No parsing of mesh data is done here.
#include "surftex/mesh/io.h"

#include <assimp/BaseImporter.h>
#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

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
#include "surftex/mesh/io_detail.h"
#include "surftex/mesh/repair.h"

namespace surftex {

namespace {

namespace fs = std::filesystem;
using namespace io_detail;

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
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
    const aiVector3D* uv = mesh->HasTextureCoords(0) ? mesh->mTextureCoords[0] : nullptr;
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
        if (uv) {
          std::array<UV, 3> c;
          for (int i = 0; i < 3; ++i) {
            const aiVector3D& w = uv[t[i] - base];
            c[i] = {w.x, w.y};
          }
          soup.corner_uvs.push_back(c);
        }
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
  // (A mesh without UVs among meshes with them leaves fewer UV triples than triangles.)
  if (soup.corner_uvs.size() == data.mesh.faces.size()) {
    data.corner_uvs = std::move(soup.corner_uvs);
  } else if (!soup.corner_uvs.empty()) {
    r.warnings.push_back("ignored the texture coordinates: only some of the file's meshes have them");
  }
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
    const TriMesh raw = data.corner_uvs.empty() ? TriMesh{} : data.mesh;  // for carry_corner_uvs
    repair_mesh(data.mesh, &data.face_colours, options, &r);
    if (!data.corner_uvs.empty()) data.corner_uvs = carry_corner_uvs(raw, data.corner_uvs, data.mesh);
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
