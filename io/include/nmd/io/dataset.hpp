// The training data set (spec "Clips and augmentation"): BVH takes labelled by
// file name, resampled to 30 fps, mirrored as augmentation, turned into
// quaternion features over the joints that move, split by take, cut into
// windows of T frames, with per-channel statistics of the training split.
// Building set 2 reads ~2,500 files; the per-take features are cached in a
// binary file keyed by the inputs, so a second build only loads it.
// Dimensions: D features (4 per rotating joint), T window length, B batch,
// N frames of all takes together.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "nmd/core/types.hpp"
#include "nmd/io/data_path.hpp"
#include "nmd/io/features.hpp"
#include "nmd/io/joint_map.hpp"

namespace nmd::io {

// ---- labels from file names --------------------------------------------------

struct TakeLabel {
  std::string style;
  std::string content;
  std::string take;  // the take number as written
};

// The content of a Xia content index (1-based, README's map): 1-12 walk,
// 13-15 run, 16-17 jump, 18-21 punch, 22-23 kick, 24-28 transition; with
// merge_walk_run (the paper's choice) run is reported as walk. Empty for an
// index out of range.
std::string xia_content(int index, bool merge_walk_run);

// Parses a file stem (name without .bvh). On failure returns nullopt and puts
// the reason in *why.
//   BandaiNamco: dataset-N_{content}_{style}_{take}  ('-' inside fields)
//   Xia:         {style}_{CC}_{take}
std::optional<TakeLabel> parse_take_name(const std::string& stem, LabelPattern pattern,
                                         bool merge_walk_run, std::string* why);

// ---- splits and windows (pure logic, no motion data) ---------------------------

enum class Split : std::uint8_t { Train = 0, Validation = 1, Test = 2 };
const char* split_name(Split s);

// ---- labels from a file (`--labels labels.csv`) --------------------------------

// One row of a labels file: columns file, content, style and, optionally,
// split (train, validation or test).
struct LabelRow {
  int line = 0;      // in the labels file
  std::string file;  // as written: a name relative to the data folder, ".bvh" optional
  std::string stem;  // the file name without folder and .bvh: the take's name
  std::string content, style;
  int split = -1;  // a Split, or -1 when the file has no split column
};

struct LabelTable {
  std::string path;  // the labels file, for messages
  std::vector<LabelRow> rows;
  bool has_split = false;
};

// Reads a labels file (io/csv.hpp). Throws IoError "file:line: why" for a
// missing header column, a short row, an empty cell, an unknown split, a
// file given twice, or a file without rows.
LabelTable read_label_table(const std::string& path);

struct SplitOptions {
  double validation = 0.1;  // fractions of the takes of every (style, content) cell
  double test = 0.1;
  std::uint64_t seed = 0;
};

// One split per take. Takes are grouped by cell (their style and content ids),
// shuffled within the cell with the seed, and the first round(n * test) go to
// test, the next round(n * validation) to validation, the rest to training;
// a cell keeps at least one training take. Deterministic for a seed and
// independent of the order of cells. Throws ValueError for fractions outside
// [0, 1) or summing to 1 or more.
std::vector<Split> split_takes(const std::vector<int>& style, const std::vector<int>& content,
                               const SplitOptions& options);

struct WindowOptions {
  int length = 32;          // T
  int step = 8;             // T/4: a new clip every 8 frames
  int rebalanced_step = 4;  // T/8 for contents with fewer clips than average
};

// Window starts 0, step, 2 step, ... with start + length <= frames.
std::vector<Index> window_starts(Index frames, int length, int step);

// The window step of every content: count the windows of each content at
// options.step over the given takes (frames and content id per take); contents
// with fewer than the average count over the contents present get
// options.rebalanced_step. Contents with no takes keep options.step.
std::vector<int> content_steps(const std::vector<Index>& frames, const std::vector<int>& content,
                               int num_contents, const WindowOptions& options);

// ---- the data set --------------------------------------------------------------

struct DatasetOptions {
  WindowOptions windows;
  SplitOptions splits;
  double fps = 30.0;               // every take is resampled to this rate
  bool mirror = true;              // add a mirrored copy of every take
  bool merge_walk_run = true;      // Xia: run counts as walk (the paper)
  double static_tolerance = 1e-4;  // a channel moving less is constant
  double std_floor = 1e-4;         // lower bound of a channel's std
  // Canonical features (feature_convention.hpp): heading-free root and one
  // quaternion sign per joint, the references from the training split. Off:
  // the legacy features the shipped classifiers read.
  bool canonical = false;
  // The grounded channels (features.hpp, grounded_channels; docs/grounding.md):
  // root channels in the facing frame and a 0/1 contact channel per foot
  // joint after the quaternions. Needs canonical. The contact channels are
  // not z-scored (mean 0, std 1: the model reads and writes 0/1).
  bool grounded = false;
  // Labels from a file instead of the file names (empty rows: by name).
  LabelTable labels;
  // The joint map of the set's skeleton (joint_map.hpp; empty: by name).
  JointMapRows joint_map;
  bool use_cache = true;
  std::string cache_dir;  // empty: repo_data_dir()/cache
  int threads = 0;        // 0: OpenMP's default
};

struct DatasetTake {
  std::string name;  // file stem
  int source = 0;    // index of the source file: the take id, shared by its mirror
  bool mirrored = false;
  int style = 0;  // vocabulary ids (mirrored: of the mirrored labels)
  int content = 0;
  Split split = Split::Train;
  Index first_frame = 0;  // the take's frames are columns [first_frame, first_frame + frames)
  Index frames = 0;       // at DatasetOptions::fps
  int step = 8;           // window step of its content
};

struct WindowLabel {
  int style = 0;
  int content = 0;
  int take = 0;  // source file index (DatasetTake::source)
  bool mirrored = false;
};

struct DatasetWindow {
  int take = 0;     // index into Dataset::takes()
  Index start = 0;  // first frame within the take
};

struct SkippedFile {
  std::string file;
  std::string reason;
};

// What a source file was before resampling (for summaries).
struct SourceInfo {
  std::string file;
  double fps = 0;
  Index frames = 0;
};

class Dataset {
 public:
  // Builds (or loads from the cache) the set in `bvh_dir`, whose file names
  // follow set.pattern, or, when options.labels has rows, whose every .bvh
  // file has a row there (and every row a file; the rows' splits, when the
  // table has them, replace split_takes). Throws IoError naming the file for
  // unreadable BVH or a skeleton that differs from the first file's (with the
  // differing joints), and naming the row or file for a labels file that does
  // not match the folder; files whose names do not match, Xia transitions and
  // takes shorter than a window are skipped and listed in skipped().
  static Dataset build(const std::string& bvh_dir, const DataSetName& set,
                       const DatasetOptions& options = {});

