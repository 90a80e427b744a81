// libFuzzer target for the image reader (SURFTEX_FUZZ_EXT: .png or .jpg; load_image sniffs the
// content, so the two targets differ by their seed corpora).
#include <cstdlib>

#include "fuzz_checks.h"
#include "fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (!surftex::fuzz::check_image_file(surftex::fuzz::write_input(data, size, SURFTEX_FUZZ_EXT)).empty()) std::abort();
  return 0;
}
