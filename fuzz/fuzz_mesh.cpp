// libFuzzer target for one mesh reader (SURFTEX_FUZZ_EXT: .obj, .ply, .off, .stl, .gltf or .glb).
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <new>

#include "fuzz_checks.h"
#include "fuzz_common.h"

#ifdef SURFTEX_FUZZ_OBJ_CACHE
// assimp 5.2.5's OBJ importer makes an IOStreamBuffer for every file, whose constructor allocates
// a 16 MiB line cache, zero-fills it (std::vector::resize) and fills it with '\n' (std::fill),
// whatever the file's size: IOStreamBuffer::open() only shrinks the part it reads (m_cacheSize =
// min(FileSize(), 16 MiB)), not the vector (assimp/IOStreamBuffer.h). Under AddressSanitizer each
// such allocation was a fresh mmap, and its page faults capped this target at ~10 executions per
// second; the two 16 MiB fills then held it at ~120. So this target
// - hands out one kept 16 MiB block for that size (one at a time; anything else goes to malloc,
//   which ASan still checks), so the pages stay mapped between inputs, and
// - keeps that block filled with '\n' between inputs: the constructor's zero fill of the block is
//   skipped (the '\n' fill overwrites it before anything reads the cache; the block aborts when
//   freed or handed out again with a zero fill still pending, so a change in assimp shows), and
//   the '\n' fill rewrites only the bytes earlier inputs could have changed (the cache is written
//   only by the stream's Read, at most min(size, 16 MiB) bytes from its start).
// What assimp sees is the same bytes; only the cost of writing 32 MiB per input is gone.
extern "C" void* __asan_memset(void* block, int c, std::size_t size);
namespace {
constexpr std::size_t kObjBuffer = std::size_t(4096) * 4096;
alignas(64) char g_block[kObjBuffer];
bool g_block_used = false;
bool g_zero_pending = false;         // a zero fill of the block was skipped; the '\n' fill must follow
std::size_t g_dirty = kObjBuffer;    // bytes from the block's start that may differ from '\n'
void* allocate(std::size_t n) {
  if (n == kObjBuffer && !g_block_used) {
    if (g_zero_pending) std::abort();
    g_block_used = true;
    return g_block;
  }
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void release(void* p) noexcept {
  if (p == g_block) {
    if (g_zero_pending) std::abort();  // zero-filled (skipped) but never refilled: not IOStreamBuffer
    g_block_used = false;
    return;
  }
  std::free(p);
}
}  // namespace
extern "C" void* memset(void* block, int c, std::size_t size) {
  // libstdc++ 12 value-initialises a vector<char> by writing its first byte and then filling
  // the rest (memset(p + 1, 0, n - 1)); the '\n' fill is memset(p, '\n', n).
  if (block == g_block + 1 && size == kObjBuffer - 1 && c == 0 && g_block_used && !g_zero_pending) {
    g_zero_pending = true;
    return block;
  }
  if (block == g_block && size == kObjBuffer && g_block_used) {
    if (c == '\n') {
      g_zero_pending = false;
      __asan_memset(block, '\n', std::max<std::size_t>(g_dirty, 1));  // (byte 0: the value-initialised one)
      g_dirty = 0;
      return block;
    }
    g_zero_pending = false;
    g_dirty = kObjBuffer;
  }
  return __asan_memset(block, c, size);
}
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
#ifdef SURFTEX_FUZZ_OBJ_CACHE
  g_dirty = std::max(g_dirty, std::min(size, kObjBuffer));  // what this input's reads may have written
#endif
  return 0;
}
