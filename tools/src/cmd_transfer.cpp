// `nmd transfer`: the content of one BVH clip performed in the style of another,
// with a trained model; one pair from the options, or many from a CSV file.
// The walk of a clip is in nmd/transfer/include/nmd/transfer/stylizer.hpp.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <exception>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "cli.hpp"
#include "commands.hpp"
#include "foot_lock_options.hpp"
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
  bool timings = false;  // --timings: where the time went, printed at the end
  bool viewer = true;    // --pairs: the index page and a viewer page per pair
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
      "The feet are pinned where the content clip plants them (--no-foot-lock: not).\n"
      "With --pairs each distinct style file is encoded once and the pairs run on --threads.");
  add_common_options(o);
  add_foot_lock_options(o);
  o.add_options()("model", "trained model (.safetensors)", cxxopts::value<std::string>())(
      "content", "clip whose action is kept", cxxopts::value<std::string>())(
      "style", "clip whose style is taken", cxxopts::value<std::string>())(
      "out", "output BVH", cxxopts::value<std::string>())(
      "pairs", "CSV of pairs (columns content,style,out)", cxxopts::value<std::string>())(
      "out-dir", "folder of the outputs of --pairs",
      cxxopts::value<std::string>()->default_value("."))(
      "strength", "0 = the content clip's own style ... 1 = the style clip's",
      cxxopts::value<double>()->default_value("1"))(
      "blend-codes",
      "at a strength between 0 and 1, decode one blended style code (the outputs of the two "
      "codes are blended by default)")("hop", "window hop in frames",
                                       cxxopts::value<long>()->default_value("8"))(
      "rig",
      "write the results on this BVH file's rig (hierarchy, names, offsets, channel order, frame "
      "time; the same topology as the content clip)",
      cxxopts::value<std::string>()->default_value(""))(
      "rig-joints", "joint map file (columns role,joint) of the --rig file",
      cxxopts::value<std::string>()->default_value(""))(
      "root",
      "the output's root path and heading: 'content' (the content clip's) or 'model' (the "
      "decoded root channels integrated from the content's first frame; a checkpoint trained "
      "with --grounded-channels)",
      cxxopts::value<std::string>()->default_value("content"))(
      "contacts",
      "the foot lock's contacts: 'content' (the content clip's planted feet) or 'model' (the "
      "decoded contact channels; a checkpoint trained with --grounded-channels)",
      cxxopts::value<std::string>()->default_value("content"))(
      "no-viewer",
      "with --pairs: no index page and no viewer pages (each page inlines the viewer and the "
      "three clips, about 1.5 MB a pair)")(
      "timings",
      "print where the time went: seconds per step (parse, style codes, model, foot lock, "
      "conversion, BVH text, writing, viewer pages) summed over the threads, and pairs/s");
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
  c.options.blend_outputs = a.count("blend-codes") == 0;
  c.options.hop = a["hop"].as<long>();
  read_foot_lock_options(a, c.options);
  {
    const std::string root = a["root"].as<std::string>();
    if (root != "content" && root != "model")
      throw UsageError(cat("--root must be 'content' or 'model', got '", root, "'"));
    c.options.root_model = root == "model";
    const std::string contacts = a["contacts"].as<std::string>();
    if (contacts != "content" && contacts != "model")
      throw UsageError(cat("--contacts must be 'content' or 'model', got '", contacts, "'"));
    c.options.contacts_model = contacts == "model";
    if (c.options.contacts_model && !c.options.foot_lock)
      throw UsageError("--contacts model is the foot lock's: it excludes --no-foot-lock");
  }
  c.timings = a.count("timings") > 0;
  c.viewer = a.count("no-viewer") == 0;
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
    if (!c.viewer) throw UsageError("--no-viewer goes with --pairs");
    c.pairs.push_back(
        {a["content"].as<std::string>(), a["style"].as<std::string>(), a["out"].as<std::string>()});
    const Pair& p = c.pairs.back();
    if (same_file(p.out, p.content) || same_file(p.out, p.style))
      throw UsageError(cat("--out ", p.out, " is one of the inputs"));
  }
  return true;
}

// The style code of each distinct style file, computed by the first pair that
// needs it and shared by the rest (a set of pairs usually has few styles).
// A style that fails fails every pair that uses it, with the same error as
// when each pair encoded its own: the order of events is the one-pair path's.
class StyleCodes {
 public:
  explicit StyleCodes(const std::vector<Pair>& pairs) {
    for (const Pair& p : pairs) slots_.emplace(key(p.style), std::make_unique<Slot>());
  }

  // The code of p.style at `hop`; parse_seconds gets the time of reading it.
  Vector get(const Pair& p, Index hop, Stylizer& stylizer, double& parse_seconds) {
    Slot& slot = *slots_.at(key(p.style));
    std::lock_guard<std::mutex> lock(slot.mutex);  // another pair of this style waits
    if (!slot.done) {
      slot.done = true;
      try {
        const auto start = std::chrono::steady_clock::now();
        const io::Motion style = io::read_bvh(p.style);
        parse_seconds +=
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        slot.code = stylizer.style_code(style, hop, p.style);
      } catch (...) {
        slot.error = std::current_exception();
      }
    }
    if (slot.error) std::rethrow_exception(slot.error);
    return slot.code;
  }

