// Shared by the fuzz targets: the input bytes become a file (the readers take paths, as the tool
// does) in a private temporary folder, with the extension the target reads.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace surftex::fuzz {

inline const std::string& temp_dir() {
  static const std::string dir = [] {
    // In memory (/dev/shm) where there is one: creating the input file on a disk-backed /tmp
    // took ~10 % of a small input's time.
    char shm[] = "/dev/shm/surftex-fuzz-XXXXXX";
    if (mkdtemp(shm)) return std::string(shm);
    char templ[] = "/tmp/surftex-fuzz-XXXXXX";
    if (!mkdtemp(templ)) std::abort();
    return std::string(templ);
  }();
  return dir;
}

/// Writes the input to <temp>/input<ext>; aborts when it cannot (a broken harness, not a finding).
inline std::string write_input(const std::uint8_t* data, std::size_t size, const std::string& ext) {
  const std::string path = temp_dir() + "/input" + ext;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) std::abort();
  const bool ok = std::fwrite(data, 1, size, f) == size;
  if (std::fclose(f) != 0 || !ok) std::abort();
  return path;
}

}  // namespace surftex::fuzz
