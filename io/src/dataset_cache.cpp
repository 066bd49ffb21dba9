// The data set's binary cache: the features of every take in one safetensors
// file, keyed by the files, their sizes and times, and the options (dataset.hpp).
#include "nmd/io/dataset.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include "nmd/core/error.hpp"
#include "nmd/core/random.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/mirror.hpp"
#include "nmd/io/resample.hpp"
#include "nmd/io/safetensors.hpp"

#include "dataset_internal.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace nmd::io {

using namespace dataset_detail;

namespace {

std::vector<std::int64_t> to_i64(const std::vector<int>& v) {
  return {v.begin(), v.end()};
}
std::vector<int> to_int(const std::vector<std::int64_t>& v) {
  std::vector<int> out;
  for (std::int64_t x : v) out.push_back(static_cast<int>(x));
  return out;
}

}  // namespace

// ---- the cache ------------------------------------------------------------------------

void Dataset::save_cache(const std::string& path, const std::string& key, const Raw& raw) {
  SafetensorsWriter w;
  // frames is D x N column-major; its transpose N x D written row-major has the
  // same bytes, so loading is one straight copy.
  w.add("frames", raw.frames.transpose());
  const FeatureLayout& l = raw.layout;
  w.add_i64("layout.rotating", to_i64(l.rotating), {l.rotating.size()});
  w.add_i64("layout.root", {l.root}, {1});
  w.add_i64("layout.constant_columns", to_i64(l.constant_columns), {l.constant_columns.size()});
  w.add_i64("layout.static_joints", to_i64(l.static_joints), {l.static_joints.size()});
  if (l.root_channels) w.add_i64("layout.root_channels", {1}, {1});
  if (!l.contact_joints.empty())
    w.add_i64("layout.contact_joints", to_i64(l.contact_joints), {l.contact_joints.size()});
  w.add_f64("layout.constant_values",
            Eigen::Map<const MatrixD>(l.constant_values.data(),
                                      static_cast<Index>(l.constant_values.size()), 1));
  // The skeleton as a BVH hierarchy with one frame of zeros.
  Motion m;
  m.skeleton = l.skeleton;
  m.values = FrameMatrix::Zero(1, l.skeleton.num_channels());
  w.set_metadata("skeleton_bvh", format_bvh(m));
  std::ostringstream items, sources, skipped;
  items.precision(17);
  sources.precision(17);
  for (const Raw::Item& it : raw.items)
    items << it.name << '\t' << it.source << '\t' << it.mirrored << '\t' << it.style << '\t'
          << it.content << '\t' << it.frames << '\n';
  for (const SourceInfo& s : raw.sources)
    sources << s.file << '\t' << s.fps << '\t' << s.frames << '\n';
  for (const SkippedFile& s : raw.skipped) skipped << s.file << '\t' << s.reason << '\n';
  w.set_metadata("items", items.str());
  w.set_metadata("sources", sources.str());
  w.set_metadata("skipped", skipped.str());
  w.set_metadata("key", key);
  std::filesystem::create_directories(std::filesystem::path(path).parent_path());
  w.write(path);
}

bool Dataset::load_cache(const std::string& path, const std::string& key, Raw& raw) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return false;
  try {
    const Checkpoint c = Checkpoint::load(path);
    if (!c.has_metadata("key") || c.metadata("key") != key) return false;
    Raw r;
    r.layout.skeleton = parse_bvh(c.metadata("skeleton_bvh"), path).skeleton;
    r.layout.rotating = to_int(c.int64s("layout.rotating"));
    r.layout.root = static_cast<int>(c.int64s("layout.root", 1)[0]);
    r.layout.constant_columns = to_int(c.int64s("layout.constant_columns"));
    r.layout.static_joints = to_int(c.int64s("layout.static_joints"));
    r.layout.root_channels = c.has("layout.root_channels");
    if (c.has("layout.contact_joints"))
      r.layout.contact_joints = to_int(c.int64s("layout.contact_joints"));
    const Index nc = static_cast<Index>(r.layout.constant_columns.size());
    const MatrixD cv = c.matrix_f64("layout.constant_values", nc, 1);
    r.layout.constant_values.assign(cv.data(), cv.data() + nc);
    const TensorInfo& fi = c.info("frames");
    if (fi.shape.size() != 2 || static_cast<Index>(fi.shape[1]) != r.layout.dim()) return false;
    const Index n = static_cast<Index>(fi.shape[0]);
    r.frames.resize(r.layout.dim(), n);
    // N x D row-major in the file is D x N column-major in memory.
    c.read_flat("frames", r.frames.data(), static_cast<std::size_t>(r.frames.size()));
    for (const std::string& line : split_fields(c.metadata("items"), '\n')) {
      if (line.empty()) continue;
      const std::vector<std::string> f = split_fields(line, '\t');
      if (f.size() != 6) return false;
      r.items.push_back(
          {f[0], std::stoi(f[1]), f[2] == "1", f[3], f[4], static_cast<Index>(std::stoll(f[5]))});
    }
    for (const std::string& line : split_fields(c.metadata("sources"), '\n')) {
      if (line.empty()) continue;
      const std::vector<std::string> f = split_fields(line, '\t');
      if (f.size() != 3) return false;
      r.sources.push_back({f[0], std::stod(f[1]), static_cast<Index>(std::stoll(f[2]))});
    }
    for (const std::string& line : split_fields(c.metadata("skipped"), '\n')) {
      if (line.empty()) continue;
      const std::vector<std::string> f = split_fields(line, '\t');
      if (f.size() != 2) return false;
      r.skipped.push_back({f[0], f[1]});
    }
    Index total = 0;
    for (const Raw::Item& it : r.items) {
      if (it.source < 0 || it.source >= static_cast<int>(r.sources.size()) || it.frames < 0)
        return false;
      total += it.frames;
    }
    if (total != n) return false;
    raw = std::move(r);
    return true;
  } catch (const std::exception&) {
    return false;  // a damaged or foreign cache is rebuilt, not fatal (stoi errors included)
  }
}

}  // namespace nmd::io