 private:
  struct Slot {
    std::mutex mutex;
    bool done = false;
    Vector code;
    std::exception_ptr error;
  };
  // One file named two ways ("a/../s.bvh", "s.bvh") is still one style.
  static std::string key(const std::string& path) {
    return std::filesystem::path(path).lexically_normal().string();
  }
  std::map<std::string, std::unique_ptr<Slot>> slots_;
};

// The outputs written on threads of their own: the atomic write's fsync waits
// for the disk (milliseconds a file on a busy machine), not for a CPU, so the
// transfer threads go on with their next pair meanwhile. Outputs are written
// in the order their pairs finish, each through write_file_atomic to its own
// name; a write that fails goes to `fail`, as a failing pair does. After an
// interrupt nothing more is written. At most `capacity` texts wait.
class OutputWriter {
 public:
  struct Item {
    std::string path, text, content, style;
    Index frames = 0;
  };

  OutputWriter(int threads, std::size_t capacity, std::function<void(std::exception_ptr)> fail)
      : capacity_(capacity),
        seconds_(static_cast<std::size_t>(threads), 0.0),
        fail_(std::move(fail)) {
    for (int t = 0; t < threads; ++t) pool_.emplace_back([this, t] { run(t); });
  }
  ~OutputWriter() { finish(); }
  OutputWriter(const OutputWriter&) = delete;
  OutputWriter& operator=(const OutputWriter&) = delete;

  void push(Item item) {
    std::unique_lock<std::mutex> lock(mutex_);
    room_.wait(lock, [this] { return queue_.size() < capacity_; });
    queue_.push_back(std::move(item));
    ready_.notify_one();
  }

  // Writes what is queued, then ends the threads.
  void finish() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      closed_ = true;
    }
    ready_.notify_all();
    for (std::thread& t : pool_)
      if (t.joinable()) t.join();
  }

  // Seconds spent writing, summed over the writer threads (after finish()).
  double seconds() const {
    double s = 0;
    for (double x : seconds_) s += x;
    return s;
  }

 private:
  void run(int t) {
    for (;;) {
      Item item;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        ready_.wait(lock, [this] { return closed_ || !queue_.empty(); });
        if (queue_.empty()) return;
        item = std::move(queue_.front());
        queue_.pop_front();
      }
      room_.notify_one();
      const auto start = std::chrono::steady_clock::now();
      try {
        stop_if_interrupted();
        const auto parent = std::filesystem::path(item.path).parent_path();
        if (!parent.empty()) std::filesystem::create_directories(parent);
        write_file_atomic(item.path, item.text);  // io::write_bvh's write of format_bvh's text
        spdlog::info("{} in the style of {} -> {} ({} frames)", item.content, item.style, item.path,
                     item.frames);
      } catch (...) {
        fail_(std::current_exception());
      }
      seconds_[static_cast<std::size_t>(t)] +=
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    }
  }

  const std::size_t capacity_;
  std::vector<double> seconds_;
  std::function<void(std::exception_ptr)> fail_;
  std::mutex mutex_;
  std::condition_variable ready_, room_;
  std::deque<Item> queue_;
  bool closed_ = false;
  std::vector<std::thread> pool_;
};

// The command's own steps, beside the Stylizer's (TransferTimings).
struct CommandTimings {
  double parse = 0, retarget = 0, format = 0;
  CommandTimings& operator+=(const CommandTimings& o) {
    parse += o.parse, retarget += o.retarget, format += o.format;
    return *this;
  }
};

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// --timings: one line per step of the transfer threads, thread-seconds and
// the share of their sum; the writer threads' seconds (which overlap them) apart.
void print_timings(const TransferTimings& s, const CommandTimings& c, double write, int writers,
                   double wall, double viewer, std::size_t pairs, long long frames, int threads) {
  const std::pair<const char*, double> rows[] = {
      {"parse BVH (content and style files)", c.parse},
      {"prepare (rate, skeleton check, quaternion frames)", s.prepare},
      {"style codes (distinct style files)", s.style},
      {"model (content encoding, decoding, window blend)", s.model},
      {"foot lock rig and init", s.rig},
      {"foot lock (FK, contacts, IK)", s.foot_lock},
      {"convert (features -> motion, rate, copy)", s.convert},
      {"retarget (--rig)", c.retarget},
      {"format BVH text", c.format},
  };
  double sum = 0;
  for (const auto& r : rows) sum += r.second;
  std::printf("timings: %zu pairs, %lld content frames, %d threads\n", pairs, frames, threads);
  std::printf("  %-52s %9s %7s\n", "step", "thread-s", "share");
  for (const auto& r : rows)
    std::printf("  %-52s %9.3f %6.1f%%\n", r.first, r.second,
                sum > 0 ? 100.0 * r.second / sum : 0.0);
  std::printf("  %-52s %9.3f\n", "sum over the transfer threads", sum);
  std::printf("  %-52s %9.3f  (%d writer threads, beside the above)\n", "write (atomic, fsync)",
              write, writers);
  std::printf("  pairs: %.3f s wall, %.1f pairs/s, %.0f frames/s\n", wall,
              static_cast<double>(pairs) / wall, static_cast<double>(frames) / wall);
  if (viewer >= 0) std::printf("  viewer pages: %.3f s wall\n", viewer);
  std::fflush(stdout);
}

}  // namespace

