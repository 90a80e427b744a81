#include "surftex/mesh/export.h"

#include <tiny_gltf.h>  // Debian's libtinygltf.so holds the implementation: no TINYGLTF_IMPLEMENTATION here

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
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


// The rest of a one-mesh GLB after its buffers and primitive: the material (with the base
// colour texture `texture`, or none: -1), the mesh, its node, the scene; then written atomically.
void finish_and_write_glb(tinygltf::Model& model, const tinygltf::Primitive& primitive, const TriMesh& mesh,
                          int texture, const std::string& path) {
  tinygltf::Material material;
  material.name = "surftex";
  if (texture >= 0) material.pbrMetallicRoughness.baseColorTexture.index = texture;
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

FaceColours vertex_colours_from_faces(const TriMesh& mesh, const FaceColours& face_colours) {
  if (face_colours.size() != mesh.faces.size())
    throw InvalidArgument("vertex_colours_from_faces: one colour per face needed");
  std::vector<std::array<double, 4>> acc(mesh.positions.size(), {0, 0, 0, 0});
  for (Index f = 0; f < mesh.num_faces(); ++f) {
    const double a = face_area(mesh, f);
    for (const Index v : mesh.faces[f]) {
      for (int c = 0; c < 3; ++c) acc[v][c] += a * face_colours[f][c];
      acc[v][3] += a;
    }
  }
  FaceColours out(mesh.positions.size(), {0, 0, 0});
  for (std::size_t v = 0; v < acc.size(); ++v)
    if (acc[v][3] > 0)
      for (int c = 0; c < 3; ++c)
        out[v][c] = static_cast<std::uint8_t>(std::clamp(acc[v][c] / acc[v][3] + 0.5, 0.0, 255.0));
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
                      "property uchar red\nproperty uchar green\nproperty uchar blue\n"
                      "element face " +
                      std::to_string(mesh.faces.size()) +
                      "\nproperty list uchar int vertex_indices\n"
                      "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";
  bytes.reserve(bytes.size() + 15 * mesh.positions.size() + 16 * mesh.faces.size());
  const FaceColours vertex_colours = vertex_colours_from_faces(mesh, face_colours);
  for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
    const Vec3& p = mesh.positions[v];
    put_f32(bytes, static_cast<float>(p.x));
    put_f32(bytes, static_cast<float>(p.y));
    put_f32(bytes, static_cast<float>(p.z));
    for (const std::uint8_t c : vertex_colours[v]) bytes.push_back(static_cast<char>(c));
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

  finish_and_write_glb(model, primitive, mesh, -1, path);
}

namespace {

void check_textured(const char* what, const TriMesh& mesh, const CornerUVs& uvs, const std::string& png) {
  check_mesh(what, mesh, FaceColours(mesh.faces.size()));
  if (mesh.faces.empty()) throw InvalidArgument(std::string(what) + ": the mesh has no faces");
  if (uvs.size() != mesh.faces.size())
    throw InvalidArgument(std::string(what) + ": " + std::to_string(uvs.size()) + " UV triples for " +
                          std::to_string(mesh.faces.size()) + " faces");
  for (const auto& f : uvs)
    for (const UV& uv : f)
      if (!std::isfinite(uv[0]) || !std::isfinite(uv[1]))
        throw InvalidArgument(std::string(what) + ": a texture coordinate is NaN or infinite");
  if (png.empty()) throw InvalidArgument(std::string(what) + ": no texture image");
}

template <typename T>
void put_shortest(std::string& out, T v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);  // shortest round-trip form
  out.append(buf, r.ptr);
}

std::uint64_t uv_bits(const UV& uv) {
  return (static_cast<std::uint64_t>(std::bit_cast<std::uint32_t>(uv[0])) << 32) | std::bit_cast<std::uint32_t>(uv[1]);
}

}  // namespace

