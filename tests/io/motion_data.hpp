// Test helpers for the real motion data: where it is, and the Bandai-Namco
// archives extracted on demand (tools/extract-data.sh into the repo's data/).
#pragma once

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "nmd/core/error.hpp"

namespace nmd::test {

inline std::string data_dir() {
  const char* env = std::getenv("NMD_TEST_DATA");
  return env && *env ? env : NMD_DEFAULT_DATA_DIR;
}

inline std::string repo_dir() {
  return std::filesystem::path(NMD_FIXTURE_DIR).parent_path().parent_path().string();
}

// Sorted *.bvh files of a folder.
inline std::vector<std::string> bvh_files(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".bvh") out.push_back(e.path().string());
  std::sort(out.begin(), out.end());
  return out;
}

inline std::vector<std::string> xia_files() {
  return bvh_files(data_dir() + "/xia-test");
}

// The folder of set `set` (1 or 2) of Bandai-Namco BVH files, extracting the
// archives first when needed (idempotent, a few seconds once).
inline std::string bandai_dir(int set) {
  const std::string dir = repo_dir() + "/data/bandai-namco-" + std::to_string(set);
  if (!std::filesystem::exists(dir + "/.extracted")) {
    const std::string cmd =
        "NMD_DATA='" + data_dir() + "' '" + repo_dir() + "/tools/extract-data.sh' >/dev/null";
    if (std::system(cmd.c_str()) != 0)
      throw IoError("cannot extract the Bandai-Namco data: " + cmd);
  }
  return dir + "/data";
}

inline std::string bandai_file(int set, const std::string& stem) {
  return bandai_dir(set) + "/dataset-" + std::to_string(set) + "_" + stem + ".bvh";
}

}  // namespace nmd::test
