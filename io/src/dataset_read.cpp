// Reading a data set's takes: labels, skeleton checks, resampling, mirroring
// and features, on the OpenMP threads (dataset.hpp).
// Dimensions: D features, N frames of all takes.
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

std::string channels_text(const Joint& j) {
  std::string s;
  for (Channel c : j.channels) s += (s.empty() ? "" : " ") + std::string(channel_name(c));
  return s;
}

// How two hierarchies differ, naming the first differing joints (empty when
// the names, parents and channels agree).
std::string hierarchy_difference(const Skeleton& a, const Skeleton& b) {
  std::string out;
  const int n = std::min(a.num_joints(), b.num_joints());
  int shown = 0;
  for (int j = 0; j < n && shown < 3; ++j) {
    const Joint &x = a.joint(j), &y = b.joint(j);
    std::string d;
    if (x.name != y.name)
      d = cat("joint ", j, " is '", y.name, "' here, '", x.name, "' there");
    else if (x.parent != y.parent)
      d = cat("joint '", x.name, "' hangs from '", y.parent >= 0 ? b.joint(y.parent).name : "-",
              "' here, '", x.parent >= 0 ? a.joint(x.parent).name : "-", "' there");
    else if (x.channels != y.channels)
      d = cat("joint '", x.name, "' has channels ", channels_text(y), " here, ", channels_text(x),
              " there");
    if (!d.empty()) out += (out.empty() ? "" : "; ") + d, ++shown;
  }
  if (shown == 0 && a.num_joints() != b.num_joints()) {
    const Skeleton& longer = a.num_joints() > b.num_joints() ? a : b;
    out = cat(b.num_joints(), " joints here, ", a.num_joints(), " there (first extra joint '",
              longer.joint(n).name, "')");
  }
  return out;
}

// The labels of `files` from a labels file: every file needs a row and every
// row a file (the messages name the file or the row).
std::vector<TakeLabel> labels_from_table(const std::vector<std::string>& files,
                                         const LabelTable& table, const std::string& dir) {
  std::map<std::string, const LabelRow*> by_stem;
  for (const LabelRow& r : table.rows) by_stem[r.stem] = &r;
  std::vector<TakeLabel> out;
  std::set<std::string> present;
  for (const std::string& f : files) {
    const std::string stem = stem_of(f);
    present.insert(stem);
    const auto it = by_stem.find(stem);
    if (it == by_stem.end())
      throw IoError(cat(table.path, ": no row for the file ", f,
                        " (every .bvh file of the folder needs one)"));
    out.push_back({it->second->style, it->second->content, stem});
  }
  for (const LabelRow& r : table.rows)
    if (!present.count(r.stem))
      throw IoError(cat(table.path, ":", r.line, ": the file '", r.file, "' is not in ", dir));
  return out;
}

// Runs body(i) for i in [0, n) on the OpenMP threads; each i writes only its
// own slot, so the output order is the input order. The first error (by
// index) is rethrown after the loop: exceptions cannot leave a parallel region.
template <typename Body>
void parallel_for(std::size_t n, int threads, Body body) {
  std::vector<std::string> errors(n);
  const long long count = static_cast<long long>(n);
#ifdef _OPENMP
  const int nt = threads > 0 ? threads : omp_get_max_threads();
#pragma omp parallel for schedule(dynamic, 1) num_threads(nt)
#else
  (void)threads;
#endif
  for (long long i = 0; i < count; ++i) {
    try {
      body(static_cast<std::size_t>(i));
    } catch (const std::exception& e) {
      errors[static_cast<std::size_t>(i)] = e.what();
      if (errors[static_cast<std::size_t>(i)].empty())
        errors[static_cast<std::size_t>(i)] = "unknown error";
    }
  }
  for (const std::string& e : errors)
    if (!e.empty()) throw IoError(e);
}

}  // namespace

// ---- building the features -------------------------------------------------------------

