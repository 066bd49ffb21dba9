// The one way every layer writes a file: atomically (an exclusive temporary in
// the same folder, never through a symlink, every write and the close checked,
// fsync, rename, fsync of the folder); it never replaces anything but a regular
// file and leaves the old file intact when it fails. Throws IoError (the
// training side; the inference library writes no files). POSIX, header-only.
#pragma once

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "nmd/core/error.hpp"

namespace nmd {

namespace file_detail {
inline std::string write_errno_text() {
  return std::strerror(errno);
}
}  // namespace file_detail

// Writes bytes to path atomically. Throws IoError naming the path; on failure
// the previous file at path is intact and the temporary removed.
inline void write_file_atomic(const std::string& path, const unsigned char* data,
                              std::size_t size) {
  const auto errno_text = file_detail::write_errno_text;
  struct stat st {};
  if (::lstat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode))
    throw IoError("cannot write " + path + ": it exists and is not a regular file");
  const std::size_t slash = path.find_last_of('/');
  const std::string dir =
      slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  // Same folder, so the rename is atomic (one file system); created exclusively
  // and never through a symlink, so a planted name cannot redirect the write.
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  ::unlink(tmp.c_str());  // a stale temporary of ours (same pid, earlier crash)
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (fd < 0)
    throw IoError("cannot write " + path + ": cannot create " + tmp + ": " + errno_text());
  std::size_t done = 0;
  while (done < size) {
    const ssize_t n = ::write(fd, data + done, size - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const std::string why = n < 0 ? errno_text() : "no progress";
      ::close(fd);
      ::unlink(tmp.c_str());
      throw IoError(
          cat("cannot write ", path, ": write failed after ", done, " of ", size, " bytes: ", why));
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) {
    const std::string why = errno_text();
    ::close(fd);
    ::unlink(tmp.c_str());
    throw IoError("cannot write " + path + ": fsync failed: " + why);
  }
  if (::close(fd) != 0) {
    const std::string why = errno_text();
    ::unlink(tmp.c_str());
    throw IoError("cannot write " + path + ": close failed: " + why);
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = errno_text();
    ::unlink(tmp.c_str());
    throw IoError("cannot write " + path + ": rename failed: " + why);
  }
  // The rename is durable once the folder's entry is on disk.
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

inline void write_file_atomic(const std::string& path, const std::string& text) {
  write_file_atomic(path, reinterpret_cast<const unsigned char*>(text.data()), text.size());
}

}  // namespace nmd
