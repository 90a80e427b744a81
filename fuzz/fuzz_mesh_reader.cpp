// libFuzzer target for the mesh readers and the repair: the input bytes are written to a temp
// file with each supported extension and loaded. Anything but a surftex::Error escaping, a
// crash, a sanitizer report or a leak is a finding.
// SURFTEX_FUZZ_FORMATS=ply,off,... restricts the extensions (assimp's OBJ loader memsets a
// 16 MiB buffer per file, which dominates the run time under ASan).
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "surftex/core/error.h"
#include "surftex/mesh/io.h"
#include "surftex/mesh/repair.h"
#include "surftex/mesh/trimesh.h"

namespace {

const std::string& temp_dir() {
  static const std::string dir = [] {
    char templ[] = "/tmp/surftex-fuzz-XXXXXX";
    if (!mkdtemp(templ)) std::abort();
    return std::string(templ);
  }();
  return dir;
}

const std::vector<std::string>& extensions() {
  static const std::vector<std::string> list = [] {
    std::vector<std::string> all{".obj", ".ply", ".off", ".stl", ".gltf", ".glb"}, chosen;
    const char* env = std::getenv("SURFTEX_FUZZ_FORMATS");
    if (!env || !*env) return all;
    const std::string want = std::string(",") + env + ",";
    for (const std::string& e : all)
      if (want.find("," + e.substr(1) + ",") != std::string::npos) chosen.push_back(e);
    return chosen.empty() ? all : chosen;
  }();
  return list;
}

bool write_file(const std::string& path, const std::uint8_t* data, std::size_t size) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return false;
  const bool ok = std::fwrite(data, 1, size, f) == size;
  return std::fclose(f) == 0 && ok;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  for (const std::string& ext : extensions()) {
    const std::string path = temp_dir() + "/input" + ext;
    if (!write_file(path, data, size)) std::abort();
    // Reading may refuse the input; repair may refuse it as TopologyError. What repair accepts
    // must build a Connectivity: an exception escaping from here is a finding (repair bug).
    surftex::MeshData got;
    bool repaired = false;
    try {
      got = surftex::read_mesh_file(path);
      surftex::repair_mesh(got.mesh, &got.face_colours);
      repaired = true;
    } catch (const surftex::Error&) {
    }
    if (repaired) {
      if (got.mesh.num_faces() <= 0) std::abort();
      if (!got.face_colours.empty() && got.face_colours.size() != got.mesh.faces.size()) std::abort();
      const surftex::Connectivity c(got.mesh);
      (void)surftex::topology(got.mesh, c);
    }
    std::remove(path.c_str());
  }
  return 0;
}
