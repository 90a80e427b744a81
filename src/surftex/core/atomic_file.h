// Atomic file replacement: every file surftex writes goes through here, so that a failed or
// interrupted write never leaves a half-written file, nor destroys a good one it was replacing.
//
// The bytes go to a fresh temporary file in the destination's own directory (same file system,
// so the final rename is atomic on POSIX), which is flushed, fsync'ed and then renamed over the
// target. On any failure the temporary is removed and the target is left as it was.
#pragma once

#include <cstddef>
#include <functional>
#include <iosfwd>
#include <string>
#include <string_view>

namespace surftex {

/// Writes the file `path` atomically with the bytes `write` puts into the (binary) stream.
/// The stream is a std::ofstream on a temporary file "<dir>/.<name>.tmp-<pid>-<n>"; `write` may
/// throw, in which case the temporary is removed and the exception propagates unchanged.
/// The new file gets the usual permissions (0666 minus the umask); a symlink at `path` is
/// replaced by a regular file (not followed).
/// \throw IoError the path is empty or names a directory, its directory does not exist or is
///                not writable, or writing, syncing or renaming fails (disk full, I/O error).
///                The message names `path`.
void write_file_atomically(const std::string& path, const std::function<void(std::ostream&)>& write);

/// The same with a byte string already in memory.
void write_file_atomically(const std::string& path, std::string_view bytes);

}  // namespace surftex
