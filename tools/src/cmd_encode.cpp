// `nmd encode`: the content and style codes of BVH clips as CSV, for users who
// inspect or interpolate styles. One row per clip for its style code (the mean
// of its windows' unit codes, re-normalised) and one per window for the content
// code mu.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <iostream>
#include <memory>
#include <sstream>

#include "cli.hpp"
#include "commands.hpp"
#include "interrupt.hpp"
#include "nmd/core/error.hpp"
#include "nmd/core/write_file.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/transfer/stylizer.hpp"

namespace nmd::tools {

int cmd_encode(int argc, char** argv) {
  cxxopts::Options o("nmd encode",
                     "Print the content and style codes of BVH clips as CSV.\n"
                     "  nmd encode --model M [--out codes.csv] IN.bvh...");
  add_common_options(o);
  o.add_options()("model", "trained model (.safetensors)", cxxopts::value<std::string>())(
      "out", "CSV file (default: standard output)",
      cxxopts::value<std::string>()->default_value(""))("hop", "window hop in frames",
                                                        cxxopts::value<long>()->default_value("8"))(
      "inputs", "BVH files", cxxopts::value<std::vector<std::string>>());
  o.parse_positional({"inputs"});
  cxxopts::ParseResult a;
  if (!parse_or_help(o, argc, argv, a)) return 0;
  apply_log_level(a);
  if (!a.count("model")) throw UsageError("--model is required");
  if (!a.count("inputs")) throw UsageError("give at least one BVH file");
  const long hop = a["hop"].as<long>();
  if (hop < 1) throw UsageError("--hop must be at least 1");

  const std::unique_ptr<ClipModel> m = load_clip_model(a["model"].as<std::string>());
  Stylizer stylizer(*m);

  // The whole CSV is built in memory, then written atomically (or printed).
  const std::string out_path = a["out"].as<std::string>();
  std::ostringstream out;
  out.precision(9);
  const infer::ModelConfig& cfg = m->weights.config();
  out << "file,code,window_start";
  for (Index i = 0; i < std::max(cfg.content_segments * cfg.content_dim, cfg.style_dim); ++i)
    out << ",v" << i;
  out << "\n";
  // SIGINT / SIGTERM: stops between clips and writes nothing (exit 130 / 143).
  const StopScope stop;
  for (const std::string& path : a["inputs"].as<std::vector<std::string>>()) {
    stop_if_interrupted();
    const io::Motion motion = io::read_bvh(path);
    const Vector zs = stylizer.style_code(motion, hop, path);
    out << path << ",style,all";
    for (Index i = 0; i < zs.size(); ++i) out << "," << zs(i);
    out << "\n";
    std::vector<Index> starts;
    const Matrix zc = stylizer.content_codes(motion, hop, &starts, path);
    for (Index w = 0; w < zc.cols(); ++w) {
      out << path << ",content," << starts[static_cast<std::size_t>(w)];
      for (Index i = 0; i < zc.rows(); ++i) out << "," << zc(i, w);
      out << "\n";
    }
  }
  stop_if_interrupted();
  if (out_path.empty()) {
    std::cout << out.str();
    std::cout.flush();
    if (!std::cout) throw IoError("cannot write the codes to standard output");
  } else {
    write_file_atomic(out_path, out.str());
    spdlog::info("codes written to {}", out_path);
  }
  return 0;
}

}  // namespace nmd::tools
