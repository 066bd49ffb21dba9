// The data set builder (see dataset.hpp): labels, splits, windows, statistics,
// the parallel feature build and its cache.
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

#ifdef _OPENMP
#include <omp.h>
#endif

namespace nmd::io {

namespace {

// Bump when anything that changes the cached features changes (the feature
// code, resampling, mirroring, the cache layout): old caches then miss.
constexpr const char* kCacheVersion = "nmd-dataset-cache 1";

std::vector<std::string> split_fields(const std::string& s, char sep) {
  std::vector<std::string> out(1);
  for (char c : s) {
    if (c == sep)
      out.emplace_back();
    else
      out.back() += c;
  }
  return out;
}

bool all_digits(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

bool same_hierarchy(const Skeleton& a, const Skeleton& b) {
  if (a.num_joints() != b.num_joints()) return false;
  for (int j = 0; j < a.num_joints(); ++j)
    if (a.joint(j).name != b.joint(j).name || a.joint(j).parent != b.joint(j).parent ||
        a.joint(j).channels != b.joint(j).channels)
      return false;
  return true;
}

std::string stem_of(const std::string& path) {
  return std::filesystem::path(path).stem().string();
}

}  // namespace

// ---- labels ------------------------------------------------------------------------

std::string xia_content(int index, bool merge_walk_run) {
  if (index >= 1 && index <= 12) return "walk";
  if (index >= 13 && index <= 15) return merge_walk_run ? "walk" : "run";
  if (index >= 16 && index <= 17) return "jump";
  if (index >= 18 && index <= 21) return "punch";
  if (index >= 22 && index <= 23) return "kick";
  if (index >= 24 && index <= 28) return "transition";
  return "";
}

std::optional<TakeLabel> parse_take_name(const std::string& stem, LabelPattern pattern,
                                         bool merge_walk_run, std::string* why) {
  const std::vector<std::string> f = split_fields(stem, '_');
  auto fail = [&](const std::string& reason) -> std::optional<TakeLabel> {
    if (why) *why = reason;
    return std::nullopt;
  };
  if (pattern == LabelPattern::BandaiNamco) {
    if (f.size() != 4) return fail("name does not match dataset-N_{content}_{style}_{take}");
    if (f[0].rfind("dataset-", 0) != 0 || !all_digits(f[0].substr(8)))
      return fail("name does not start with dataset-N_");
    if (f[1].empty() || f[2].empty()) return fail("empty content or style in the name");
    if (!all_digits(f[3])) return fail("take '" + f[3] + "' is not a number");
    return TakeLabel{f[2], f[1], f[3]};
  }
  if (f.size() != 3) return fail("name does not match {style}_{contentIndex}_{take}");
  if (f[0].empty()) return fail("empty style in the name");
  if (!all_digits(f[1]) || !all_digits(f[2])) return fail("content index or take is not a number");
  const int index = f[1].size() > 3 ? 0 : std::stoi(f[1]);
  const std::string content = xia_content(index, merge_walk_run);
  if (content.empty()) return fail("content index " + f[1] + " is outside 1-28");
  if (content == "transition")
    return fail("content " + f[1] + " is a transition (dropped, as in the paper)");
  return TakeLabel{f[0], content, f[2]};
}

// ---- splits and windows --------------------------------------------------------------

const char* split_name(Split s) {
  switch (s) {
    case Split::Train:
      return "train";
    case Split::Validation:
      return "validation";
    case Split::Test:
      return "test";
  }
  return "?";
}

std::vector<Split> split_takes(const std::vector<int>& style, const std::vector<int>& content,
                               const SplitOptions& options) {
  if (style.size() != content.size())
    throw ShapeError(
        cat("split_takes: ", style.size(), " styles vs ", content.size(), " contents"));
  const double v = options.validation, t = options.test;
  if (!(v >= 0 && v < 1 && t >= 0 && t < 1 && v + t < 1))
    throw ValueError(cat("split fractions validation ", v, " and test ", t,
                         " must be in [0, 1) and sum below 1"));
  std::map<std::pair<int, int>, std::vector<std::size_t>> cells;  // ordered: deterministic
  for (std::size_t i = 0; i < style.size(); ++i) cells[{style[i], content[i]}].push_back(i);
  std::vector<Split> out(style.size(), Split::Train);
  for (auto& [cell, takes] : cells) {
    // One generator per cell, seeded by the cell, so a cell's split does not
    // depend on which other cells exist.
    Rng rng(options.seed * 0x9E3779B97F4A7C15ULL +
            static_cast<std::uint64_t>(cell.first) * 1000003ULL +
            static_cast<std::uint64_t>(cell.second));
    rng.shuffle(takes);
    const std::size_t n = takes.size();
    std::size_t n_test = static_cast<std::size_t>(std::llround(static_cast<double>(n) * t));
    std::size_t n_val = static_cast<std::size_t>(std::llround(static_cast<double>(n) * v));
    while (n_test + n_val > n - 1) {  // keep one training take per cell
      if (n_val > 0 && n_val >= n_test)
        --n_val;
      else
        --n_test;
    }
    for (std::size_t k = 0; k < n; ++k)
      out[takes[k]] =
          k < n_test ? Split::Test : (k < n_test + n_val ? Split::Validation : Split::Train);
  }
  return out;
}

std::vector<Index> window_starts(Index frames, int length, int step) {
  if (length <= 0 || step <= 0)
    throw ValueError(cat("window length ", length, " and step ", step, " must be positive"));
  std::vector<Index> out;
  for (Index s = 0; s + length <= frames; s += step) out.push_back(s);
  return out;
}

std::vector<int> content_steps(const std::vector<Index>& frames, const std::vector<int>& content,
                               int num_contents, const WindowOptions& options) {
  if (frames.size() != content.size())
    throw ShapeError(
        cat("content_steps: ", frames.size(), " takes vs ", content.size(), " contents"));
  std::vector<double> count(static_cast<std::size_t>(num_contents), 0.0);
  std::vector<bool> present(count.size(), false);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (content[i] < 0 || content[i] >= num_contents)
      throw ValueError(
          cat("content_steps: content id ", content[i], " outside [0, ", num_contents, ")"));
    const auto c = static_cast<std::size_t>(content[i]);
    present[c] = true;
    count[c] += static_cast<double>(window_starts(frames[i], options.length, options.step).size());
  }
  double total = 0;
  int n_present = 0;
  for (std::size_t c = 0; c < count.size(); ++c)
    if (present[c]) total += count[c], ++n_present;
  const double average = n_present ? total / n_present : 0.0;
  std::vector<int> steps(count.size(), options.step);
  for (std::size_t c = 0; c < count.size(); ++c)
    if (present[c] && count[c] < average) steps[c] = options.rebalanced_step;
  return steps;
}

// ---- building the features -------------------------------------------------------------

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

namespace {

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

Dataset::Raw Dataset::read_sources(const std::vector<std::string>& files, const DataSetName& set,
                                   const DatasetOptions& options) {
  Raw raw;
  std::vector<std::string> kept;
  std::vector<TakeLabel> labels;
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
    if (!used.empty() && !same_hierarchy(motions[i].skeleton, used.front().skeleton))
      throw IoError(kept[i] +
                    ": skeleton (joint names, parents or channels) differs from the one of " +
                    raw.sources.front().file);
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
  raw.frames.resize(raw.layout.dim(), first.back());
  parallel_for(all.size(), options.threads, [&](std::size_t i) {
    const MatrixD f = motion_to_features(*all[i], raw.layout);  // D x F
    raw.frames.middleCols(first[i], f.cols()) = f.cast<float>();
  });
  return raw;
}

// ---- the cache ------------------------------------------------------------------------

namespace {

// FNV-1a, 64 bits: a stable hash of the cache key text (std::hash is not
// specified to be stable across builds).
std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : s) h = (h ^ c) * 0x100000001b3ULL;
  return h;
}

// Everything the cached features depend on: code version, the files (names,
// sizes, modification times) and the options that shape the features.
std::string cache_key_text(const std::vector<std::string>& files, const DataSetName& set,
                           const DatasetOptions& o) {
  std::ostringstream k;
  k.precision(17);
  k << kCacheVersion << "\nset " << set.key << " " << static_cast<int>(set.pattern) << "\nfps "
    << o.fps << " mirror " << o.mirror << " merge " << o.merge_walk_run << " static "
    << o.static_tolerance << " T " << o.windows.length << "\n";
  for (const std::string& f : files) {
    struct stat st {};
    if (::stat(f.c_str(), &st) != 0) throw IoError("cannot stat " + f);
    k << f << " " << st.st_size << " " << st.st_mtim.tv_sec << "." << st.st_mtim.tv_nsec << "\n";
  }
  return k.str();
}

std::vector<std::int64_t> to_i64(const std::vector<int>& v) {
  return {v.begin(), v.end()};
}
std::vector<int> to_int(const std::vector<std::int64_t>& v) {
  std::vector<int> out;
  for (std::int64_t x : v) out.push_back(static_cast<int>(x));
  return out;
}

bool has_separator(const std::string& s) {
  return s.find_first_of("\t\n") != std::string::npos;
}

}  // namespace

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
  const std::vector<Split> splits = split_takes(src_style, src_content, options_.splits);
  for (DatasetTake& t : takes_) t.split = splits[static_cast<std::size_t>(t.source)];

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
  const Eigen::VectorXd mean = sum / count;
  for (const DatasetTake& t : takes_) {
    if (t.split != Split::Train) continue;
    sq += (frames_.middleCols(t.first_frame, t.frames).cast<double>().colwise() - mean)
              .rowwise()
              .squaredNorm();
  }
  const Eigen::VectorXd sd = (sq / count).cwiseSqrt().cwiseMax(options_.std_floor);
  mean_ = mean.cast<Scalar>();
  std_ = sd.cast<Scalar>();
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
