// Rows of 16 floats for the exact search's bounds (GCC/Clang vector extension: one AVX-512,
// two AVX or four SSE registers, whatever the target has).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#if defined(__AVX__)
#include <immintrin.h>
#endif

namespace surftex::exact {

typedef float Lanes __attribute__((vector_size(64)));
typedef std::int32_t LaneInts __attribute__((vector_size(64)));
static_assert(sizeof(Lanes) == 16 * sizeof(float));

inline Lanes load(const float* p) {
  Lanes v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline Lanes vmin(Lanes a, Lanes b) { return a < b ? a : b; }
inline Lanes vmax(Lanes a, Lanes b) { return a > b ? a : b; }
inline Lanes positive(Lanes a) { return vmax(a, Lanes{}); }
inline float hmin(Lanes v) {
  v = vmin(v, __builtin_shuffle(v, LaneInts{8, 9, 10, 11, 12, 13, 14, 15, 0, 1, 2, 3, 4, 5, 6, 7}));
  v = vmin(v, __builtin_shuffle(v, LaneInts{4, 5, 6, 7, 0, 1, 2, 3, 12, 13, 14, 15, 8, 9, 10, 11}));
  v = vmin(v, __builtin_shuffle(v, LaneInts{2, 3, 0, 1, 6, 7, 4, 5, 10, 11, 8, 9, 14, 15, 12, 13}));
  v = vmin(v, __builtin_shuffle(v, LaneInts{1, 0, 3, 2, 5, 4, 7, 6, 9, 8, 11, 10, 13, 12, 15, 14}));
  return v[0];
}
inline float hsum(Lanes v) {
  v += __builtin_shuffle(v, LaneInts{8, 9, 10, 11, 12, 13, 14, 15, 0, 1, 2, 3, 4, 5, 6, 7});
  v += __builtin_shuffle(v, LaneInts{4, 5, 6, 7, 0, 1, 2, 3, 12, 13, 14, 15, 8, 9, 10, 11});
  v += __builtin_shuffle(v, LaneInts{2, 3, 0, 1, 6, 7, 4, 5, 10, 11, 8, 9, 14, 15, 12, 13});
  v += __builtin_shuffle(v, LaneInts{1, 0, 3, 2, 5, 4, 7, 6, 9, 8, 11, 10, 13, 12, 15, 14});
  return v[0];
}
// (Square roots are correctly rounded on every path: the same result.)
inline Lanes vsqrt(Lanes v) {
#if defined(__AVX512F__)
  __m512 x;
  std::memcpy(&x, &v, sizeof x);
  x = _mm512_maskz_sqrt_ps(static_cast<__mmask16>(0xFFFF), x);
  std::memcpy(&v, &x, sizeof x);
#elif defined(__AVX__)
  __m256 x[2];
  std::memcpy(x, &v, sizeof x);
  x[0] = _mm256_sqrt_ps(x[0]);
  x[1] = _mm256_sqrt_ps(x[1]);
  std::memcpy(&v, x, sizeof x);
#else
  for (int l = 0; l < 16; ++l) v[l] = std::sqrt(v[l]);
#endif
  return v;
}

}  // namespace surftex::exact
