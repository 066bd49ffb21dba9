// The sub-commands of the `nmd` program. Each lives in its own cmd_<name>.cpp,
// parses its own options (cxxopts) into a plain config struct, and returns the
// process exit code: 0 done, 1 runtime error, 2 usage error.
#pragma once

namespace nmd::tools {

struct Command {
  const char* name;
  const char* summary;
  int (*run)(int argc, char** argv);  // argv[0] is the sub-command's name
};

}  // namespace nmd::tools
