// The ranges of the numbers a user sets (flags of `surftex synth`, `info`, `eval`), each
// checked once, here, by the library's validate functions; the command line only translates
// flags. Every check throws InvalidArgument with a one-line message naming the flag.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>

#include "surftex/core/error.h"

namespace surftex {

inline constexpr int kMaxLevels = 8;                       ///< --levels K
inline constexpr std::int64_t kMaxFinestFaces = 50'000'000;  ///< --faces
inline constexpr int kMaxPlane = 16384;                    ///< --plane N (pixels)
inline constexpr int kMaxPasses = 16;                      ///< --passes
inline constexpr double kMaxPenaltyBase = 1e6;             ///< --penalty

inline void check_levels(int levels, const char* flag = "--levels") {
  if (levels < 1 || levels > kMaxLevels)
    throw InvalidArgument(std::string(flag) + " must be between 1 and " + std::to_string(kMaxLevels) + " (got " +
                          std::to_string(levels) + ")");
}

/// A finest face count: positive and at most kMaxFinestFaces.
inline void check_faces(std::int64_t faces) {
  if (faces <= 0) throw InvalidArgument("--faces must be positive (got " + std::to_string(faces) + ")");
  if (faces > kMaxFinestFaces)
    throw InvalidArgument("--faces " + std::to_string(faces) + " is too many (at most " + std::to_string(kMaxFinestFaces) + ")");
}

inline void check_range(double value, double lo, double hi, const std::string& what) {
  if (!(value >= lo && value <= hi))  // (NaN fails too)
  {
    char got[32];
    std::snprintf(got, sizeof got, "%g", value);
    throw InvalidArgument(what + " (got " + got + ")");
  }
}

}  // namespace surftex
