// The issue-20 texture figures (not a test; run by hand or from scripts/bench.sh):
//   bench_bake [finest_faces=1000000] [texture_size=4096, 0: default] [reference=1]
// Builds a synthesis surface of about finest_faces faces (the bunny remeshed, butterfly
// levels up to the count) with a deterministic face signal, an atlas on the input bunny,
// and times the bake (the fast path, and with reference=1 also the per-texel reference path in
// the same run: the speed-up and the texels that differ); then writes the textured GLB of the input mesh (PNG, and JPEG quality 90) and the per-face GLB
// of the surface and prints their sizes. Prints one JSON object.
#include <omp.h>

#include <chrono>
#include <cstdio>
#include <ctime>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "surftex/bake/atlas.h"
#include "surftex/bake/bake.h"
#include "surftex/hierarchy/face_hierarchy.h"
#include "surftex/mesh/export.h"
#include "surftex/mesh/io.h"
#include "surftex/mesh/remesh.h"

using namespace surftex;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
  const std::int64_t faces = argc > 1 ? std::atoll(argv[1]) : 1000000;
  const int size_arg = argc > 2 ? std::atoi(argv[2]) : 4096;  // 0: the default size for the faces
  const bool with_reference = argc > 3 ? std::atoi(argv[3]) != 0 : true;
  const std::string dir = std::filesystem::temp_directory_path() / "surftex-bench-bake";
  std::filesystem::create_directories(dir);
  const TriMesh input = load_mesh(std::string(SURFTEX_REPO_DATA) + "/meshes/bunny.obj");
  const int levels = 5;
  RemeshOptions ro;
  ro.target_faces = base_target_faces(faces, levels);
  const FaceHierarchy h = FaceHierarchy::from_base(remesh_to_base(input, ro), levels, SubdivisionRule::kButterfly);
  const TriMesh& fine = h.finest().mesh;
  const int size = size_arg > 0 ? size_arg : default_texture_size(fine.num_faces());
  FaceSignal signal(fine.faces.size());
  for (Index f = 0; f < fine.num_faces(); ++f) {  // a smooth pattern plus per-face noise
    const Vec3 c = face_centroid(fine, f);
    const unsigned hsh = static_cast<unsigned>(f) * 2654435761u;
    for (int k = 0; k < 3; ++k)
      signal[f][k] = static_cast<float>(0.5 + 0.3 * std::sin(40 * c[k]) + 0.2 * ((hsh >> (8 * k)) & 255) / 255.0 - 0.1);
  }
  AtlasOptions ao;
  ao.texture_size = size;
  AtlasReport ar;
  const CornerUVs uvs = make_atlas(input, ao, &ar);
  BakeOptions bo;
  bo.size = size;
  BakeReport br;
  const std::clock_t c0 = std::clock();  // process CPU time, all threads: the machine may be shared
  const TextureImage tex = bake_texture(input, uvs, fine, signal, bo, &br);
  const double bake_cpu = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  double ref_seconds = 0, ref_cpu = 0;
  long long differing = 0;
  int max_diff = 0;
  if (with_reference) {
    BakeOptions ro2 = bo;
    ro2.reference = true;
    BakeReport rr;
    const std::clock_t c1 = std::clock();
    const TextureImage ref = bake_texture(input, uvs, fine, signal, ro2, &rr);
    ref_cpu = static_cast<double>(std::clock() - c1) / CLOCKS_PER_SEC;
    ref_seconds = rr.seconds;
    for (std::size_t i = 0; i < ref.texels.size(); ++i) {
      int d = 0;
      for (int c = 0; c < 3; ++c) d = std::max(d, std::abs(int(ref.texels[i][c]) - int(tex.texels[i][c])));
      differing += d > 0;
      max_diff = std::max(max_diff, d);
    }
  }
  const auto t1 = Clock::now();
  const std::string png = encode_png(tex);
  const double png_s = std::chrono::duration<double>(Clock::now() - t1).count();
  write_textured_glb(dir + "/textured.glb", input, uvs, png);
  write_textured_glb(dir + "/textured_jpeg.glb", input, uvs, encode_jpeg(tex, 90));  // --texture-jpeg 90
  write_glb(dir + "/surface.glb", fine, to_face_colours(signal));
  const auto textured = std::filesystem::file_size(dir + "/textured.glb");
  const auto per_face = std::filesystem::file_size(dir + "/surface.glb");
  const auto textured_jpeg = std::filesystem::file_size(dir + "/textured_jpeg.glb");
  std::printf(
      "{\"threads\": %d, \"finest_faces\": %d, \"texture_size\": %d, \"covered_texels\": %lld, \"bake_seconds\": %.3f, "
      "\"bake_cpu_seconds\": %.3f, \"reference_seconds\": %.3f, \"reference_cpu_seconds\": %.3f, \"speedup\": %.2f, "
      "\"differing_texels\": %lld, \"max_channel_difference\": %d, \"png_seconds\": %.3f, \"atlas_seconds\": %.3f, \"atlas_charts\": %d, \"atlas_coverage\": %.4f, \"atlas_l2_stretch\": %.4f, "
      "\"textured_glb_bytes\": %llu, \"per_face_glb_bytes\": %llu, \"ratio\": %.4f, \"textured_jpeg90_glb_bytes\": %llu, "
      "\"jpeg_ratio\": %.4f}\n",
      omp_get_max_threads(), fine.num_faces(), size, static_cast<long long>(br.covered_texels), br.seconds, bake_cpu, ref_seconds, ref_cpu,
      with_reference ? ref_seconds / br.seconds : 0.0, differing, max_diff, png_s, ar.seconds,
      ar.charts, ar.coverage, ar.l2_stretch, static_cast<unsigned long long>(textured), static_cast<unsigned long long>(per_face),
      static_cast<double>(textured) / per_face, static_cast<unsigned long long>(textured_jpeg),
      static_cast<double>(textured_jpeg) / per_face);
  std::filesystem::remove_all(dir);
  return 0;
}
