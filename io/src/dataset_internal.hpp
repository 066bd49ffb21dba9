// What the data set builder's files share (dataset.hpp is the interface):
// the raw build result that the reader, the cache and the assembly pass along,
// and small helpers. Private to io/src.
// Dimensions: D features, N frames of all takes.
#pragma once

#include <sys/stat.h>

#include <cstdint>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "nmd/core/error.hpp"
#include "nmd/io/dataset.hpp"

namespace nmd::io::dataset_detail {

// Bump when anything that changes the cached features changes (the feature
// code, resampling, mirroring, the cache layout): old caches then miss.
inline constexpr const char* kCacheVersion = "nmd-dataset-cache 1";

inline std::vector<std::string> split_fields(const std::string& s, char sep) {
  std::vector<std::string> out(1);
  for (char c : s) {
    if (c == sep)
      out.emplace_back();
    else
      out.back() += c;
  }
  return out;
}

inline std::string stem_of(const std::string& path) {
  return std::filesystem::path(path).stem().string();
}

// FNV-1a, 64 bits: a stable hash of the cache key text (std::hash is not
// specified to be stable across builds).
inline std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : s) h = (h ^ c) * 0x100000001b3ULL;
  return h;
}

// Everything the cached features depend on: code version, the files (names,
// sizes, modification times) and the options that shape the features.
inline std::string cache_key_text(const std::vector<std::string>& files, const DataSetName& set,
                                  const DatasetOptions& o) {
  std::ostringstream k;
  k.precision(17);
  k << kCacheVersion << "\nset " << set.key << " " << static_cast<int>(set.pattern) << "\nfps "
    << o.fps << " mirror " << o.mirror << " merge " << o.merge_walk_run << " static "
    << o.static_tolerance << " T " << o.windows.length << "\n";
  if (o.grounded) k << "grounded 1\n";     // absent otherwise: the caches before it still hit
  for (const LabelRow& r : o.labels.rows)  // a labels file's rows decide the takes' labels
    k << "label " << r.stem << "\t" << r.content << "\t" << r.style << "\n";
  for (const std::string& f : files) {
    struct stat st {};
    if (::stat(f.c_str(), &st) != 0) throw IoError("cannot stat " + f);
    k << f << " " << st.st_size << " " << st.st_mtim.tv_sec << "." << st.st_mtim.tv_nsec << "\n";
  }
  return k.str();
}

inline bool has_separator(const std::string& s) {
  return s.find_first_of("\t\n") != std::string::npos;
}

}  // namespace nmd::io::dataset_detail

namespace nmd::io {

struct Dataset::Raw {
  struct Item {
    std::string name;
    int source = 0;
    bool mirrored = false;
    std::string style, content;
    Index frames = 0;
  };
  std::vector<SourceInfo> sources;
  std::vector<SkippedFile> skipped;
  FeatureLayout layout;
  std::vector<Item> items;  // sources in file order, then their mirrors
  MatrixT<float> frames;    // D x N, items' frames one after another
};

}  // namespace nmd::io