void write_textured_obj(const std::string& obj_path, const TriMesh& mesh, const CornerUVs& uvs,
                        const std::string& png_bytes) {
  check_textured("write_textured_obj", mesh, uvs, png_bytes);
  namespace fs = std::filesystem;
  const fs::path obj(obj_path);
  const fs::path mtl = fs::path(obj).replace_extension(".mtl"), png = fs::path(obj).replace_extension(".png");
  const std::string mtl_name = mtl.filename().string(), png_name = png.filename().string();

  std::string text = "# surftex " SURFTEX_VERSION "\nmtllib " + mtl_name + "\n";
  text.reserve(64 * mesh.positions.size() + 64 * mesh.faces.size());
  for (const Vec3& p : mesh.positions) {
    text += "v ";
    put_shortest(text, p.x);
    text += ' ';
    put_shortest(text, p.y);
    text += ' ';
    put_shortest(text, p.z);
    text += '\n';
  }
  std::map<std::uint64_t, std::uint32_t> vt_index;  // distinct UVs in order of first use
  std::vector<std::array<std::uint32_t, 3>> face_vt(mesh.faces.size());
  for (std::size_t f = 0; f < mesh.faces.size(); ++f)
    for (int i = 0; i < 3; ++i) {
      const auto [it, fresh] = vt_index.emplace(uv_bits(uvs[f][i]), static_cast<std::uint32_t>(vt_index.size()));
      if (fresh) {
        text += "vt ";
        put_shortest(text, uvs[f][i][0]);
        text += ' ';
        put_shortest(text, uvs[f][i][1]);
        text += '\n';
      }
      face_vt[f][i] = it->second;
    }
  text += "usemtl surftex\n";
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    text += 'f';
    for (int i = 0; i < 3; ++i)
      text += ' ' + std::to_string(mesh.faces[f][i] + 1) + '/' + std::to_string(face_vt[f][i] + 1);
    text += '\n';
  }
  const std::string material = "# surftex " SURFTEX_VERSION
                               "\nnewmtl surftex\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nd 1\nillum 1\nmap_Kd " +
                               png_name + "\n";
  write_file_atomically(png.string(), png_bytes);
  write_file_atomically(mtl.string(), material);
  write_file_atomically(obj_path, text);
}

