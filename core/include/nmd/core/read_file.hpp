// The guarded path by which every layer reads a file: regular files only (a
// directory, FIFO or device is refused: it would hang or never end), up to a
// size limit the caller gives for its kind of file, never an exception (the
// inference library includes it under -fno-exceptions). The way files are
// written is write_file.hpp. POSIX; header-only, so core stays header-only.
#pragma once

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "nmd/core/status.hpp"

namespace nmd {

namespace file_detail {
inline std::string errno_text() {
  return std::strerror(errno);
}
}  // namespace file_detail

// bytes = the whole of the regular file at path, of at most max_bytes bytes.
// Directories, FIFOs and devices are refused (they would hang, or never end).
inline Status read_file_bytes(const std::string& path, std::vector<unsigned char>& bytes,
                              std::uint64_t max_bytes) noexcept {
  bytes.clear();
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0)
    return Status::failure(Code::kIoError, "cannot open for reading: " + file_detail::errno_text());
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return Status::failure(Code::kIoError, S_ISDIR(st.st_mode) ? "is a directory, not a file"
                                                               : "is not a regular file");
  }
  const auto size = static_cast<std::uint64_t>(st.st_size);
  if (size > max_bytes) {
    ::close(fd);
    return Status::failure(
        Code::kIoError,
        "is " + std::to_string(size) + " bytes, over the limit of " + std::to_string(max_bytes));
  }
  bytes.resize(static_cast<std::size_t>(size));  // bounded by max_bytes
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::read(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const std::string why = file_detail::errno_text();
      ::close(fd);
      bytes.clear();
      return Status::failure(Code::kIoError, "read error: " + why);
    }
    if (n == 0) break;  // the file shrank meanwhile: keep what is there
    done += static_cast<std::size_t>(n);
  }
  bytes.resize(done);
  ::close(fd);
  return Status::success();
}

}  // namespace nmd
