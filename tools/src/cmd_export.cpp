// `nmd export`: copies a checkpoint without its training state (Adam moments,
// generators, counters), the small file to ship or embed. A run with a
// weight average (nmd train --ema-decay) exports the average unless told to
// keep the trained weights.
#include <spdlog/spdlog.h>

#include <optional>

#include "cli.hpp"
#include "commands.hpp"
#include "nmd/core/error.hpp"
#include "nmd/core/write_file.hpp"
#include "nmd/train/checkpoint.hpp"
#include "nmd/train/weight_average.hpp"

namespace nmd::tools {

int cmd_export(int argc, char** argv) {
  cxxopts::Options o("nmd export",
                     "Write a model-only copy of a checkpoint (no training state).\n"
                     "  nmd export IN.safetensors OUT.safetensors");
  o.add_options()("h,help", "print this help")(
      "trained-weights",
      "write the trained weights even when the checkpoint has a weight average "
      "(nmd train --ema-decay), which is written by default")(
      "log-level", "trace, debug, info, warn, error or off",
      cxxopts::value<std::string>()->default_value("info"))(
      "files", "input and output", cxxopts::value<std::vector<std::string>>());
  o.parse_positional({"files"});
  cxxopts::ParseResult a;
  if (!parse_or_help(o, argc, argv, a)) return 0;
  apply_log_level(a);
  const auto files =
      a.count("files") ? a["files"].as<std::vector<std::string>>() : std::vector<std::string>{};
  if (files.size() != 2) throw UsageError("give exactly two files: IN.safetensors OUT.safetensors");
  if (same_file(files[0], files[1]))
    throw UsageError(cat("OUT is IN (", files[1],
                         "): export writes a model-only copy, which would drop the training "
                         "state; give another output"));
  LoadedModel m = load_checkpoint(files[0]);
  const bool average = m.state && !m.state->average.empty() && a.count("trained-weights") == 0;
  {
    std::optional<AveragedWeights> averaged;
    if (average) averaged.emplace(m.model->params(), m.state->average);
    save_checkpoint(files[1], *m.model, m.data, nullptr);
  }
  spdlog::info(
      "{} -> {} (model only, {}{})", files[0], files[1],
      average ? cat("the weight average of decay ", m.model->config().ema_decay)
              : std::string("the trained weights"),
      m.state ? cat("; dropped the training state of ", m.state->iterations, " iterations") : "");
  return 0;
}

}  // namespace nmd::tools
