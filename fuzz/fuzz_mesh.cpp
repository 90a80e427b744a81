// libFuzzer target for one mesh reader (SURFTEX_FUZZ_EXT: .obj, .ply, .off, .stl, .gltf or .glb).
#include <cstdlib>

#include "fuzz_checks.h"
#include "fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (!surftex::fuzz::check_mesh_file(surftex::fuzz::write_input(data, size, SURFTEX_FUZZ_EXT)).empty()) std::abort();
  return 0;
}
