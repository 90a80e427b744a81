// libFuzzer target for the result reader of `surftex eval` (load_result): the input is a planar
// result PNG when it starts with the PNG signature, else a result PLY.
#include <cstdlib>
#include <cstring>

#include "fuzz_checks.h"
#include "fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const bool png = size >= 4 && std::memcmp(data, "\x89PNG", 4) == 0;
  if (!surftex::fuzz::check_result_file(surftex::fuzz::write_input(data, size, png ? ".png" : ".ply")).empty())
    std::abort();
  return 0;
}
