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
#include "nmd/core/error.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/transfer/stylizer.hpp"

namespace nmd::tools {
namespace {

struct Pair {
  std::string content, style, out;
};

struct TransferConfig {
  std::string model;
  std::vector<Pair> pairs;
  TransferOptions options;
  int threads = 2;
};

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

// CSV with a header naming the columns content, style, out (any order); relative
// paths of inputs are taken from the CSV's folder, outputs go to out_dir.
std::vector<Pair> read_pairs(const std::string& path, const std::string& out_dir) {
  std::ifstream in(path);
  if (!in) throw IoError(cat(path, ": cannot open the pairs file"));
  std::string line;
  int line_no = 0;
  int ci = -1, si = -1, oi = -1;
  std::vector<Pair> pairs;
  const std::filesystem::path base = std::filesystem::path(path).parent_path();
  while (std::getline(in, line)) {
    ++line_no;
    if (trim(line).empty() || trim(line)[0] == '#') continue;
    std::vector<std::string> cells;
    std::size_t start = 0;
    for (;;) {
      const auto comma = line.find(',', start);
      cells.push_back(trim(line.substr(start, comma - start)));
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    if (ci < 0) {
      for (int i = 0; i < static_cast<int>(cells.size()); ++i) {
        if (cells[static_cast<std::size_t>(i)] == "content") ci = i;
        if (cells[static_cast<std::size_t>(i)] == "style") si = i;
        if (cells[static_cast<std::size_t>(i)] == "out") oi = i;
      }
      if (ci < 0 || si < 0 || oi < 0)
        throw IoError(
            cat(path, ":", line_no, ": expected a header with the columns content,style,out"));
      continue;
    }
    const int need = std::max(ci, std::max(si, oi));
    if (static_cast<int>(cells.size()) <= need)
      throw IoError(
          cat(path, ":", line_no, ": expected ", need + 1, " columns, got ", cells.size()));
    auto input = [&](const std::string& p) {
      const std::filesystem::path fp(p);
      return fp.is_absolute() ? p : (base / fp).string();
    };
    pairs.push_back(
        {input(cells[static_cast<std::size_t>(ci)]), input(cells[static_cast<std::size_t>(si)]),
         (std::filesystem::path(out_dir) / cells[static_cast<std::size_t>(oi)]).string()});
  }
  if (pairs.empty()) throw IoError(cat(path, ": no pairs"));
  return pairs;
}

bool parse_args(int argc, char** argv, TransferConfig& c) {
  cxxopts::Options o(
      "nmd transfer",
      "Perform the content of one BVH clip in the style of another.\n"
      "  nmd transfer --model M --content C.bvh --style S.bvh --out O.bvh\n"
      "  nmd transfer --model M --pairs pairs.csv --out-dir D   (columns content,style,out)");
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
                                                    cxxopts::value<long>()->default_value("8"));
  cxxopts::ParseResult a;
  if (!parse_or_help(o, argc, argv, a)) return false;
  apply_log_level(a);
  if (!a.count("model")) throw UsageError("--model is required");
  c.model = a["model"].as<std::string>();
  c.threads = thread_count(a);
  c.options.strength = a["strength"].as<double>();
  c.options.hop = a["hop"].as<long>();
  if (!(c.options.strength >= 0 && c.options.strength <= 1))
    throw UsageError(cat("--strength must be in [0, 1], got ", c.options.strength));
  if (c.options.hop < 1) throw UsageError("--hop must be at least 1");
  if (a.count("pairs")) {
    if (a.count("content") || a.count("style") || a.count("out"))
      throw UsageError("--pairs replaces --content, --style and --out");
    const std::string dir = a["out-dir"].as<std::string>();
    c.pairs = read_pairs(a["pairs"].as<std::string>(), dir);
  } else {
    if (!a.count("content") || !a.count("style") || !a.count("out"))
      throw UsageError("give --content, --style and --out (or --pairs)");
    c.pairs.push_back(
        {a["content"].as<std::string>(), a["style"].as<std::string>(), a["out"].as<std::string>()});
  }
  return true;
}

}  // namespace

int cmd_transfer(int argc, char** argv) {
  TransferConfig c;
  if (!parse_args(argc, argv, c)) return 0;
  const std::unique_ptr<ClipModel> model = load_clip_model(c.model);
  const auto start = std::chrono::steady_clock::now();
  // Pairs run on c.threads workers, each with its own Stylizer (an inference
  // Session) over the one shared model; a failure stops the others at their
  // next pair and is rethrown here.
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
        const io::Motion content = io::read_bvh(p.content);
        const io::Motion style = io::read_bvh(p.style);
        const io::Motion out =
            stylizer.transfer(content, stylizer.style_code(style, c.options.hop, p.style),
                              c.options, p.content);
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
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (c.pairs.size() > 1) spdlog::info("{} pairs in {:.2f} s", c.pairs.size(), s);
  return 0;
}

}  // namespace nmd::tools