  const FeatureLayout& layout() const { return layout_; }
  const Skeleton& skeleton() const { return layout_.skeleton; }
  Index dim() const { return frames_.rows(); }  // D
  int window_length() const { return options_.windows.length; }
  const DatasetOptions& options() const { return options_; }

  const std::vector<std::string>& styles() const { return styles_; }
  const std::vector<std::string>& contents() const { return contents_; }
  int style_id(const std::string& name) const;  // -1 when absent
  int content_id(const std::string& name) const;

  const std::vector<SourceInfo>& sources() const { return sources_; }  // one per source file used
  const std::vector<DatasetTake>& takes() const { return takes_; }     // sources, then mirrors
  const std::vector<DatasetWindow>& windows() const { return windows_; }
  WindowLabel label(Index window) const;
  // Indices of the windows of one split, in take order.
  std::vector<Index> window_ids(Split split) const;
  const std::vector<SkippedFile>& skipped() const { return skipped_; }

  // D x N features of all takes (not normalised).
  const MatrixT<float>& frames() const { return frames_; }
  // Per-channel training-split mean and std (floored), D each.
  const Vector& mean() const { return mean_; }
  const Vector& stddev() const { return std_; }

  // D x T features of one window, z-scored when `normalised`.
  Matrix window(Index id, bool normalised = true) const;
  // B windows as D x (T*B) with step t of window b in column t*B + b.
  Matrix batch(const std::vector<Index>& ids, bool normalised = true) const;

  bool loaded_from_cache() const { return from_cache_; }
  const std::string& cache_file() const { return cache_file_; }
  double build_seconds() const { return build_seconds_; }  // features (or cache load)

 private:
  struct Raw;  // per-take features before labels, splits and windows
  static Raw read_sources(const std::vector<std::string>& files, const DataSetName& set,
                          const DatasetOptions& options);
  static void save_cache(const std::string& path, const std::string& key, const Raw& raw);
  // False when the file is missing, unreadable or for another key.
  static bool load_cache(const std::string& path, const std::string& key, Raw& raw);
  void assemble(Raw&& raw);
  // options_.canonical: the conventions of feature_convention.hpp on frames_.
  void canonicalize();

  DatasetOptions options_;
  FeatureLayout layout_;
  std::vector<std::string> styles_, contents_;
  std::vector<SourceInfo> sources_;
  std::vector<DatasetTake> takes_;
  std::vector<DatasetWindow> windows_;
  std::vector<SkippedFile> skipped_;
  MatrixT<float> frames_;
  Vector mean_, std_;
  bool from_cache_ = false;
  std::string cache_file_;
  double build_seconds_ = 0;
};

}  // namespace nmd::io
