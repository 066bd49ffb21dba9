// The foot lock's options of nmd transfer and nmd eval (one list, so that the
// two commands lock alike and an eval row says how its transfers were made):
// --no-foot-lock, --foot-lock-planar, --foot-lock-root, --foot-lock-anchor, --foot-lock-stream,
// and the side lean before the lock, --side-lean (docs/grounding.md, "Foot lock").
#pragma once

#include <cxxopts.hpp>

#include "nmd/transfer/stylizer.hpp"

namespace nmd::tools {

// Adds the options, in a "foot lock" group of the help.
void add_foot_lock_options(cxxopts::Options& options);

// Sets options.foot_lock, foot_lock_height, foot_lock_root,
// foot_lock_anchor_mean and keep_side_lean from them; a bad value or --no-foot-lock with
// another lock option throws UsageError.
void read_foot_lock_options(const cxxopts::ParseResult& args, TransferOptions& options);

}  // namespace nmd::tools
