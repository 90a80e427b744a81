// Writes the seed corpora of the fuzz targets (fuzz/CMakeLists.txt), one folder per target:
//   mesh_obj, mesh_ply, mesh_off, mesh_stl, mesh_gltf, mesh_glb: each input mesh and a
//     tetrahedron converted by independent writers (assimp's exporters for STL/PLY/GLB/OBJ, CGAL's
//     for PLY with face colours and OFF; glTF as the GLB's JSON with its buffer as a data: URI),
//     plus small hand-written odd-but-valid files (negative OBJ indices, quads and n-gons, ascii
//     STL, PLY of doubles);
//   image_png, image_jpeg: a crop of each input texture written by libpng (grey 1/2/4/8/16 bit,
//     grey+alpha, RGB, RGBA, palette with transparency, 16-bit RGB(A), Adam7 interlaced) and by
//     libjpeg (baseline 4:2:0 and 4:4:4, grey, progressive, restart intervals, CMYK);
//   eval_result: surftex-numbered two-level results (PLY with face colours, from
//     FaceHierarchy::from_base and write_ply) and a planar result PNG.
// Usage: make_seed_corpus OUTDIR [mesh.obj ...] [texture.png ...]
#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>
#include <assimp/scene.h>

#include <CGAL/IO/OFF.h>
#include <CGAL/IO/PLY.h>
#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>

#include <jpeglib.h>
#include <png.h>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "surftex/hierarchy/face_hierarchy.h"
#include "surftex/image/image.h"
#include "surftex/mesh/export.h"

