// Entry point of the `nmd` program: dispatches to a sub-command and turns every
// error into one clear line and an exit code (0 done, 1 runtime error, 2 usage,
// 128 + signal when SIGINT or SIGTERM stopped it: interrupt.hpp).
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include "commands.hpp"
#include "interrupt.hpp"
#include "nmd/core/error.hpp"

namespace nmd::tools {
// Each sub-command's entry point (declared here, defined in cmd_<name>.cpp).
int cmd_convert(int argc, char** argv);
int cmd_data(int argc, char** argv);
int cmd_train(int argc, char** argv);
int cmd_transfer(int argc, char** argv);
int cmd_encode(int argc, char** argv);
int cmd_export(int argc, char** argv);
int cmd_train_classifiers(int argc, char** argv);
int cmd_eval(int argc, char** argv);
int cmd_view(int argc, char** argv);
int cmd_feet(int argc, char** argv);
}  // namespace nmd::tools

namespace {

using nmd::tools::Command;

const Command kCommands[] = {
    {"convert", "read a BVH file, optionally resample (--fps) and mirror (--mirror), write it",
     nmd::tools::cmd_convert},
    {"data", "summarise a motion data folder (takes, skeleton, labels, clips, splits)",
     nmd::tools::cmd_data},
    {"train", "train an NMD model on a data set", nmd::tools::cmd_train},
    {"transfer", "perform a clip's content in another clip's style", nmd::tools::cmd_transfer},
    {"encode", "print the content and style codes of clips (CSV)", nmd::tools::cmd_encode},
    {"export", "copy a checkpoint without its training state", nmd::tools::cmd_export},
    {"train-classifiers", "train the content and style classifiers of nmd eval",
     nmd::tools::cmd_train_classifiers},
    {"eval", "CRA / SRA / SRA-dyn of models on heterogeneous test pairs, with a report",
     nmd::tools::cmd_eval},
    {"view", "an HTML page playing clips side by side in 3-D (content, style, result)",
     nmd::tools::cmd_view},
    {"feet", "a PNG of a foot's height over time for clips of one action, planted frames shaded",
     nmd::tools::cmd_feet},
    {"version", "print the version",
     [](int, char**) {
       std::printf("nmd 0.1.0\n");
       return 0;
     }},
};

void print_usage() {
  std::printf("nmd: Neutral Motion Disentanglement, motion style transfer on the CPU\n\n");
  std::printf("usage: nmd <command> [options]   (nmd <command> --help for its options)\n\n");
  std::printf("commands:\n");
  for (const Command& c : kCommands) std::printf("  %-10s %s\n", c.name, c.summary);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
    print_usage();
    return argc < 2 ? 2 : 0;
  }
  nmd::tools::install_interrupt_handlers();
  for (const Command& c : kCommands) {
    if (std::strcmp(argv[1], c.name) != 0) continue;
    try {
      return c.run(argc - 1, argv + 1);
    } catch (const nmd::tools::Interrupted& e) {
      std::fprintf(stderr, "nmd %s: %s; stopped\n", c.name, e.what());
      return 128 + e.signal();
    } catch (const nmd::UsageError& e) {
      std::fprintf(stderr, "nmd %s: %s\n", c.name, e.what());
      return 2;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "nmd %s: error: %s\n", c.name, e.what());
      return 1;
    }
  }
  std::fprintf(stderr, "nmd: unknown command '%s' (try nmd --help)\n", argv[1]);
  return 2;
}