Dataset::Raw Dataset::read_sources(const std::vector<std::string>& files, const DataSetName& set,
                                   const DatasetOptions& options) {
  Raw raw;
  std::vector<std::string> kept;
  std::vector<TakeLabel> labels;
  if (set.pattern == LabelPattern::File) {
    if (options.labels.rows.empty())
      throw ValueError("data set: labels from a file, but the labels file has no rows");
    const std::string dir =
        files.empty() ? std::string() : std::filesystem::path(files.front()).parent_path().string();
    labels = labels_from_table(files, options.labels, dir);
    kept = files;
  } else {
    for (const std::string& f : files) {
      std::string why;
      const std::optional<TakeLabel> label =
          parse_take_name(stem_of(f), set.pattern, options.merge_walk_run, &why);
      if (!label) {
        raw.skipped.push_back({f, why});
        continue;
      }
      kept.push_back(f);
      labels.push_back(*label);
    }
  }

  std::vector<Motion> motions(kept.size());
  std::vector<SourceInfo> info(kept.size());
  parallel_for(kept.size(), options.threads, [&](std::size_t i) {
    Motion m = read_bvh(kept[i]);
    info[i] = {kept[i], m.fps(), m.num_frames()};
    if (std::abs(m.fps() - options.fps) > 1e-6 * options.fps) m = resample(m, options.fps);
    motions[i] = std::move(m);
  });

  std::vector<Motion> used;
  std::vector<TakeLabel> used_labels;
  for (std::size_t i = 0; i < kept.size(); ++i) {
    if (motions[i].num_frames() < options.windows.length) {
      raw.skipped.push_back(
          {kept[i], cat(motions[i].num_frames(), " frames at ", options.fps,
                        " fps, fewer than a window of ", options.windows.length)});
      continue;
    }
    // One hierarchy for the whole set; offsets may differ (one per actor).
    if (!used.empty()) {
      const std::string diff = hierarchy_difference(used.front().skeleton, motions[i].skeleton);
      if (!diff.empty())
        throw IoError(kept[i] +
                      ": skeleton (joint names, parents or channels) differs from the one of " +
                      raw.sources.front().file + ": " + diff + " (a data set is one skeleton)");
    }
    raw.sources.push_back(info[i]);
    used.push_back(std::move(motions[i]));
    used_labels.push_back(labels[i]);
  }
  motions.clear();
  if (used.empty())
    throw IoError("data set " + set.key + ": no usable takes (see the skipped files)");

  const std::size_t n = used.size();
  std::vector<Motion> mirrored;
  if (options.mirror) {
    // One mirror map per distinct skeleton (per actor: the offsets constrain
    // the local mirrors), each chosen from up to 16 of that skeleton's takes.
    std::vector<std::size_t> group(n);
    std::vector<std::vector<const Motion*>> reference;
    std::vector<const Skeleton*> skeletons;
    for (std::size_t i = 0; i < n; ++i) {
      std::size_t g = 0;
      while (g < skeletons.size() && *skeletons[g] != used[i].skeleton) ++g;
      if (g == skeletons.size()) skeletons.push_back(&used[i].skeleton), reference.emplace_back();
      if (reference[g].size() < 16) reference[g].push_back(&used[i]);
      group[i] = g;
    }
    std::vector<MirrorMap> maps;
    for (std::size_t g = 0; g < skeletons.size(); ++g)
      maps.push_back(make_mirror_map(*skeletons[g], reference[g]));
    mirrored.resize(n);
    parallel_for(n, options.threads,
                 [&](std::size_t i) { mirrored[i] = mirror(used[i], maps[group[i]]); });
  }

  std::vector<const Motion*> all;
  for (const Motion& m : used) all.push_back(&m);
  for (const Motion& m : mirrored) all.push_back(&m);
  raw.layout = make_feature_layout(all, options.static_tolerance);

  for (std::size_t i = 0; i < all.size(); ++i) {
    const bool mir = i >= n;
    const std::size_t s = mir ? i - n : i;
    Raw::Item item;
    item.name = stem_of(raw.sources[s].file);
    item.source = static_cast<int>(s);
    item.mirrored = mir;
    item.style = used_labels[s].style;
    item.content = mir ? mirror_label(used_labels[s].content) : used_labels[s].content;
    item.frames = all[i]->num_frames();
    raw.items.push_back(item);
  }
  std::vector<Index> first(all.size() + 1, 0);
  for (std::size_t i = 0; i < all.size(); ++i) first[i + 1] = first[i] + all[i]->num_frames();
  // The grounded channels need the facing frame of the heading-free root
  // (the one Dataset::canonicalize sets again) and the joint map's feet.
  FeatureLayout grounded = raw.layout;
  if (options.grounded) {
    if (!options.canonical)
      throw ValueError("data set: the grounded channels need the canonical features");
    grounded.joint_map = options.joint_map;
    for (std::size_t k = 0; k < grounded.rotating.size(); ++k)
      if (grounded.rotating[k] == grounded.root) grounded.heading_joint = static_cast<int>(k);
    if (grounded.heading_joint < 0)
      throw ValueError("data set: the grounded channels need a root joint that moves and rotates");
    grounded.side_axis = root_side_axis(grounded);
    grounded.root_channels = raw.layout.root_channels = true;
    grounded.contact_joints = raw.layout.contact_joints =
        contact_joints(raw.layout.skeleton, options.joint_map);
  }
  const Index Q = raw.layout.rotation_dim();
  raw.frames.resize(raw.layout.dim(), first.back());
  parallel_for(all.size(), options.threads, [&](std::size_t i) {
    const MatrixD f = motion_to_features(*all[i], raw.layout);  // 4 J x F
    raw.frames.block(0, first[i], Q, f.cols()) = f.cast<float>();
    if (options.grounded)
      raw.frames.block(Q, first[i], raw.layout.dim() - Q, f.cols()) =
          grounded_channels(*all[i], grounded).cast<float>();
  });
  return raw;
}

}  // namespace nmd::io
