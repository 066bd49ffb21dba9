// Shared option handling of the model sub-commands.
#include "cli.hpp"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cstdio>
#include <ctime>

#include "nmd/core/error.hpp"

namespace nmd::tools {

bool parse_or_help(cxxopts::Options& options, int argc, char** argv, cxxopts::ParseResult& out) {
  try {
    out = options.parse(argc, argv);
  } catch (const cxxopts::exceptions::exception& e) {
    throw UsageError(std::string(e.what()) + " (see --help)");
  }
  if (out.count("help")) {
    std::printf("%s\n", options.help().c_str());
    return false;
  }
  if (!out.unmatched().empty())
    throw UsageError(cat("unexpected argument '", out.unmatched().front(), "' (see --help)"));
  return true;
}

void add_common_options(cxxopts::Options& options) {
  options.add_options()("h,help", "print this help")("threads", "worker threads of the kernels",
                                                     cxxopts::value<int>()->default_value("2"))(
      "log-level", "trace, debug, info, warn, error or off",
      cxxopts::value<std::string>()->default_value("info"));
}

void apply_log_level(const cxxopts::ParseResult& args) {
  const std::string level = args["log-level"].as<std::string>();
  const spdlog::level::level_enum parsed = spdlog::level::from_str(level);
  if (parsed == spdlog::level::off && level != "off")
    throw UsageError(cat("--log-level: unknown level '", level, "'"));
  spdlog::set_level(parsed);
  spdlog::set_pattern("[%H:%M:%S] %^%l%$ %v");
}

int thread_count(const cxxopts::ParseResult& args) {
  const int n = args["threads"].as<int>();
  if (n < 1 || n > 64) throw UsageError(cat("--threads must be between 1 and 64, got ", n));
  return n;
}

std::string joined_command_line(int argc, char** argv, const char* program) {
  std::string s = program;
  for (int i = 0; i < argc; ++i) s += std::string(" ") + argv[i];
  return s;
}

bool stderr_is_tty() {
  return isatty(fileno(stderr)) != 0;
}

std::string utc_now() {
  const std::time_t now = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  return buf;
}

}  // namespace nmd::tools
