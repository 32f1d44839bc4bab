#ifndef BRECCIA_IO_ATOMIC_FILE_HPP
#define BRECCIA_IO_ATOMIC_FILE_HPP

/// Writes a whole file under a temporary name and renames it into place, so that a reader (or a run
/// that is killed) never sees a half-written file.

#include <filesystem>
#include <fstream>
#include <functional>
#include <stdexcept>
#include <string>
#include <system_error>

namespace breccia::io {

/// Calls write(stream) on a binary stream for path + ".tmp", then renames it to path. Throws
/// std::runtime_error naming the path if the file cannot be written.
inline void write_atomically(const std::filesystem::path& path, const std::function<void(std::ostream&)>& write) {
  if (path.has_parent_path()) {
    std::filesystem::create_directories(path.parent_path());
  }
  std::filesystem::path temporary = path;
  temporary += ".tmp";
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) {
      throw std::runtime_error("breccia: cannot open " + temporary.string() + " for writing");
    }
    write(out);
    out.flush();
    if (!out) {
      throw std::runtime_error("breccia: writing " + temporary.string() + " failed (disk full?)");
    }
  }
  std::error_code error;
  std::filesystem::rename(temporary, path, error);
  if (error) {
    throw std::runtime_error("breccia: cannot rename " + temporary.string() + " to " + path.string() + ": " +
                             error.message());
  }
}

}  // namespace breccia::io

#endif  // BRECCIA_IO_ATOMIC_FILE_HPP
