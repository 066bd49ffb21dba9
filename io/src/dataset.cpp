// Assembling a data set (see dataset.hpp): labels, splits, windows and
// statistics over the takes read by dataset_read.cpp, through the cache of
// dataset_cache.cpp; and the accessors.
// Dimensions: D features, T window length, B batch, N frames of all takes.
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

// The split of every source take from the labels file's split column.
std::vector<Split> splits_from_labels(const std::vector<DatasetTake>& takes,
                                      const LabelTable& labels) {
  std::map<std::string, int> by_stem;
  for (const LabelRow& r : labels.rows) by_stem[r.stem] = r.split;
  std::vector<Split> out;
  for (const DatasetTake& t : takes)
    if (!t.mirrored) {
      if (static_cast<std::size_t>(t.source) >= out.size())
        out.resize(static_cast<std::size_t>(t.source) + 1, Split::Train);
      out[static_cast<std::size_t>(t.source)] = static_cast<Split>(by_stem.at(t.name));
    }
  return out;
}

// A labels file's styles and contents must each have a training take, and,
// when the takes are split by fraction, enough takes to give every split
// asked for one of them: fewer cannot be split (the message says how to fix it).
void check_label_counts(const Dataset& d, const std::vector<Split>& splits) {
  const LabelTable& labels = d.options().labels;
  const double v = d.options().splits.validation, t = d.options().splits.test;
  const std::size_t need = 1 + (v > 0 ? 1 : 0) + (t > 0 ? 1 : 0);
  for (int kind = 0; kind < 2; ++kind) {
    const std::vector<std::string>& names = kind == 0 ? d.contents() : d.styles();
    std::vector<std::size_t> n(names.size(), 0), train(names.size(), 0);
    for (const DatasetTake& k : d.takes()) {
      if (k.mirrored) continue;
      const std::size_t id = static_cast<std::size_t>(kind == 0 ? k.content : k.style);
      ++n[id];
      train[id] += splits[static_cast<std::size_t>(k.source)] == Split::Train ? 1 : 0;
    }
    for (std::size_t i = 0; i < names.size(); ++i) {
      if (n[i] == 0) continue;  // a label of mirrored takes only (walk-turn-left -> -right)
      const char* what = kind == 0 ? "content" : "style";
      if (!labels.has_split && n[i] < need)
        throw ValueError(cat(labels.path, ": the ", what, " '", names[i], "' has ", n[i],
                             n[i] == 1 ? " take" : " takes", ", too few to split into train",
                             v > 0 ? ", validation" : "", t > 0 ? ", test" : "", " (at least ",
                             need, "; add a split column, or lower --validation and --test)"));
      if (train[i] == 0)
        throw ValueError(cat(labels.path, ": the ", what, " '", names[i], "' has ", n[i],
                             n[i] == 1 ? " take" : " takes",
                             " and none in the train split: too few to split"));
    }
  }
}

}  // namespace

// ---- assembling labels, splits, windows and statistics -----------------------------------

Dataset Dataset::build(const std::string& bvh_dir, const DataSetName& set,
                       const DatasetOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  Dataset d;
  d.options_ = options;
  const std::vector<std::string> files = list_bvh_files(bvh_dir);
  if (files.empty()) throw IoError("data set " + set.key + ": no .bvh files in " + bvh_dir);
  Raw raw;
  if (options.use_cache) {
    const std::string key_text = cache_key_text(files, set, options);
    char hex[17];
    std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(fnv1a(key_text)));
    const std::string dir =
        options.cache_dir.empty() ? repo_data_dir() + "/cache" : options.cache_dir;
    d.cache_file_ = dir + "/" + set.key + "-" + hex + ".safetensors";
    d.from_cache_ = load_cache(d.cache_file_, key_text, raw);
    if (!d.from_cache_) {
      raw = read_sources(files, set, options);
      bool cacheable = true;
      for (const Raw::Item& it : raw.items)
        cacheable = cacheable && !has_separator(it.name) && !has_separator(it.style) &&
                    !has_separator(it.content);
      for (const SourceInfo& s : raw.sources) cacheable = cacheable && !has_separator(s.file);
      for (const SkippedFile& s : raw.skipped) cacheable = cacheable && !has_separator(s.file);
      if (cacheable) save_cache(d.cache_file_, key_text, raw);
    }
  } else {
    raw = read_sources(files, set, options);
  }
  d.assemble(std::move(raw));
  d.build_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return d;
}

