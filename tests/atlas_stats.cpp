// Prints the generated atlas of each test mesh (the table of docs/texture-maps.md, "The atlas").
// Not a test: build the target atlas_stats and run it, e.g.
//   build/tests/atlas_stats            (texture 1024, every mesh of data/meshes)
//   build/tests/atlas_stats 2048 torus_knot bunny
// SURFTEX_DUMP=DIR writes DIR/MESH_atlas.png: the layout, each chart one colour, the rest
// black. SURFTEX_CONE, SURFTEX_SPLIT_CONVEXITY and SURFTEX_SPLIT_MIN_FACES set the AtlasOptions
// max_normal_angle_deg, split_below_convexity and split_min_faces, SURFTEX_MERGE_STRETCH
// merge_max_stretch (0: no merging), SURFTEX_MERGE_CONVEXITY merge_min_convexity, SURFTEX_ANISOTROPY
// max_anisotropy.
#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "surftex/bake/atlas.h"
#include "surftex/bake/bake.h"  // TextureImage, encode_png
#include "surftex/mesh/io.h"

using namespace surftex;

int main(int argc, char** argv) {
  int size = 1024;
  std::vector<std::string> meshes;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i == 1 && !a.empty() && a[0] >= '0' && a[0] <= '9') size = std::atoi(a.c_str());
    else meshes.push_back(a);
  }
  if (meshes.empty()) meshes = {"bunny", "sphere", "torus_knot", "elephant", "mech_holes", "teapot_unclean"};
  const char* dump = std::getenv("SURFTEX_DUMP");
  std::printf("| mesh | faces | charts (projected, split, merges) | coverage | L2 stretch | density (chart / mean) | seconds |\n|---|---|---|---|---|---|---|\n");
  for (const std::string& name : meshes) {
    const TriMesh m = load_mesh(std::string(SURFTEX_REPO_DATA) + "/meshes/" + name + ".obj");
    AtlasOptions o;
    o.texture_size = size;
    if (const char* e = std::getenv("SURFTEX_SPLIT_CONVEXITY")) o.split_below_convexity = std::atof(e);
    if (const char* e = std::getenv("SURFTEX_CONE")) o.max_normal_angle_deg = std::atof(e);
    if (const char* e = std::getenv("SURFTEX_SPLIT_MIN_FACES")) o.split_min_faces = std::atoi(e);
    if (const char* e = std::getenv("SURFTEX_MERGE_STRETCH")) o.merge_max_stretch = std::atof(e);
    if (const char* e = std::getenv("SURFTEX_MERGE_CONVEXITY")) o.merge_min_convexity = std::atof(e);
    if (const char* e = std::getenv("SURFTEX_ANISOTROPY")) o.max_anisotropy = std::atof(e);
    AtlasReport r;
    std::vector<Index> chart;
    const CornerUVs uvs = make_atlas(m, o, &r, &chart);
    std::printf("| %s | %d | %d (%d proj, %d split, %d merges) | %.3f | %.4f | %.3f - %.3f | %.2f |\n", name.c_str(), m.num_faces(), r.charts, r.projected_charts, r.split_charts, r.merged_charts,
                r.coverage, r.l2_stretch, r.density_min, r.density_max, r.seconds);
    std::fflush(stdout);
    if (!dump) continue;
    // Each texel whose centre lies in a UV triangle takes its chart's colour; the rest black.
    TextureImage img;
    img.width = img.height = size;
    img.texels.assign(static_cast<std::size_t>(size) * size, {0, 0, 0});
    for (Index f = 0; f < m.num_faces(); ++f) {
      const unsigned h = static_cast<unsigned>(chart[f] + 1) * 2654435761u;
      const std::array<std::uint8_t, 3> c = {static_cast<std::uint8_t>(64 + (h >> 8) % 192),
                                             static_cast<std::uint8_t>(64 + (h >> 16) % 192),
                                             static_cast<std::uint8_t>(64 + (h >> 24) % 192)};
      double x[3], y[3];
      for (int i = 0; i < 3; ++i) x[i] = uvs[f][i][0] * size, y[i] = (1 - uvs[f][i][1]) * size;
      const double area = (x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0]);
      if (area == 0) continue;
      const int x0 = std::max(0, static_cast<int>(std::min({x[0], x[1], x[2]})));
      const int x1 = std::min(size - 1, static_cast<int>(std::max({x[0], x[1], x[2]})));
      const int y0 = std::max(0, static_cast<int>(std::min({y[0], y[1], y[2]})));
      const int y1 = std::min(size - 1, static_cast<int>(std::max({y[0], y[1], y[2]})));
      for (int ty = y0; ty <= y1; ++ty)
        for (int tx = x0; tx <= x1; ++tx) {
          const double px = tx + 0.5, py = ty + 0.5;
          bool in = true;
          for (int i = 0; i < 3 && in; ++i) {
            const int j = (i + 1) % 3;
            in = ((x[j] - x[i]) * (py - y[i]) - (px - x[i]) * (y[j] - y[i])) * area >= 0;
          }
          if (in) img.texels[static_cast<std::size_t>(ty) * size + tx] = c;
        }
    }
    std::ofstream(std::string(dump) + "/" + name + "_atlas.png", std::ios::binary) << encode_png(img);
  }
}