void write_textured_glb(const std::string& path, const TriMesh& mesh, const CornerUVs& uvs,
                        const std::string& png_bytes) {
  check_textured("write_textured_glb", mesh, uvs, png_bytes);
  // Vertices: distinct (mesh vertex, UV) pairs in order of first use.
  std::map<std::pair<Index, std::uint64_t>, std::uint32_t> index_of;
  std::vector<std::pair<Index, UV>> verts;
  std::vector<std::uint32_t> indices(3 * mesh.faces.size());
  for (std::size_t f = 0; f < mesh.faces.size(); ++f)
    for (int i = 0; i < 3; ++i) {
      const auto key = std::make_pair(mesh.faces[f][i], uv_bits(uvs[f][i]));
      const auto [it, fresh] = index_of.emplace(key, static_cast<std::uint32_t>(verts.size()));
      if (fresh) verts.emplace_back(mesh.faces[f][i], uvs[f][i]);
      indices[3 * f + i] = it->second;
    }
  // Smooth normals: the sum of the (area-weighted) face normals at each mesh vertex.
  std::vector<Vec3> vn(mesh.positions.size());
  for (Index f = 0; f < mesh.num_faces(); ++f) {
    const auto& t = mesh.faces[f];
    const Vec3 n = cross(mesh.positions[t[1]] - mesh.positions[t[0]], mesh.positions[t[2]] - mesh.positions[t[0]]);
    for (const Index v : t) vn[v] += n;
  }
  const std::size_t nv = verts.size();
  const std::size_t pos_bytes = 12 * nv, uv_bytes = 8 * nv, idx_bytes = 4 * indices.size();
  const std::size_t png_padded = (png_bytes.size() + 3) / 4 * 4;
  const double total = 2.0 * pos_bytes + uv_bytes + idx_bytes + png_padded + 8192.0;
  if (total > static_cast<double>(UINT32_MAX))
    throw InvalidArgument("write_textured_glb: the mesh and texture are too large for one GLB (4 GiB limit); write OBJ");

  std::string bin;
  bin.reserve(static_cast<std::size_t>(total));
  std::array<double, 3> lo, hi;
  lo.fill(std::numeric_limits<double>::infinity());
  hi.fill(-std::numeric_limits<double>::infinity());
  for (const auto& [v, uv] : verts) {
    for (int k = 0; k < 3; ++k) {
      const float pk = static_cast<float>(mesh.positions[v][k]);
      put_f32(bin, pk);
      lo[k] = std::min<double>(lo[k], pk);
      hi[k] = std::max<double>(hi[k], pk);
    }
  }
  for (const auto& [v, uv] : verts) {
    Vec3 n = normalized(vn[v]);
    if (n == Vec3{}) n = {0, 0, 1};  // glTF requires unit normals; a vertex of degenerate faces has none
    for (int k = 0; k < 3; ++k) put_f32(bin, static_cast<float>(n[k]));
  }
  for (const auto& [v, uv] : verts) {
    put_f32(bin, uv[0]);
    put_f32(bin, 1.0f - uv[1]);  // glTF: (0, 0) is the image's top-left corner
  }
  for (const std::uint32_t i : indices) put_u32(bin, i);
  bin += png_bytes;
  bin.resize(bin.size() + (png_padded - png_bytes.size()), '\0');

  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "surftex " SURFTEX_VERSION;
  tinygltf::Buffer buffer;
  buffer.data.assign(bin.begin(), bin.end());
  model.buffers.push_back(std::move(buffer));
  const std::size_t offsets[5] = {0, pos_bytes, 2 * pos_bytes, 2 * pos_bytes + uv_bytes, 2 * pos_bytes + uv_bytes + idx_bytes};
  const std::size_t lengths[5] = {pos_bytes, pos_bytes, uv_bytes, idx_bytes, png_bytes.size()};
  for (int b = 0; b < 5; ++b) {
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = offsets[b];
    view.byteLength = lengths[b];
    if (b < 3) view.target = TINYGLTF_TARGET_ARRAY_BUFFER;
    if (b == 3) view.target = TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER;
    model.bufferViews.push_back(view);
  }
  tinygltf::Primitive primitive;
  const char* names[3] = {"POSITION", "NORMAL", "TEXCOORD_0"};
  for (int a = 0; a < 4; ++a) {
    tinygltf::Accessor acc;
    acc.bufferView = a;
    acc.byteOffset = 0;
    acc.componentType = a < 3 ? TINYGLTF_COMPONENT_TYPE_FLOAT : TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    acc.count = a < 3 ? nv : indices.size();
    acc.type = a < 2 ? TINYGLTF_TYPE_VEC3 : (a == 2 ? TINYGLTF_TYPE_VEC2 : TINYGLTF_TYPE_SCALAR);
    if (a == 0) {
      acc.minValues.assign(lo.begin(), lo.end());
      acc.maxValues.assign(hi.begin(), hi.end());
    }
    model.accessors.push_back(acc);
    if (a < 3) primitive.attributes[names[a]] = a;
  }
  primitive.indices = 3;
  primitive.material = 0;
  primitive.mode = TINYGLTF_MODE_TRIANGLES;

  tinygltf::Image image;
  image.name = "surftex";
  image.mimeType = png_bytes.rfind("\xFF\xD8\xFF", 0) == 0 ? "image/jpeg" : "image/png";
  image.bufferView = 4;
  model.images.push_back(image);
  tinygltf::Sampler sampler;
  sampler.magFilter = TINYGLTF_TEXTURE_FILTER_LINEAR;
  sampler.minFilter = TINYGLTF_TEXTURE_FILTER_LINEAR_MIPMAP_LINEAR;
  sampler.wrapS = TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE;
  sampler.wrapT = TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE;
  model.samplers.push_back(sampler);
  tinygltf::Texture texture;
  texture.sampler = 0;
  texture.source = 0;
  model.textures.push_back(texture);

  finish_and_write_glb(model, primitive, mesh, 0, path);
}

}  // namespace surftex
