// Shared pieces of the model sub-commands (train, transfer, encode): option
// parsing that turns cxxopts' errors into UsageError, the log level, and the
// one-line progress display on a terminal.
#pragma once

#include <cxxopts.hpp>
#include <string>

namespace nmd::tools {

// Parses argv; --help prints the help and returns false (the caller exits 0).
// Unknown options, missing values and positional leftovers throw UsageError.
bool parse_or_help(cxxopts::Options& options, int argc, char** argv, cxxopts::ParseResult& out);

// Adds --log-level and --threads to a command's options.
void add_common_options(cxxopts::Options& options);
// Applies --log-level (trace, debug, info, warn, error, off) to spdlog.
void apply_log_level(const cxxopts::ParseResult& args);
int thread_count(const cxxopts::ParseResult& args);

// The command line as one string, for checkpoints and reports.
std::string joined_command_line(int argc, char** argv, const char* program = "nmd");

// The current time in UTC as ISO 8601, e.g. 2026-12-13T10:10:11Z (for reports).
std::string utc_now();

// True when standard error is a terminal (progress then updates one line).
bool stderr_is_tty();

}  // namespace nmd::tools
