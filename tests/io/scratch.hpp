// Scratch folders for tests that write files: one root per test process below
// the temporary directory, removed when the process exits.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>

namespace nmd::test {

// A fresh, empty folder <tmp>/nmd_test_<pid>/<name>.
inline std::string scratch_dir(const std::string& name) {
  struct Root {
    std::filesystem::path path;
    ~Root() {
      std::error_code ec;
      std::filesystem::remove_all(path, ec);
    }
  };
  static const Root root{std::filesystem::temp_directory_path() /
                         ("nmd_test_" + std::to_string(::getpid()))};
  const std::filesystem::path p = root.path / name;
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p.string();
}

}  // namespace nmd::test
