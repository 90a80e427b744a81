// libFuzzer target for one mesh reader (SURFTEX_FUZZ_EXT: .obj, .ply, .off, .stl, .gltf or .glb).
#include <cstdio>
#include <cstdlib>
#include <new>

#include "fuzz_checks.h"
#include "fuzz_common.h"

#ifdef SURFTEX_FUZZ_OBJ_CACHE
// assimp 5.2.5's OBJ importer allocates and fills a 16 MiB line buffer (IOStreamBuffer) for every
// file. Under AddressSanitizer each such allocation is a fresh mmap, and its page faults capped
// this target at ~10 executions per second. This target's operator new hands out one kept 16 MiB
// block for that size (one at a time; anything else goes to malloc, which ASan still checks), so
// the pages stay mapped between inputs.
namespace {
constexpr std::size_t kObjBuffer = std::size_t(4096) * 4096;
alignas(64) char g_block[kObjBuffer];
bool g_block_used = false;
void* allocate(std::size_t n) {
  if (n == kObjBuffer && !g_block_used) {
    g_block_used = true;
    return g_block;
  }
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void release(void* p) noexcept {
  if (p == g_block) {
    g_block_used = false;
    return;
  }
  std::free(p);
}
}  // namespace
void* operator new(std::size_t n) { return allocate(n); }
void* operator new[](std::size_t n) { return allocate(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return allocate(n);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept { return operator new(n, t); }
void operator delete(void* p) noexcept { release(p); }
void operator delete[](void* p) noexcept { release(p); }
void operator delete(void* p, std::size_t) noexcept { release(p); }
void operator delete[](void* p, std::size_t) noexcept { release(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { release(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { release(p); }
#endif

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (!surftex::fuzz::check_mesh_file(surftex::fuzz::write_input(data, size, SURFTEX_FUZZ_EXT)).empty()) std::abort();
  return 0;
}
