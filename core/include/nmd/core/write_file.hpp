// The one way every layer writes a file: atomically (an exclusive temporary in
// the same folder, never through a symlink, every write and the close checked,
// fsync, rename, fsync of the folder); it never replaces anything but a regular
// file and leaves the old file intact when it fails. SIGINT and SIGTERM are
// held off (this thread) while the temporary exists, so a program that ends on
// them (tools/src/interrupt.hpp) leaves neither a temporary nor a torn file.
// Throws IoError (the training side; the inference library writes no files).
// POSIX, header-only.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "nmd/core/error.hpp"

namespace nmd {

namespace file_detail {
inline std::string write_errno_text() {
  return std::strerror(errno);
}

// Holds SIGINT and SIGTERM pending in this thread for its lifetime; they are
// delivered when it ends (after the rename, or after the temporary is gone).
class HoldInterrupts {
 public:
  HoldInterrupts() {
    sigset_t hold;
    sigemptyset(&hold);
    sigaddset(&hold, SIGINT);
    sigaddset(&hold, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &hold, &saved_);
  }
  ~HoldInterrupts() { pthread_sigmask(SIG_SETMASK, &saved_, nullptr); }
  HoldInterrupts(const HoldInterrupts&) = delete;
  HoldInterrupts& operator=(const HoldInterrupts&) = delete;

 private:
  sigset_t saved_{};
};
// The folder of `path` ("." or "/" where it has none), once path is not
// something a write must never replace (a folder, a device, a FIFO, a
// symlink): that throws IoError.
inline std::string folder_to_write(const std::string& path) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode))
    throw IoError("cannot write " + path + ": it exists and is not a regular file");
  const std::size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
}

}  // namespace file_detail

// Writes bytes to path atomically. Throws IoError naming the path; on failure
// the previous file at path is intact and the temporary removed.
inline void write_file_atomic(const std::string& path, const unsigned char* data,
                              std::size_t size) {
  const auto errno_text = file_detail::write_errno_text;
  const std::string dir = file_detail::folder_to_write(path);
  // Same folder, so the rename is atomic (one file system); created exclusively
  // and never through a symlink, so a planted name cannot redirect the write.
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  const file_detail::HoldInterrupts hold;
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

// Whether two paths name one file: the same file when both exist (any
// spelling, hard links, symlinks), else the same text once normalised. An
// output that is one of a command's inputs is refused with it.
inline bool same_file(const std::string& a, const std::string& b) {
  struct stat sa {};
  struct stat sb {};
  if (::stat(a.c_str(), &sa) == 0 && ::stat(b.c_str(), &sb) == 0)
    return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
  return std::filesystem::path(a).lexically_normal() == std::filesystem::path(b).lexically_normal();
}

// Throws IoError now if write_file_atomic(path, ...) could not succeed later
// for a reason other than running out of space: path exists and is not a
// regular file, its folder is missing or not a folder, or a file cannot be
// created in it (tried with an exclusive temporary that is removed at once, so
// it holds for root too, who ignores permission bits). For a long job that
// writes at the end.
inline void check_can_write(const std::string& path) {
  const auto errno_text = file_detail::write_errno_text;
  if (path.empty() || path.back() == '/')
    throw IoError("cannot write '" + path + "': not a file name");
  struct stat st {};
  const std::string dir = file_detail::folder_to_write(path);
  if (::stat(dir.c_str(), &st) != 0)
    throw IoError("cannot write " + path + ": folder " + dir + ": " + errno_text());
  if (!S_ISDIR(st.st_mode)) throw IoError("cannot write " + path + ": " + dir + " is not a folder");
  const std::string probe = path + ".tmp." + std::to_string(::getpid());
  const file_detail::HoldInterrupts hold;
  ::unlink(probe.c_str());  // a stale temporary of ours
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (fd < 0)
    throw IoError("cannot write " + path + ": cannot create a file in " + dir + ": " +
                  errno_text());
  ::close(fd);
  ::unlink(probe.c_str());
}

inline void write_file_atomic(const std::string& path, const std::string& text) {
  write_file_atomic(path, reinterpret_cast<const unsigned char*>(text.data()), text.size());
}

}  // namespace nmd
