// FNV-1a, 64 bit: a fingerprint of output bytes (the golden-output tests and the benchmarks'
// output_hash). Not a cryptographic hash.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

namespace surftex {

inline std::uint64_t fnv1a(const void* data, std::size_t n) {
  std::uint64_t h = 1469598103934665603ull;
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < n; ++i) {
    h ^= p[i];
    h *= 1099511628211ull;
  }
  return h;
}

/// The FNV-1a hash of n bytes as 16 lower-case hex digits.
inline std::string hash_hex(const void* data, std::size_t n) {
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(fnv1a(data, n)));
  return hex;
}

inline std::string hash_hex(std::string_view bytes) { return hash_hex(bytes.data(), bytes.size()); }

}  // namespace surftex
