#include "surftex/mesh/export.h"

#include <tiny_gltf.h>  // Debian's libtinygltf.so holds the implementation: no TINYGLTF_IMPLEMENTATION here

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <ostream>

#include "surftex/core/atomic_file.h"
#include "surftex/core/error.h"

namespace surftex {
namespace {

// Decision: an open surface (one with a boundary edge) is double-sided, since through its holes
// a viewer sees its inside, which single-sided rendering culls (the far wall of a drilled CAD part
// vanished in glTF viewers); a closed one stays single-sided: only its outside can be seen, and
// culling halves the work. A mesh Connectivity rejects (non-manifold) is double-sided too.
bool has_boundary(const TriMesh& mesh) {
  try {
    return Connectivity(mesh).num_boundary_edges() > 0;
  } catch (const TopologyError&) {
    return true;
  }
}

// Input is checked once here, before any byte is written.
void check_mesh(const char* what, const TriMesh& mesh, const FaceColours& colours) {
  if (colours.size() != mesh.faces.size()) {
    throw InvalidArgument(std::string(what) + ": " + std::to_string(colours.size()) + " face colours for " +
                          std::to_string(mesh.faces.size()) + " faces (need one colour per face)");
  }
  const Index nv = mesh.num_vertices();
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    for (const Index v : mesh.faces[f]) {
      if (v < 0 || v >= nv) {
        throw InvalidArgument(std::string(what) + ": face " + std::to_string(f) + " has vertex index " +
                              std::to_string(v) + ", outside 0.." + std::to_string(nv - 1));
      }
    }
  }
  constexpr double kMax = std::numeric_limits<float>::max();
  for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
    const Vec3& p = mesh.positions[v];
    for (int k = 0; k < 3; ++k) {
      if (!(std::fabs(p[k]) <= kMax)) {
        throw InvalidArgument(std::string(what) + ": vertex " + std::to_string(v) +
                              " has a coordinate that is NaN, infinite or too large for float");
      }
    }
  }
}

// Little-endian byte packing, independent of the host's byte order.
void put_u32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xffu));
}
void put_f32(std::string& out, float f) { put_u32(out, std::bit_cast<std::uint32_t>(f)); }

double srgb_to_linear(double v) { return v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4); }

}  // namespace

FaceColours to_face_colours(const FaceSignal& signal) {
  FaceColours out(signal.size());
  for (std::size_t f = 0; f < signal.size(); ++f) {
    for (int c = 0; c < 3; ++c) {
      const float v = signal[f][c];
      const float clamped = v >= 0.f ? std::min(v, 1.f) : 0.f;  // NaN fails v >= 0 and becomes 0
      out[f][c] = static_cast<std::uint8_t>(clamped * 255.f + 0.5f);
    }
  }
  return out;
}

// PLY by hand: assimp's PLY exporter (5.2, code/AssetLib/Ply/PlyExporter.cpp) writes colours
// per vertex only, and no other packaged library in our dependency set writes face colours
// (OpenMesh does, but would be a whole mesh library pulled in for 40 lines). The format is
// fixed and tiny; the test reads it back byte by byte.
void write_ply(const std::string& path, const TriMesh& mesh, const FaceColours& face_colours) {
  check_mesh("write_ply", mesh, face_colours);
  std::string bytes = "ply\nformat binary_little_endian 1.0\ncomment surftex " SURFTEX_VERSION
                      "\nelement vertex " +
                      std::to_string(mesh.positions.size()) +
                      "\nproperty float x\nproperty float y\nproperty float z\n"
                      "element face " +
                      std::to_string(mesh.faces.size()) +
                      "\nproperty list uchar int vertex_indices\n"
                      "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";
  bytes.reserve(bytes.size() + 12 * mesh.positions.size() + 16 * mesh.faces.size());
  for (const Vec3& p : mesh.positions) {
    put_f32(bytes, static_cast<float>(p.x));
    put_f32(bytes, static_cast<float>(p.y));
    put_f32(bytes, static_cast<float>(p.z));
  }
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    bytes.push_back(3);
    for (const Index v : mesh.faces[f]) put_u32(bytes, static_cast<std::uint32_t>(v));
    for (const std::uint8_t c : face_colours[f]) bytes.push_back(static_cast<char>(c));
  }
  write_file_atomically(path, bytes);
}