void Dataset::assemble(Raw&& raw) {
  layout_ = std::move(raw.layout);
  // The joint roles of a user's set (a labels file or a map file) are checked
  // on its skeleton now: a missing role is an error before training, not a
  // checkpoint without a foot lock. Kept as the map file's rows (empty: found
  // by name again on load).
  if (!options_.labels.rows.empty() || !options_.joint_map.empty())
    (void)joint_map_for(layout_.skeleton, options_.joint_map, "--joints");
  layout_.joint_map = options_.joint_map;
  sources_ = std::move(raw.sources);
  skipped_ = std::move(raw.skipped);
  frames_ = std::move(raw.frames);

  std::set<std::string> styles, contents;
  for (const Raw::Item& it : raw.items) styles.insert(it.style), contents.insert(it.content);
  styles_.assign(styles.begin(), styles.end());
  contents_.assign(contents.begin(), contents.end());

  takes_.clear();
  Index first = 0;
  for (const Raw::Item& it : raw.items) {
    DatasetTake t;
    t.name = it.name;
    t.source = it.source;
    t.mirrored = it.mirrored;
    t.style = style_id(it.style);
    t.content = content_id(it.content);
    t.first_frame = first;
    t.frames = it.frames;
    first += it.frames;
    takes_.push_back(t);
  }

  // Splits over the source takes; a mirror goes with its source.
  std::vector<int> src_style(sources_.size()), src_content(sources_.size());
  for (const DatasetTake& t : takes_)
    if (!t.mirrored)
      src_style[static_cast<std::size_t>(t.source)] = t.style,
      src_content[static_cast<std::size_t>(t.source)] = t.content;
  const std::vector<Split> splits = options_.labels.has_split
                                        ? splits_from_labels(takes_, options_.labels)
                                        : split_takes(src_style, src_content, options_.splits);
  for (DatasetTake& t : takes_) t.split = splits[static_cast<std::size_t>(t.source)];
  if (!options_.labels.rows.empty()) check_label_counts(*this, splits);

  std::vector<Index> frames;
  std::vector<int> content;
  for (const DatasetTake& t : takes_) frames.push_back(t.frames), content.push_back(t.content);
  const std::vector<int> steps =
      content_steps(frames, content, static_cast<int>(contents_.size()), options_.windows);
  windows_.clear();
  for (std::size_t i = 0; i < takes_.size(); ++i) {
    DatasetTake& t = takes_[i];
    t.step = steps[static_cast<std::size_t>(t.content)];
    for (Index s : window_starts(t.frames, options_.windows.length, t.step))
      windows_.push_back({static_cast<int>(i), s});
  }

  if (options_.canonical) canonicalize();

  // Mean and (population) std of every channel over the training frames, in
  // double: N is in the hundreds of thousands.
  const Index D = frames_.rows();
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(D), sq = Eigen::VectorXd::Zero(D);
  double count = 0;
  for (const DatasetTake& t : takes_) {
    if (t.split != Split::Train) continue;
    const auto block = frames_.middleCols(t.first_frame, t.frames).cast<double>();
    sum += block.rowwise().sum();
    count += static_cast<double>(t.frames);
  }
  if (count == 0) throw ValueError("data set: the training split is empty");
  Eigen::VectorXd mean = sum / count;
  for (const DatasetTake& t : takes_) {
    if (t.split != Split::Train) continue;
    sq += (frames_.middleCols(t.first_frame, t.frames).cast<double>().colwise() - mean)
              .rowwise()
              .squaredNorm();
  }
  Eigen::VectorXd sd = (sq / count).cwiseSqrt().cwiseMax(options_.std_floor);
  // The contact channels stay 0/1 (mean 0, std 1): a z-score would make the
  // decoder's target depend on how often a foot is planted in the set, and
  // the model's output is read back against the threshold 1/2.
  for (Index r = layout_.contact_row(); r < layout_.dim(); ++r) mean[r] = 0, sd[r] = 1;
  mean_ = mean.cast<Scalar>();
  std_ = sd.cast<Scalar>();
}

