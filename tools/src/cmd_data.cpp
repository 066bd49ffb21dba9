// `nmd data`: summarises a motion data folder as the data set builder sees it:
// takes and frames, the skeleton, the style x content tables of takes and of
// clips after windowing, split sizes, what was skipped and why, and how long
// the build (or the cache load) took.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <cxxopts.hpp>
#include "cli.hpp"
#include "commands.hpp"
#include "nmd/core/error.hpp"
#include "nmd/io/data_path.hpp"
#include "nmd/io/dataset.hpp"

namespace nmd::tools {

namespace {

struct DataConfig {
  std::string data;  // folder, or empty for $NMD_DATA / ../shared/data
  std::string set = "bandai2";
  std::string labels, joints;  // --labels labels.csv, --joints map.csv (own data)
  io::DatasetOptions options;
  bool list_skipped = false;
};

bool parse_args(int argc, char** argv, DataConfig& c) {
  cxxopts::Options o("nmd data",
                     "Summarise a motion data folder: takes, frames, skeleton, labels,\n"
                     "clips after windowing, splits and skipped files.\n"
                     "  nmd data [--data DIR] [--set bandai2|bandai1|xia]\n"
                     "  nmd data --data DIR --labels labels.csv [--joints map.csv]");
  o.add_options()("h,help", "print this help")("threads", "threads (0: all cores)",
                                               cxxopts::value<int>()->default_value("0"))(
      "data", "data folder, or a folder of BVH files (default: $NMD_DATA, else ../shared/data)",
      cxxopts::value<std::string>()->default_value(""))(
      "set", "data set: bandai2, bandai1 or xia",
      cxxopts::value<std::string>()->default_value("bandai2"))(
      "labels",
      "labels file (columns file,content,style, optional split) of the BVH files in --data",
      cxxopts::value<std::string>()->default_value(""))(
      "joints", "joint map file (columns role,joint)",
      cxxopts::value<std::string>()->default_value(""))(
      "seed", "split seed", cxxopts::value<unsigned long long>()->default_value("0"))(
      "validation", "validation fraction of every style x content cell",
      cxxopts::value<double>()->default_value("0.1"))(
      "test", "test fraction of every style x content cell",
      cxxopts::value<double>()->default_value("0.1"))("no-mirror", "leave out the mirrored copies")(
      "no-cache", "rebuild the features, do not read or write the cache")(
      "cache-dir", "cache folder (default: data/cache in the checkout)",
      cxxopts::value<std::string>()->default_value(""))("skipped", "list every skipped file");
  cxxopts::ParseResult a;
  if (!parse_or_help(o, argc, argv, a)) return false;
  c.data = a["data"].as<std::string>();
  c.set = a["set"].as<std::string>();
  c.labels = a["labels"].as<std::string>();
  c.joints = a["joints"].as<std::string>();
  if (!c.labels.empty() && a.count("set")) throw UsageError("--labels replaces --set");
  if (!c.labels.empty() && c.data.empty())
    throw UsageError("--labels needs --data, the folder of the BVH files it names");
  c.options.splits.seed = a["seed"].as<unsigned long long>();
  c.options.splits.validation = a["validation"].as<double>();
  c.options.splits.test = a["test"].as<double>();
  const double v = c.options.splits.validation, t = c.options.splits.test;
  if (!(v >= 0 && t >= 0 && v + t < 1))
    throw UsageError("--validation and --test must be >= 0 and sum below 1");
  c.options.mirror = !a.count("no-mirror");
  c.options.use_cache = !a.count("no-cache");
  c.options.cache_dir = a["cache-dir"].as<std::string>();
  c.options.threads = a["threads"].as<int>();
  if (c.options.threads < 0) throw UsageError("--threads must be >= 0");
  c.list_skipped = a.count("skipped") != 0;
  return true;
}

std::string channels_text(const io::Joint& j) {
  std::string s;
  for (io::Channel ch : j.channels) s += (s.empty() ? "" : " ") + std::string(io::channel_name(ch));
  return s.empty() ? "(none)" : s;
}

// A style x content table of counts with totals.
void print_table(const char* title, const io::Dataset& d, const std::vector<std::vector<long>>& n) {
  std::printf("\n%s (rows: style, columns: content)\n", title);
  std::size_t w0 = 5;
  for (const std::string& s : d.styles()) w0 = std::max(w0, s.size());
  std::printf("%-*s", static_cast<int>(w0), "");
  std::vector<int> widths;
  for (const std::string& c : d.contents()) {
    widths.push_back(std::max<int>(6, static_cast<int>(c.size())));
    std::printf(" %*s", widths.back(), c.c_str());
  }
  std::printf(" %7s\n", "total");
  std::vector<long> col(d.contents().size(), 0);
  long all = 0;
  for (std::size_t s = 0; s < d.styles().size(); ++s) {
    std::printf("%-*s", static_cast<int>(w0), d.styles()[s].c_str());
    long row = 0;
    for (std::size_t c = 0; c < d.contents().size(); ++c) {
      std::printf(" %*ld", widths[c], n[s][c]);
      row += n[s][c];
      col[c] += n[s][c];
    }
    all += row;
    std::printf(" %7ld\n", row);
  }
  std::printf("%-*s", static_cast<int>(w0), "total");
  for (std::size_t c = 0; c < col.size(); ++c) std::printf(" %*ld", widths[c], col[c]);
  std::printf(" %7ld\n", all);
}

}  // namespace

int cmd_data(int argc, char** argv) {
  DataConfig c;
  if (!parse_args(argc, argv, c)) return 0;
  const io::DataSetName set = c.labels.empty() ? io::data_set_by_key(c.set) : io::labels_data_set();
  const std::string dir =
      c.labels.empty() ? io::find_set_dir(io::resolve_data_dir(c.data), set) : c.data;
  if (!c.labels.empty()) c.options.labels = io::read_label_table(c.labels);
  if (!c.joints.empty()) c.options.joint_map = io::read_joint_map_file(c.joints);
  const io::Dataset d = io::Dataset::build(dir, set, c.options);

  const std::size_t S = d.styles().size(), C = d.contents().size();
  std::printf("data set %s: %s\n", set.key.c_str(), dir.c_str());
  std::printf("%s in %.2f s%s%s\n",
              d.loaded_from_cache() ? "features loaded from the cache" : "features built",
              d.build_seconds(), d.cache_file().empty() ? "" : ", cache ", d.cache_file().c_str());

  // Takes and frames.
  long src_frames = 0, frames = 0, mirrored_frames = 0;
  std::map<double, int> rates;
  for (const io::SourceInfo& s : d.sources())
    src_frames += s.frames, ++rates[std::round(s.fps * 1000) / 1000];
  for (const io::DatasetTake& t : d.takes()) (t.mirrored ? mirrored_frames : frames) += t.frames;
  std::printf("\ntakes: %zu used, %zu skipped; frames: %ld in the files, %ld at %g fps",
              d.sources().size(), d.skipped().size(), src_frames, frames, c.options.fps);
  if (c.options.mirror) std::printf(" (+ %ld mirrored)", mirrored_frames);
  std::printf("\nframe rates of the files:");
  for (const auto& [fps, n] : rates) std::printf(" %g fps (%d)", fps, n);
  std::printf("\n");

  // Skeleton.
  const io::Skeleton& sk = d.skeleton();
  const io::FeatureLayout& l = d.layout();
  std::printf(
      "\nskeleton: %d joints, %d channels per frame, %zu rotating joints (D = %ld features)\n",
      sk.num_joints(), sk.num_channels(), l.rotating.size(), static_cast<long>(d.dim()));
  std::map<std::string, std::vector<std::string>> by_channels;
  for (const io::Joint& j : sk.joints()) by_channels[channels_text(j)].push_back(j.name);
  for (const auto& [chs, names] : by_channels)
    std::printf("  %zu joints with channels %s (e.g. %s)\n", names.size(), chs.c_str(),
                names.front().c_str());
  std::string statics;
  for (int j : l.static_joints) statics += (statics.empty() ? "" : ", ") + sk.joint(j).name;
  std::printf("  static joints (never rotate, left out of the features): %s\n",
              statics.empty() ? "none" : statics.c_str());
  std::printf("  root (moving translation): %s; constant channels: %zu\n",
              l.root >= 0 ? sk.joint(l.root).name.c_str() : "none", l.constant_columns.size());
  try {  // the joint roles (io/joint_map.hpp): a built-in set always has them
    const io::JointMap map = io::joint_map_for(sk, l.joint_map, c.joints);
    std::string legs;
    for (const io::LegJoints& leg : map.legs)
      legs += (legs.empty() ? "" : "; ") + sk.joint(leg.upper).name + " > " +
              (leg.lower >= 0 ? sk.joint(leg.lower).name + " > " : "") + sk.joint(leg.foot).name +
              " > " + sk.joint(leg.toe).name;
    std::printf("  joint map (%s): hips %s, spine %s.., legs %s; up %c, %.4g length units per cm\n",
                map.scheme.c_str(), sk.joint(map.hips).name.c_str(),
                sk.joint(map.spine.front()).name.c_str(), legs.c_str(), "XYZ"[map.up],
                map.unit_scale);
  } catch (const ValueError& e) {
    std::printf("  joint map: %s\n", e.what());
  }

  // Tables.
  std::vector<std::vector<long>> takes(S, std::vector<long>(C, 0)), clips = takes;
  for (const io::DatasetTake& t : d.takes())
    if (!t.mirrored)
      ++takes[static_cast<std::size_t>(t.style)][static_cast<std::size_t>(t.content)];
  for (std::size_t i = 0; i < d.windows().size(); ++i) {
    const io::WindowLabel w = d.label(static_cast<Index>(i));
    ++clips[static_cast<std::size_t>(w.style)][static_cast<std::size_t>(w.content)];
  }
  print_table("takes", d, takes);
  print_table(c.options.mirror ? "clips of 32 frames (with mirrors)" : "clips of 32 frames", d,
              clips);
  std::printf("window step per content:");
  std::vector<int> step(C, c.options.windows.step);
  for (const io::DatasetTake& t : d.takes()) step[static_cast<std::size_t>(t.content)] = t.step;
  for (std::size_t k = 0; k < C; ++k) std::printf(" %s %d", d.contents()[k].c_str(), step[k]);
  std::printf("\n");

  // Splits.
  std::printf("\nsplits (seed %llu, by take):\n",
              static_cast<unsigned long long>(c.options.splits.seed));
  for (io::Split s : {io::Split::Train, io::Split::Validation, io::Split::Test}) {
    long n_takes = 0;
    for (const io::DatasetTake& t : d.takes()) n_takes += !t.mirrored && t.split == s;
    std::printf("  %-10s %5ld takes %7zu clips\n", io::split_name(s), n_takes,
                d.window_ids(s).size());
  }

  // Skipped files, grouped by reason.
  if (!d.skipped().empty()) {
    std::printf("\nskipped:\n");
    std::size_t shown = 0;
    for (const io::SkippedFile& s : d.skipped()) {
      if (!c.list_skipped && shown == 10) {
        std::printf("  ... and %zu more (--skipped lists them all)\n", d.skipped().size() - shown);
        break;
      }
      std::printf("  %s: %s\n", s.file.c_str(), s.reason.c_str());
      ++shown;
    }
  }
  return 0;
}

}  // namespace nmd::tools
