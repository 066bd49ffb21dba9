// `nmd transfer`: the content of one BVH clip performed in the style of another,
// with a trained model; one pair from the options, or many from a CSV file.
// The walk of a clip is in nmd/transfer/include/nmd/transfer/stylizer.hpp.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <exception>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "cli.hpp"
#include "commands.hpp"
#include "interrupt.hpp"
#include "nmd/core/error.hpp"
#include "nmd/core/write_file.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/joint_map.hpp"
#include "nmd/io/retarget.hpp"
#include "nmd/transfer/pairs.hpp"
#include "nmd/transfer/stylizer.hpp"
#include "nmd/view/page.hpp"

namespace nmd::tools {
namespace {

using Pair = PairFiles;

struct TransferConfig {
  std::string model;
  std::vector<Pair> pairs;
  std::string out_dir;  // with --pairs: where the outputs and the index page go
  TransferOptions options;
  int threads = 2;
  // --rig: the results on this file's rig (io/retarget.hpp), whose roles come
  // from --rig-joints when its names are not found.
  std::string rig, rig_joints;
};

bool parse_args(int argc, char** argv, TransferConfig& c) {
  cxxopts::Options o(
      "nmd transfer",
      "Perform the content of one BVH clip in the style of another.\n"
      "  nmd transfer --model M --content C.bvh --style S.bvh --out O.bvh\n"
      "  nmd transfer --model M --pairs pairs.csv --out-dir D   (columns content,style,out)\n"
      "  ... --rig target.bvh: the results on another rig of the same topology\n"
      "The feet are pinned where the content clip plants them (--no-foot-lock: not).");
  add_common_options(o);
  o.add_options()("model", "trained model (.safetensors)", cxxopts::value<std::string>())(
      "content", "clip whose action is kept", cxxopts::value<std::string>())(
      "style", "clip whose style is taken", cxxopts::value<std::string>())(
      "out", "output BVH", cxxopts::value<std::string>())(
      "pairs", "CSV of pairs (columns content,style,out)", cxxopts::value<std::string>())(
      "out-dir", "folder of the outputs of --pairs",
      cxxopts::value<std::string>()->default_value("."))(
      "strength", "0 = the content clip's own style ... 1 = the style clip's",
      cxxopts::value<double>()->default_value("1"))("hop", "window hop in frames",
                                                    cxxopts::value<long>()->default_value("8"))(
      "no-foot-lock",
      "keep the decoded legs as they are (the feet are pinned where the content "
      "clip plants them by default)")(
      "rig",
      "write the results on this BVH file's rig (hierarchy, names, offsets, channel order, frame "
      "time; the same topology as the content clip)",
      cxxopts::value<std::string>()->default_value(""))(
      "rig-joints", "joint map file (columns role,joint) of the --rig file",
      cxxopts::value<std::string>()->default_value(""))(
      "foot-lock-planar",
      "pin the feet horizontally only, keeping their decoded height above the ground (more of "
      "the style's leg posture, feet less exactly on the ground; docs/grounding.md)");
  cxxopts::ParseResult a;
  if (!parse_or_help(o, argc, argv, a)) return false;
  apply_log_level(a);
  if (!a.count("model")) throw UsageError("--model is required");
  c.model = a["model"].as<std::string>();
  c.threads = thread_count(a);
  c.rig = a["rig"].as<std::string>();
  c.rig_joints = a["rig-joints"].as<std::string>();
  if (!c.rig_joints.empty() && c.rig.empty()) throw UsageError("--rig-joints needs --rig");
  c.options.strength = a["strength"].as<double>();
  c.options.hop = a["hop"].as<long>();
  c.options.foot_lock = a.count("no-foot-lock") == 0;
  c.options.foot_lock_height = a.count("foot-lock-planar") == 0;
  if (a.count("no-foot-lock") && a.count("foot-lock-planar"))
    throw UsageError("--no-foot-lock and --foot-lock-planar exclude each other");
  if (!(c.options.strength >= 0 && c.options.strength <= 1))
    throw UsageError(cat("--strength must be in [0, 1], got ", c.options.strength));
  if (c.options.hop < 1) throw UsageError("--hop must be at least 1");
  if (a.count("pairs")) {
    if (a.count("content") || a.count("style") || a.count("out"))
      throw UsageError("--pairs replaces --content, --style and --out");
    c.out_dir = a["out-dir"].as<std::string>();
    c.pairs = read_pairs_csv(a["pairs"].as<std::string>(), c.out_dir);
  } else {
    if (!a.count("content") || !a.count("style") || !a.count("out"))
      throw UsageError("give --content, --style and --out (or --pairs)");
    c.pairs.push_back(
        {a["content"].as<std::string>(), a["style"].as<std::string>(), a["out"].as<std::string>()});
    const Pair& p = c.pairs.back();
    if (same_file(p.out, p.content) || same_file(p.out, p.style))
      throw UsageError(cat("--out ", p.out, " is one of the inputs"));
  }
  return true;
}

}  // namespace

int cmd_transfer(int argc, char** argv) {
  TransferConfig c;
  if (!parse_args(argc, argv, c)) return 0;
  const std::unique_ptr<ClipModel> model = load_clip_model(c.model);
  // The target rig, read once; the results keep the model's joint map.
  io::Motion rig;
  io::JointMapRows rig_map;
  if (!c.rig.empty()) {
    rig = io::read_bvh(c.rig);
    if (!c.rig_joints.empty()) rig_map = io::read_joint_map_file(c.rig_joints);
  }
  const auto start = std::chrono::steady_clock::now();
  // Pairs run on c.threads workers, each with its own Stylizer (an inference
  // Session) over the one shared model; a failure stops the others at their
  // next pair and is rethrown here.
  // SIGINT / SIGTERM: no new pair starts and no result is written after it;
  // the outputs already written are whole (atomic), the command exits 130 / 143.
  const StopScope stop;
  std::atomic<std::size_t> next{0};
  std::mutex failure_mutex;
  std::exception_ptr failure;
  auto worker = [&] {
    Stylizer stylizer(*model);
    for (;;) {
      const std::size_t i = next++;
      if (i >= c.pairs.size()) return;
      {
        std::lock_guard<std::mutex> lock(failure_mutex);
        if (failure) return;
      }
      const Pair& p = c.pairs[i];
      try {
        stop_if_interrupted();
        const io::Motion content = io::read_bvh(p.content);
        const io::Motion style = io::read_bvh(p.style);
        io::Motion out = stylizer.transfer(
            content, stylizer.style_code(style, c.options.hop, p.style), c.options, p.content);
        if (!c.rig.empty()) out = io::retarget(out, rig, model->data.layout.joint_map, rig_map);
        stop_if_interrupted();
        const auto parent = std::filesystem::path(p.out).parent_path();
        if (!parent.empty()) std::filesystem::create_directories(parent);
        io::write_bvh(p.out, out);
        spdlog::info("{} in the style of {} -> {} ({} frames)", p.content, p.style, p.out,
                     out.num_frames());
      } catch (...) {
        std::lock_guard<std::mutex> lock(failure_mutex);
        if (!failure) failure = std::current_exception();
        return;
      }
    }
  };
  const int workers = static_cast<int>(
      std::min<std::size_t>(static_cast<std::size_t>(std::max(c.threads, 1)), c.pairs.size()));
  std::vector<std::thread> pool;
  for (int t = 1; t < workers; ++t) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
  stop_if_interrupted();
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (c.pairs.size() > 1) spdlog::info("{} pairs in {:.2f} s", c.pairs.size(), s);
  if (!c.out_dir.empty()) {
    // An index page beside the outputs, each row opening content, style and
    // result side by side (docs/viewer.md).
    std::vector<view::IndexRow> rows;
    for (const Pair& p : c.pairs) rows.push_back({p.content, p.style, p.out, "", "", {}, ""});
    view::IndexOptions vo;
    vo.title = cat("nmd transfer: ", rows.size(), " pairs");
    try {
      spdlog::info("viewer: {}", view::write_index_page(c.out_dir, rows, vo));
    } catch (const Error& e) {  // e.g. no viewer bundle: the BVH outputs are done
      spdlog::warn("no viewer pages: {}", e.what());
    }
  }
  return 0;
}

}  // namespace nmd::tools