int cmd_transfer(int argc, char** argv) {
  TransferConfig c;
  if (!parse_args(argc, argv, c)) return 0;
  const std::unique_ptr<ClipModel> model = load_clip_model(c.model);
  if (c.options.root_model && !model->data.layout.root_channels)
    throw UsageError(cat("--root model: ", c.model,
                         " has no root channels (train with nmd train --grounded-channels); "
                         "use --root content"));
  if (c.options.contacts_model && model->data.layout.contact_joints.empty())
    throw UsageError(cat("--contacts model: ", c.model,
                         " has no contact channels (train with nmd train --grounded-channels); "
                         "use --contacts content"));
  // The target rig, read once; the results keep the model's joint map.
  io::Motion rig;
  io::JointMapRows rig_map;
  if (!c.rig.empty()) {
    rig = io::read_bvh(c.rig);
    if (!c.rig_joints.empty()) rig_map = io::read_joint_map_file(c.rig_joints);
  }
  const auto start = std::chrono::steady_clock::now();
  // Pairs run on c.threads workers, each with its own Stylizer (an inference
  // Session and a foot lock) over the one shared model, taking the next pair
  // as they finish one; a failure stops the others at their next pair and is
  // rethrown here. Each output is written (atomically, by OutputWriter) as its
  // pair finishes, to its own name, so the order of the pairs changes no file.
  // SIGINT / SIGTERM: no new pair starts and no result is written after it;
  // the outputs already written are whole (atomic), the command exits 130 / 143.
  const StopScope stop;
  StyleCodes styles(c.pairs);
  std::atomic<std::size_t> next{0};
  std::atomic<long long> frames_done{0};
  std::mutex failure_mutex;
  std::exception_ptr failure;
  const int workers = static_cast<int>(
      std::min<std::size_t>(static_cast<std::size_t>(std::max(c.threads, 1)), c.pairs.size()));
  std::vector<TransferTimings> step_times(static_cast<std::size_t>(workers));
  std::vector<CommandTimings> command_times(static_cast<std::size_t>(workers));
  auto fail = [&](std::exception_ptr e) {
    std::lock_guard<std::mutex> lock(failure_mutex);
    if (!failure) failure = e;
  };
  const int writers = workers;
  OutputWriter writer(writers, 4 * static_cast<std::size_t>(writers), fail);
  auto worker = [&](int w) {
    Stylizer stylizer(*model);
    CommandTimings& times = command_times[static_cast<std::size_t>(w)];
    if (c.timings) stylizer.set_timings(&step_times[static_cast<std::size_t>(w)]);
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
        auto t = std::chrono::steady_clock::now();
        const io::Motion content = io::read_bvh(p.content);
        times.parse += seconds_since(t);
        const Vector style = styles.get(p, c.options.hop, stylizer, times.parse);
        io::Motion out = stylizer.transfer(content, style, c.options, p.content);
        if (!c.rig.empty()) {
          t = std::chrono::steady_clock::now();
          out = io::retarget(out, rig, model->data.layout.joint_map, rig_map);
          times.retarget += seconds_since(t);
        }
        t = std::chrono::steady_clock::now();
        std::string text = io::format_bvh(out);
        times.format += seconds_since(t);
        stop_if_interrupted();
        frames_done += content.num_frames();
        writer.push({p.out, std::move(text), p.content, p.style, out.num_frames()});
      } catch (...) {
        fail(std::current_exception());
        return;
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < workers; ++t) pool.emplace_back(worker, t);
  worker(0);
  for (std::thread& t : pool) t.join();
  writer.finish();
  if (failure) std::rethrow_exception(failure);
  stop_if_interrupted();
  const double s = seconds_since(start);
  if (c.pairs.size() > 1) spdlog::info("{} pairs in {:.2f} s", c.pairs.size(), s);
  double viewer_seconds = -1;
  if (!c.out_dir.empty() && c.viewer) {
    const auto viewer_start = std::chrono::steady_clock::now();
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
    viewer_seconds = seconds_since(viewer_start);
  }
  if (c.timings) {
    TransferTimings steps;
    CommandTimings own;
    for (const TransferTimings& t : step_times) steps += t;
    for (const CommandTimings& t : command_times) own += t;
    print_timings(steps, own, writer.seconds(), writers, s, viewer_seconds, c.pairs.size(),
                  frames_done.load(), workers);
  }
  return 0;
}

}  // namespace nmd::tools