namespace {

namespace fs = std::filesystem;
using Kernel = CGAL::Simple_cartesian<double>;
using SurfaceMesh = CGAL::Surface_mesh<Kernel::Point_3>;

fs::path g_out;

std::string dir(const char* target) {
  const fs::path d = g_out / target;
  fs::create_directories(d);
  return d.string();
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_all(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

std::string base64(const std::string& in) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  std::size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const unsigned v = (unsigned char)in[i] << 16 | (unsigned char)in[i + 1] << 8 | (unsigned char)in[i + 2];
    for (int k = 3; k >= 0; --k) out.push_back(t[(v >> (6 * k)) & 63]);
  }
  const std::size_t r = in.size() - i;
  if (r > 0) {
    unsigned v = (unsigned char)in[i] << 16;
    if (r == 2) v |= (unsigned char)in[i + 1] << 8;
    out.push_back(t[v >> 18]);
    out.push_back(t[(v >> 12) & 63]);
    out.push_back(r == 2 ? t[(v >> 6) & 63] : '=');
    out.push_back('=');
  }
  return out;
}

// A GLB's JSON with buffer 0 turned into a data: URI: a single-file .gltf.
bool glb_to_gltf(const std::string& glb_path, const std::string& gltf_path) {
  const std::string b = slurp(glb_path);
  if (b.size() < 28) return false;
  std::uint32_t jlen = 0, blen = 0;
  std::memcpy(&jlen, b.data() + 12, 4);
  if (20 + std::size_t(jlen) + 8 > b.size()) return false;
  std::memcpy(&blen, b.data() + 20 + jlen, 4);
  auto j = nlohmann::json::parse(b.substr(20, jlen), nullptr, false);
  if (j.is_discarded() || !j.contains("buffers")) return false;
  j["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64(b.substr(28 + jlen, blen));
  write_all(gltf_path, j.dump());
  return true;
}

bool convert(const std::string& input, const std::string& stem) {
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(input, 0);
  if (!scene) {
    std::fprintf(stderr, "make_seed_corpus: cannot read %s: %s\n", input.c_str(), importer.GetErrorString());
    return false;
  }
  Assimp::Exporter exporter;
  const std::tuple<const char*, const char*, const char*> formats[] = {
      {"stl", "mesh_stl", "_ascii.stl"}, {"stlb", "mesh_stl", "_binary.stl"}, {"ply", "mesh_ply", "_ascii.ply"},
      {"plyb", "mesh_ply", "_binary.ply"}, {"glb2", "mesh_glb", ".glb"},      {"objnomtl", "mesh_obj", ".obj"}};
  bool ok = true;
  for (const auto& [id, target, suffix] : formats)
    ok &= exporter.Export(scene, id, dir(target) + "/" + stem + suffix) == AI_SUCCESS;
  ok &= glb_to_gltf(dir("mesh_glb") + "/" + stem + ".glb", dir("mesh_gltf") + "/" + stem + ".gltf");

  // PLY with face colours and OFF, from the same triangles (one soup of all meshes).
  SurfaceMesh sm;
  for (unsigned k = 0; k < scene->mNumMeshes; ++k) {
    const aiMesh* mesh = scene->mMeshes[k];
    std::vector<SurfaceMesh::Vertex_index> vs;
    for (unsigned v = 0; v < mesh->mNumVertices; ++v)
      vs.push_back(sm.add_vertex(Kernel::Point_3(mesh->mVertices[v].x, mesh->mVertices[v].y, mesh->mVertices[v].z)));
    for (unsigned f = 0; f < mesh->mNumFaces; ++f)
      if (mesh->mFaces[f].mNumIndices == 3)
        sm.add_face(vs[mesh->mFaces[f].mIndices[0]], vs[mesh->mFaces[f].mIndices[1]], vs[mesh->mFaces[f].mIndices[2]]);
  }
  auto colour = sm.add_property_map<SurfaceMesh::Face_index, CGAL::IO::Color>("f:color").first;
  for (auto f : sm.faces()) colour[f] = CGAL::IO::Color(f.idx() % 256, 128, 255 - f.idx() % 256);
  const std::string ply = dir("mesh_ply") + "/" + stem;
  ok &= CGAL::IO::write_PLY(ply + "_colours_ascii.ply", sm, CGAL::parameters::use_binary_mode(false));
  ok &= CGAL::IO::write_PLY(ply + "_colours_binary.ply", sm, CGAL::parameters::use_binary_mode(true));
  ok &= CGAL::IO::write_OFF(dir("mesh_off") + "/" + stem + ".off", sm);
  return ok;
}

void hand_written_meshes() {
  write_all(dir("mesh_obj") + "/negative_quads_ngons.obj",
            "# relative indices, a quad, a pentagon, texture/normal indices, a material library\n"
            "mtllib missing.mtl\no thing\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\n"
            "f -4/1/1 -3/1/1 -2/1/1 -1/1/1\nv 2 0 0\nv 2.5 0.5 0\nv 2 1 0\ns 1\nf 2 5 6 7 3\nl 1 2\n");
  write_all(dir("mesh_stl") + "/tiny_ascii.stl",
            "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n");
  write_all(dir("mesh_ply") + "/doubles_quads.ply",
            "ply\nformat ascii 1.0\ncomment odd but valid\nelement vertex 4\nproperty double x\nproperty double y\n"
            "property double z\nelement face 1\nproperty list uchar int vertex_indices\nproperty uchar red\n"
            "property uchar green\nproperty uchar blue\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3 255 0 0\n");
  // glTF 1.0 (objects keyed by id; assimp reads it with its own importer): a tetrahedron, as a
  // .gltf with a data: URI and as a binary glTF 1.0 (KHR_binary_glTF, body = "binary_glTF").
  const float v[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
  const std::uint16_t ix[12] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
  const std::string tetra = std::string(reinterpret_cast<const char*>(v), sizeof v) +
                            std::string(reinterpret_cast<const char*>(ix), sizeof ix);
  const auto gltf1 = [](const std::string& buffer, const std::string& uri, bool binary) {
    return std::string(binary ? R"({"extensionsUsed":["KHR_binary_glTF"],)" : "{") +
           R"("asset":{"version":"1.0"},"scene":"s","scenes":{"s":{"nodes":["n"]}},"nodes":{"n":{"meshes":["m"]}},)"
           R"("meshes":{"m":{"primitives":[{"attributes":{"POSITION":"pos"},"indices":"idx","mode":4}]}},)"
           R"("accessors":{"pos":{"bufferView":"vp","byteOffset":0,"byteStride":12,"componentType":5126,"count":4,)"
           R"("type":"VEC3"},"idx":{"bufferView":"vi","byteOffset":0,"componentType":5123,"count":12,"type":"SCALAR"}},)"
           R"("bufferViews":{"vp":{"buffer":")" + buffer + R"(","byteOffset":0,"byteLength":48,"target":34962},)"
           R"("vi":{"buffer":")" + buffer + R"(","byteOffset":48,"byteLength":24,"target":34963}},)"
           R"("buffers":{")" + buffer + R"(":{"byteLength":72,"type":"arraybuffer","uri":")" + uri + R"("}}})";
  };
  write_all(dir("mesh_gltf") + "/tetra_gltf1.gltf", gltf1("b", "data:application/octet-stream;base64," + base64(tetra), false));
  std::string json = gltf1("binary_glTF", "data:,", true);
  while (json.size() % 4) json += ' ';
  const auto le32 = [](std::size_t n) {
    return std::string{char(n), char(n >> 8), char(n >> 16), char(n >> 24)};
  };
  write_all(dir("mesh_glb") + "/tetra_gltf1.glb",
            "glTF" + le32(1) + le32(20 + json.size() + tetra.size()) + le32(json.size()) + le32(0) + json + tetra);
  write_all(dir("mesh_off") + "/ngon_colours.off", "OFF\n# a comment\n5 1 0\n0 0 0\n1 0 0\n1.5 1 0\n0.5 1.5 0\n-0.5 1 0\n5 0 1 2 3 4 255 0 0\n");
}

// ---- images ----------------------------------------------------------------------------------

struct Rgba8 {
  int w, h;
  std::vector<std::uint8_t> px;  // RGBA
};

Rgba8 crop(const surftex::Image& img, int w, int h) {
  Rgba8 r{w, h, std::vector<std::uint8_t>(std::size_t(w) * h * 4)};
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 4; ++c) {
        const float v = c < 3 ? img.at(x % img.width, y % img.height)[c] : float(x + y) / float(w + h);
        r.px[(std::size_t(y) * w + x) * 4 + c] = static_cast<std::uint8_t>(v * 255.f + 0.5f);
      }
  return r;
}

// Writes one PNG: colour type, bit depth (1..16), interlacing; palette images use the grey level.
bool write_png(const std::string& path, const Rgba8& im, int type, int depth, bool interlace) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return false;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  bool ok = false;
  if (setjmp(png_jmpbuf(png)) == 0) {
    png_init_io(png, f);
    png_set_IHDR(png, info, im.w, im.h, depth, type, interlace ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    const int colours = 1 << std::min(depth, 8);
    if (type == PNG_COLOR_TYPE_PALETTE) {
      std::vector<png_color> pal(colours);
      std::vector<png_byte> alpha(colours);
      for (int i = 0; i < colours; ++i) {
        const auto v = static_cast<png_byte>(i * 255 / (colours - 1));
        pal[i] = {v, static_cast<png_byte>(255 - v), v};
        alpha[i] = static_cast<png_byte>(255 - i % 7);
      }
      png_set_PLTE(png, info, pal.data(), colours);
      png_set_tRNS(png, info, alpha.data(), colours, nullptr);
    }
    png_write_info(png, info);
    const int channels = type == PNG_COLOR_TYPE_RGB ? 3 : type == PNG_COLOR_TYPE_RGBA ? 4
                         : type == PNG_COLOR_TYPE_GRAY_ALPHA ? 2 : 1;
    const int bytes = depth == 16 ? 2 : 1;
    std::vector<std::vector<png_byte>> rows(im.h, std::vector<png_byte>(std::size_t(im.w) * channels * bytes + 8));
    for (int y = 0; y < im.h; ++y) {
      std::vector<png_byte>& row = rows[y];
      std::fill(row.begin(), row.end(), 0);
      for (int x = 0; x < im.w; ++x) {
        const std::uint8_t* p = &im.px[(std::size_t(y) * im.w + x) * 4];
        const int grey = (p[0] * 3 + p[1] * 6 + p[2]) / 10;
        if (depth < 8) {  // packed grey or palette indices, most significant bits first
          const int v = grey >> (8 - depth), per = 8 / depth;
          row[x / per] |= static_cast<png_byte>(v << (8 - depth * (x % per + 1)));
          continue;
        }
        int vals[4] = {p[0], p[1], p[2], p[3]};
        if (channels <= 2) vals[0] = grey, vals[1] = p[3];
        for (int c = 0; c < channels; ++c) {
          if (bytes == 2) {
            const int v16 = vals[c] * 257 + (x * 13 + y) % 7;  // low bits that 8-bit readers drop
            row[(x * channels + c) * 2] = static_cast<png_byte>(std::min(v16, 65535) >> 8);
            row[(x * channels + c) * 2 + 1] = static_cast<png_byte>(std::min(v16, 65535) & 0xFF);
          } else {
            row[x * channels + c] = static_cast<png_byte>(type == PNG_COLOR_TYPE_PALETTE ? grey : vals[c]);
          }
        }
      }
    }
    std::vector<png_bytep> ptrs(im.h);
    for (int y = 0; y < im.h; ++y) ptrs[y] = rows[y].data();
    png_write_image(png, ptrs.data());
    png_write_end(png, nullptr);
    ok = true;
  }
  png_destroy_write_struct(&png, &info);
  std::fclose(f);
  return ok;
}

enum class Jpeg { kBaseline420, kBaseline444, kGrey, kProgressive, kRestarts, kCmyk };

bool write_jpeg(const std::string& path, const Rgba8& im, Jpeg kind) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return false;
  jpeg_compress_struct cinfo{};
  jpeg_error_mgr jerr{};
  cinfo.err = jpeg_std_error(&jerr);
  jpeg_create_compress(&cinfo);
  jpeg_stdio_dest(&cinfo, f);
  cinfo.image_width = static_cast<JDIMENSION>(im.w);
  cinfo.image_height = static_cast<JDIMENSION>(im.h);
  const int channels = kind == Jpeg::kGrey ? 1 : kind == Jpeg::kCmyk ? 4 : 3;
  cinfo.input_components = channels;
  cinfo.in_color_space = kind == Jpeg::kGrey ? JCS_GRAYSCALE : kind == Jpeg::kCmyk ? JCS_CMYK : JCS_RGB;
  jpeg_set_defaults(&cinfo);
  if (kind == Jpeg::kCmyk) jpeg_set_colorspace(&cinfo, JCS_YCCK);  // Adobe's YCCK, with the Adobe marker
  jpeg_set_quality(&cinfo, 80, TRUE);
  if (kind == Jpeg::kBaseline444)
    for (int c = 0; c < cinfo.num_components; ++c) cinfo.comp_info[c].h_samp_factor = cinfo.comp_info[c].v_samp_factor = 1;
  if (kind == Jpeg::kProgressive) jpeg_simple_progression(&cinfo);
  if (kind == Jpeg::kRestarts) cinfo.restart_interval = 2;
  jpeg_start_compress(&cinfo, TRUE);
  std::vector<JSAMPLE> row(std::size_t(im.w) * channels);
  while (cinfo.next_scanline < cinfo.image_height) {
    const int y = static_cast<int>(cinfo.next_scanline);
    for (int x = 0; x < im.w; ++x) {
      const std::uint8_t* p = &im.px[(std::size_t(y) * im.w + x) * 4];
      if (channels == 1) row[x] = static_cast<JSAMPLE>((p[0] * 3 + p[1] * 6 + p[2]) / 10);
      else if (channels == 3) for (int c = 0; c < 3; ++c) row[x * 3 + c] = p[c];
      else for (int c = 0; c < 4; ++c) row[x * 4 + c] = static_cast<JSAMPLE>(c < 3 ? 255 - p[c] : p[3]);
    }
    JSAMPROW r = row.data();
    jpeg_write_scanlines(&cinfo, &r, 1);
  }
  jpeg_finish_compress(&cinfo);
  jpeg_destroy_compress(&cinfo);
  std::fclose(f);
  return true;
}

bool images(const std::string& texture, const std::string& stem) {
  const surftex::Image img = surftex::load_image(texture);
  const Rgba8 im = crop(img, 21, 14);  // odd sizes: partial bytes, blocks and interlace passes
  const std::string png = dir("image_png") + "/" + stem, jpg = dir("image_jpeg") + "/" + stem;
  bool ok = true;
  const std::tuple<int, int, bool, const char*> pngs[] = {
      {PNG_COLOR_TYPE_GRAY, 1, false, "_grey1"},         {PNG_COLOR_TYPE_GRAY, 2, false, "_grey2"},
      {PNG_COLOR_TYPE_GRAY, 4, true, "_grey4_adam7"},    {PNG_COLOR_TYPE_GRAY, 8, false, "_grey8"},
      {PNG_COLOR_TYPE_GRAY, 16, false, "_grey16"},       {PNG_COLOR_TYPE_GRAY_ALPHA, 8, false, "_ga8"},
      {PNG_COLOR_TYPE_GRAY_ALPHA, 16, true, "_ga16_adam7"}, {PNG_COLOR_TYPE_RGB, 8, false, "_rgb8"},
      {PNG_COLOR_TYPE_RGB, 8, true, "_rgb8_adam7"},      {PNG_COLOR_TYPE_RGB, 16, false, "_rgb16"},
      {PNG_COLOR_TYPE_RGBA, 8, false, "_rgba8"},         {PNG_COLOR_TYPE_RGBA, 16, true, "_rgba16_adam7"},
      {PNG_COLOR_TYPE_PALETTE, 8, false, "_palette8"},   {PNG_COLOR_TYPE_PALETTE, 4, true, "_palette4_adam7"},
      {PNG_COLOR_TYPE_PALETTE, 1, false, "_palette1"}};
  for (const auto& [type, depth, interlace, suffix] : pngs) ok &= write_png(png + suffix + ".png", im, type, depth, interlace);
  const std::pair<Jpeg, const char*> jpegs[] = {{Jpeg::kBaseline420, "_420"}, {Jpeg::kBaseline444, "_444"},
                                                {Jpeg::kGrey, "_grey"},       {Jpeg::kProgressive, "_progressive"},
                                                {Jpeg::kRestarts, "_restarts"}, {Jpeg::kCmyk, "_cmyk"}};
  for (const auto& [kind, suffix] : jpegs) ok &= write_jpeg(jpg + suffix + ".jpg", im, kind);
  return ok;
}

// ---- eval results ----------------------------------------------------------------------------

bool results(const std::string& texture) {
  bool ok = true;
  surftex::TriMesh tetra;
  tetra.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  tetra.faces = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  for (const auto rule : {surftex::SubdivisionRule::kButterfly, surftex::SubdivisionRule::kMidpoint}) {
    const surftex::FaceHierarchy h = surftex::FaceHierarchy::from_base(tetra, 2, rule);
    const surftex::TriMesh& fine = h.finest().mesh;
    surftex::FaceColours colours(fine.faces.size());
    for (std::size_t f = 0; f < colours.size(); ++f)
      colours[f] = {static_cast<std::uint8_t>(f * 37), static_cast<std::uint8_t>(f * 11), static_cast<std::uint8_t>(255 - f)};
    surftex::write_ply(dir("eval_result") + (rule == surftex::SubdivisionRule::kButterfly ? "/butterfly.ply" : "/midpoint.ply"),
                       fine, colours);
  }
  // A planar result: the smallest valid image for two levels is 6 px; this one is 13 x 12.
  const surftex::Image img = surftex::load_image(texture);
  ok &= write_png(dir("eval_result") + "/planar.png", crop(img, 13, 12), PNG_COLOR_TYPE_RGB, 8, false);
  return ok;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: make_seed_corpus OUTDIR [mesh.obj ...] [texture.png ...]\n");
    return 2;
  }
  g_out = argv[1];
  fs::create_directories(g_out);
  const std::string tetra = (g_out / "tetra_src.obj").string();
  std::ofstream(tetra) << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
  bool ok = convert(tetra, "tetra");
  fs::remove(tetra);
  hand_written_meshes();
  std::string first_texture;
  for (int i = 2; i < argc; ++i) {
    const fs::path p(argv[i]);
    if (p.extension() == ".png" || p.extension() == ".jpg") {
      ok &= images(argv[i], p.stem().string());
      if (first_texture.empty()) first_texture = argv[i];
    } else {
      ok &= convert(argv[i], p.stem().string());
    }
  }
  if (!first_texture.empty()) ok &= results(first_texture);
  return ok ? 0 : 1;
}
