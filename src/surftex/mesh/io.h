// Reading meshes from files (OBJ, PLY, OFF, STL, glTF/GLB) and preparing them for the
// method: welding, validation, repair. See mesh/repair.h for the repair steps.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "surftex/core/limits.h"
#include "surftex/core/types.h"
#include "surftex/mesh/trimesh.h"
#include "surftex/mesh/uv.h"

namespace surftex {

/// What reading and repairing did, for reports and warnings.
struct MeshReadReport {
  std::string format;                 ///< "obj", "ply", "off", "stl", "gltf", "glb"
  Index raw_vertices = 0, raw_faces = 0;  ///< as in the file (after triangulation)
  Index welded_vertices = 0;          ///< vertices merged as duplicates
  Index degenerate_faces = 0;         ///< dropped (zero area or repeated vertex)
  Index duplicate_faces = 0;          ///< dropped (same three vertices as another face)
  Index nonmanifold_vertices_split = 0;
  Index nonmanifold_edges_split = 0;
  Index flipped_faces = 0;            ///< re-oriented for consistency / outward normals
  Index small_components_dropped = 0;
  std::vector<std::string> warnings;  ///< one line each
};

struct MeshReadOptions {
  /// Drop connected components with fewer than this fraction of all faces (0: keep all).
  double drop_components_below = 0.0;
  /// Split non-manifold vertices and edges where that is safe (else refuse).
  bool repair_nonmanifold = true;
  /// What the file may claim before anything is allocated (core/limits.h: faces).
  InputLimits limits;
};

/// A mesh as read, with optional per-face colours (PLY with face colours, our own outputs).
struct MeshData {
  TriMesh mesh;
  std::vector<std::array<std::uint8_t, 3>> face_colours;  ///< empty when the file has none
  /// Texture coordinates per face corner (OBJ vt, glTF TEXCOORD_0 through assimp, which turns
  /// glTF's v down into v up: mesh/uv.h), exactly as assimp read them; empty when the file has
  /// none. load_mesh_data carries them through the repair (mesh/uv.h carry_corner_uvs).
  CornerUVs corner_uvs;
};

/// Reads a mesh file, format by extension (and content where the extension is ambiguous),
/// triangulating polygons. Returns the raw triangles with duplicate vertices welded.
/// Throws IoError (missing/unreadable), FormatError (wrong format, truncated, garbage,
/// NaN/inf coordinates, indices out of range, more faces than limits.max_faces, a glTF that
/// refers to a file outside its own folder), each with a one-line message naming the file.
MeshData read_mesh_file(const std::string& path, const InputLimits& limits, MeshReadReport* report = nullptr);
/// read_mesh_file with the default limits.
MeshData read_mesh_file(const std::string& path, MeshReadReport* report = nullptr);

/// read_mesh_file, then validation and repair (repair.h): a manifold, consistently oriented
/// mesh with outward-facing closed components. Throws TopologyError when it cannot be repaired.
TriMesh load_mesh(const std::string& path, const MeshReadOptions& options = {}, MeshReadReport* report = nullptr);

/// load_mesh that keeps the per-face colours (filtered along with the faces by the repair).
MeshData load_mesh_data(const std::string& path, const MeshReadOptions& options = {},
                        MeshReadReport* report = nullptr);

// Which reader does what (measured on Debian 12: assimp 5.2.5, CGAL 5.5):
//  - OBJ, STL (ascii and binary), glTF, GLB: assimp, with only the importers that claim the
//    extension registered (its content-sniffing fallback otherwise hands a broken file to any of
//    its ~60 loaders), and only aiProcess_ValidateDataStructure. Node transforms are applied and
//    all meshes merged; points and lines are ignored with a warning; polygons are
//    fan-triangulated. Not used: aiProcess_Triangulate (an ai_assert in it abort()s the process
//    on malformed meshes: Debian's build keeps assertions; found by fuzzing) and
//    aiProcess_JoinIdenticalVertices (it compares normals too, so STL stays unwelded, and it
//    merged a NaN vertex into a finite one, hiding it); weld_duplicate_vertices (repair.h) welds
//    exact positions instead.
//  - PLY and OFF: CGAL's polygon-soup readers. assimp 5.2.5 ignores PLY face colours, crashes
//    (SIGSEGV) on a truncated binary PLY, and clamps out-of-range OFF indices silently; CGAL
//    reads face colours and refuses short data. Polygons are fan-triangulated (exact for
//    convex polygons), a face colour going to each of its triangles.
// Guards added before the libraries run: binary STL size = 84 + 50 * count; ascii STL ends
// with `endsolid`; GLB length field <= file size; OFF counts fit the file size, polygon sizes
// fit the file; the PLY header is checked line by line (known keywords and types, no property
// before an element: CGAL's parser crashed on that) and list counts must be 8- or 16-bit (CGAL
// resizes to a 32-bit count before reading, so a corrupt count could allocate gigabytes); an
// OBJ whose last line is cut inside a `v` or `f` record is refused. An OBJ cut exactly at a line
// end (or inside the last number of a complete-looking record) cannot be told apart from a
// complete file and is read: OBJ has no counts to check.
// Limits (core/limits.h), checked before the libraries allocate: the face (and 3x vertex)
// counts a header claims (binary STL, PLY elements, OFF, glTF accessors; OBJ by a pre-scan of
// its `f` records), every PLY element's count against the bytes the file has, and glTF buffers
// (byteLength against the bytes that back it, data: URIs against max_data_uri_bytes).
// Containment: a glTF's buffer, image and shader URIs must be relative file names inside its
// folder (no scheme, no absolute path, no `..` segment, no symlink out) or data: URIs; and
// assimp reads through an IOSystem that opens nothing outside the input's folder (so an OBJ's
// `mtllib ../x` is skipped, not read).

}  // namespace surftex
