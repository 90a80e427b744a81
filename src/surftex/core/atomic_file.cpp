#include "surftex/core/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "surftex/core/error.h"

namespace surftex {
namespace {

namespace fs = std::filesystem;

std::string errno_text(int e) { return std::strerror(e); }

// Creates an empty, new temporary file next to `target` (O_EXCL: never an existing one).
fs::path create_temp_beside(const fs::path& target, const std::string& path_for_messages) {
  static std::atomic<unsigned> counter{0};
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::string stem = ".";  // built step by step: g++ 12 gives a false -Wrestrict on "." + string
  stem += target.filename().string();
  stem += ".tmp-" + std::to_string(::getpid()) + "-";
  for (int attempt = 0; attempt < 100; ++attempt) {
    const fs::path tmp = dir / (stem + std::to_string(counter.fetch_add(1)));
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd >= 0) {
      ::close(fd);
      return tmp;
    }
    if (errno != EEXIST) {
      throw IoError("cannot write '" + path_for_messages + "': cannot create a file in '" + dir.string() +
                    "' (" + errno_text(errno) + ")");
    }
  }
  throw IoError("cannot write '" + path_for_messages + "': no free temporary file name in '" + dir.string() + "'");
}

// fsync so that the rename cannot become visible before the data (ext4 and others reorder).
bool sync_file(const fs::path& p) {
  const int fd = ::open(p.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  const bool ok = ::fsync(fd) == 0;
  return ::close(fd) == 0 && ok;
}

}  // namespace

void write_file_atomically(const std::string& path, const std::function<void(std::ostream&)>& write) {
  if (path.empty()) throw IoError("cannot write a file with an empty path");
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    throw IoError("cannot write '" + path + "': directory '" + dir.string() + "' does not exist (create it first)");
  }
  if (fs::is_directory(target, ec)) throw IoError("cannot write '" + path + "': it is a directory");

  const fs::path tmp = create_temp_beside(target, path);
  try {
    {
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      if (!out) throw IoError("cannot write '" + path + "': cannot open temporary file '" + tmp.string() + "'");
      write(out);
      out.flush();
      if (!out) throw IoError("cannot write '" + path + "': write failed (disk full or I/O error)");
      out.close();
      if (out.fail()) throw IoError("cannot write '" + path + "': closing failed (disk full or I/O error)");
    }
    if (!sync_file(tmp)) throw IoError("cannot write '" + path + "': syncing to disk failed (" + errno_text(errno) + ")");
    if (std::rename(tmp.c_str(), target.c_str()) != 0) {
      throw IoError("cannot write '" + path + "': renaming the temporary file failed (" + errno_text(errno) + ")");
    }
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
}

void write_file_atomically(const std::string& path, std::string_view bytes) {
  write_file_atomically(path, [&](std::ostream& out) { out.write(bytes.data(), static_cast<std::streamsize>(bytes.size())); });
}

}  // namespace surftex
