// Data location resolution (see data_path.hpp).
#include "nmd/io/data_path.hpp"

#include <algorithm>
#include <cstdlib>
#include <filesystem>

#include "nmd/core/error.hpp"

#ifndef NMD_SOURCE_DIR
#error "NMD_SOURCE_DIR must name the source checkout (set by io/CMakeLists.txt)"
#endif

namespace fs = std::filesystem;

namespace nmd::io {

const std::vector<DataSetName>& known_data_sets() {
  static const std::vector<DataSetName> sets = {
      {"bandai2", "bandai-namco-2", LabelPattern::BandaiNamco},
      {"bandai1", "bandai-namco-1", LabelPattern::BandaiNamco},
      {"xia", "xia-test", LabelPattern::Xia},
  };
  return sets;
}

DataSetName labels_data_set() {
  return {"labels", "", LabelPattern::File};
}

const DataSetName& data_set_by_key(const std::string& key) {
  std::string names;
  for (const DataSetName& s : known_data_sets()) {
    if (s.key == key) return s;
    names += (names.empty() ? "" : ", ") + s.key;
  }
  throw UsageError("unknown data set '" + key + "' (known: " + names + ")");
}

std::string resolve_data_dir(const std::string& option) {
  if (!option.empty()) return option;
  const char* env = std::getenv("NMD_DATA");
  if (env && *env) return env;
  return (fs::path(NMD_SOURCE_DIR) / ".." / "shared" / "data").lexically_normal().string();
}

std::string repo_data_dir() {
  return (fs::path(NMD_SOURCE_DIR) / "data").lexically_normal().string();
}

std::vector<std::string> list_bvh_files(const std::string& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    if (it->path().extension() == ".bvh" && it->is_regular_file(ec))
      out.push_back(it->path().string());
  if (ec) throw IoError("cannot list " + dir + ": " + ec.message());
  std::sort(out.begin(), out.end());
  return out;
}

namespace {

bool has_bvh(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return false;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    if (it->path().extension() == ".bvh") return true;
  return false;
}

}  // namespace

std::string find_set_dir(const std::string& dir, const DataSetName& set) {
  const fs::path d(dir);
  std::error_code ec;
  // A folder that does not exist is a mistake in --data or $NMD_DATA, not a
  // reason to fall back silently to the checkout's data/.
  if (!fs::is_directory(d, ec)) throw IoError("data folder " + dir + " does not exist");
  const std::vector<fs::path> candidates = {d, d / set.folder / "data", d / set.folder,
                                            fs::path(repo_data_dir()) / set.folder / "data"};
  std::string looked;
  for (const fs::path& c : candidates) {
    if (has_bvh(c)) return c.lexically_normal().string();
    looked += (looked.empty() ? "" : ", ") + c.lexically_normal().string();
  }
  std::string hint;
  if (fs::exists(d / (set.folder + ".tar.xz"), ec))
    hint = "; " + (d / (set.folder + ".tar.xz")).string() +
           " is not extracted: run tools/extract-data.sh";
  throw IoError("data set " + set.key + ": no .bvh files in " + looked + hint);
}

}  // namespace nmd::io