void write_glb(const std::string& path, const TriMesh& mesh, const FaceColours& face_colours) {
  check_mesh("write_glb", mesh, face_colours);
  if (mesh.faces.empty()) throw InvalidArgument("write_glb: the mesh has no faces (glTF cannot hold an empty mesh)");
  const std::size_t nf = mesh.faces.size();
  const std::size_t nc = 3 * nf;                 // unwelded corners
  const std::size_t attribute_bytes = 12 * nc;  // float VEC3
  // 3 attributes plus a JSON chunk of well under 4 KiB must fit the GLB's 32-bit total length.
  if (3 * static_cast<double>(attribute_bytes) + 4096.0 > static_cast<double>(UINT32_MAX)) {
    throw InvalidArgument("write_glb: " + std::to_string(nf) + " faces is too many for one GLB (4 GiB limit); write PLY");
  }

  std::array<float, 256> linear{};
  for (int b = 0; b < 256; ++b) linear[b] = static_cast<float>(srgb_to_linear(b / 255.0));

  std::vector<float> pos(3 * nc), nrm(3 * nc), col(3 * nc);
  std::array<double, 3> lo, hi;
  lo.fill(std::numeric_limits<double>::infinity());
  hi.fill(-std::numeric_limits<double>::infinity());
  for (std::size_t f = 0; f < nf; ++f) {
    Vec3 n = face_normal(mesh, static_cast<Index>(f));
    if (n == Vec3{}) n = {0, 0, 1};  // glTF requires unit normals; a degenerate face has none
    for (int i = 0; i < 3; ++i) {
      const std::size_t c = 3 * f + i;
      const Vec3& p = mesh.positions[mesh.faces[f][i]];
      for (int k = 0; k < 3; ++k) {
        const float pk = static_cast<float>(p[k]);
        pos[3 * c + k] = pk;
        lo[k] = std::min<double>(lo[k], pk);
        hi[k] = std::max<double>(hi[k], pk);
        nrm[3 * c + k] = static_cast<float>(n[k]);
        col[3 * c + k] = linear[face_colours[f][k]];
      }
    }
  }

  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "surftex " SURFTEX_VERSION;

  tinygltf::Buffer buffer;
  buffer.data.resize(3 * attribute_bytes);
  std::memcpy(buffer.data.data(), pos.data(), attribute_bytes);
  std::memcpy(buffer.data.data() + attribute_bytes, nrm.data(), attribute_bytes);
  std::memcpy(buffer.data.data() + 2 * attribute_bytes, col.data(), attribute_bytes);
  if constexpr (std::endian::native != std::endian::little) {
    // glTF buffers are little-endian; swap each 4-byte float in place.
    for (std::size_t i = 0; i < buffer.data.size(); i += 4) std::reverse(&buffer.data[i], &buffer.data[i] + 4);
  }
  model.buffers.push_back(std::move(buffer));

  tinygltf::Primitive primitive;
  const char* names[3] = {"POSITION", "NORMAL", "COLOR_0"};
  for (int a = 0; a < 3; ++a) {
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = a * attribute_bytes;
    view.byteLength = attribute_bytes;
    view.target = TINYGLTF_TARGET_ARRAY_BUFFER;
    model.bufferViews.push_back(view);

    tinygltf::Accessor acc;
    acc.bufferView = a;
    acc.byteOffset = 0;
    acc.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    acc.count = nc;
    acc.type = TINYGLTF_TYPE_VEC3;
    if (a == 0) {
      acc.minValues.assign(lo.begin(), lo.end());
      acc.maxValues.assign(hi.begin(), hi.end());
    }
    model.accessors.push_back(acc);
    primitive.attributes[names[a]] = a;
  }
  primitive.material = 0;
  primitive.mode = TINYGLTF_MODE_TRIANGLES;

  tinygltf::Material material;
  material.name = "surftex";
  material.pbrMetallicRoughness.metallicFactor = 0.0;
  material.pbrMetallicRoughness.roughnessFactor = 0.8;
  material.doubleSided = has_boundary(mesh);
  model.materials.push_back(material);

  tinygltf::Mesh gmesh;
  gmesh.name = "surftex";
  gmesh.primitives.push_back(primitive);
  model.meshes.push_back(gmesh);

  tinygltf::Node node;
  node.name = "surftex";
  node.mesh = 0;
  model.nodes.push_back(node);

  tinygltf::Scene scene;
  scene.nodes.push_back(0);
  model.scenes.push_back(scene);
  model.defaultScene = 0;

  write_file_atomically(path, [&](std::ostream& out) {
    tinygltf::TinyGLTF writer;
    if (!writer.WriteGltfSceneToStream(&model, out, /*prettyPrint=*/false, /*writeBinary=*/true)) {
      throw IoError("cannot write '" + path + "': tinygltf failed to serialise the model");
    }
  });
}

}  // namespace surftex