void Dataset::canonicalize() {
  // The heading-free root: the root's quaternion, with the side axis of the
  // skeleton at its rest values (the constant channels).
  for (std::size_t k = 0; k < layout_.rotating.size(); ++k)
    if (layout_.rotating[k] == layout_.root) layout_.heading_joint = static_cast<int>(k);
  if (layout_.heading_joint >= 0) layout_.side_axis = root_side_axis(layout_);
  FeatureLayout heading_only = layout_;
  heading_only.sign_reference.clear();
  // The quaternion rows only: the grounded channels after them are no rotations.
  const Index Q = layout_.rotation_dim();
  for (const DatasetTake& t : takes_)
    canonicalize_take(frames_.block(0, t.first_frame, Q, t.frames), heading_only);
  // The references from the training frames, then one sign per take and joint.
  MatrixT<float> train(Q, 0);
  Index n = 0;
  for (const DatasetTake& t : takes_) n += t.split == Split::Train ? t.frames : 0;
  train.resize(Q, n);
  n = 0;
  for (const DatasetTake& t : takes_) {
    if (t.split != Split::Train) continue;
    train.middleCols(n, t.frames) = frames_.block(0, t.first_frame, Q, t.frames);
    n += t.frames;
  }
  layout_.sign_reference = sign_references(train);
  FeatureLayout signs_only = layout_;
  signs_only.heading_joint = -1;
  for (const DatasetTake& t : takes_)
    canonicalize_take(frames_.block(0, t.first_frame, Q, t.frames), signs_only);
}

int Dataset::style_id(const std::string& name) const {
  auto it = std::lower_bound(styles_.begin(), styles_.end(), name);
  return it != styles_.end() && *it == name ? static_cast<int>(it - styles_.begin()) : -1;
}
int Dataset::content_id(const std::string& name) const {
  auto it = std::lower_bound(contents_.begin(), contents_.end(), name);
  return it != contents_.end() && *it == name ? static_cast<int>(it - contents_.begin()) : -1;
}

WindowLabel Dataset::label(Index window) const {
  if (window < 0 || window >= static_cast<Index>(windows_.size()))
    throw ValueError(cat("window ", window, " outside [0, ", windows_.size(), ")"));
  const DatasetTake& t =
      takes_[static_cast<std::size_t>(windows_[static_cast<std::size_t>(window)].take)];
  return {t.style, t.content, t.source, t.mirrored};
}

std::vector<Index> Dataset::window_ids(Split split) const {
  std::vector<Index> out;
  for (std::size_t i = 0; i < windows_.size(); ++i)
    if (takes_[static_cast<std::size_t>(windows_[i].take)].split == split)
      out.push_back(static_cast<Index>(i));
  return out;
}

Matrix Dataset::window(Index id, bool normalised) const {
  return batch({id}, normalised);
}

Matrix Dataset::batch(const std::vector<Index>& ids, bool normalised) const {
  const Index B = static_cast<Index>(ids.size()), T = options_.windows.length, D = dim();
  Matrix out(D, T * B);  // D x (T*B), step t of window b in column t*B + b
  for (Index b = 0; b < B; ++b) {
    const Index id = ids[static_cast<std::size_t>(b)];
    if (id < 0 || id >= static_cast<Index>(windows_.size()))
      throw ValueError(cat("batch: window ", id, " outside [0, ", windows_.size(), ")"));
    const DatasetWindow& w = windows_[static_cast<std::size_t>(id)];
    const Index first = takes_[static_cast<std::size_t>(w.take)].first_frame + w.start;
    for (Index t = 0; t < T; ++t) {
      if (normalised)
        out.col(t * B + b) =
            ((frames_.col(first + t).cast<Scalar>() - mean_).array() / std_.array()).matrix();
      else
        out.col(t * B + b) = frames_.col(first + t).cast<Scalar>();
    }
  }
  return out;
}

}  // namespace nmd::io
