// The foot lock's command-line options (foot_lock_options.hpp).
#include "foot_lock_options.hpp"

#include <string>

#include "nmd/core/error.hpp"

namespace nmd::tools {
namespace {

// A stream's delay is a few windows at most; more is a typing error.
constexpr long kMaxLockLookahead = 1000;

}  // namespace

void add_foot_lock_options(cxxopts::Options& options) {
  options.add_options("foot lock")(
      "no-foot-lock",
      "keep the decoded legs as they are (the feet are pinned where the content clip plants "
      "them by default)")(
      "foot-lock-planar",
      "pin the feet horizontally only, keeping their decoded height above the ground (more of "
      "the style's leg posture, feet less exactly on the ground)")(
      "foot-lock-root",
      "the root's height under the lock: 'lowered' (moved down or up by the decoded feet's "
      "float over the content's planted height, so the lock grounds the feet without "
      "straightening the decoded legs) or 'content' (the content clip's)",
      cxxopts::value<std::string>()->default_value("lowered"))(
      "foot-lock-anchor",
      "where a stance is pinned: 'mean' (where it moves the decoded foot least over the "
      "stance) or 'landing' (where the decoded foot lands)",
      cxxopts::value<std::string>()->default_value("mean"))(
      "foot-lock-stream",
      "lock as a stream does, frame by frame with N content frames of lookahead (a stream's "
      "delay) and no future output frames; 0: the whole-clip lock",
      cxxopts::value<long>()->default_value("0"))(
      "side-lean",
      "the pelvis' mean sideways lean: 'content' (the content clip's, the whole body turned "
      "about the root's forward axis before the lock), 'pelvis' (the content clip's, the pelvis "
      "alone turned: the spine and upper legs keep their world rotations) or 'model' (as "
      "decoded)",
      cxxopts::value<std::string>()->default_value("model"));
}

void read_foot_lock_options(const cxxopts::ParseResult& a, TransferOptions& options) {
  const std::string root = a["foot-lock-root"].as<std::string>();
  if (root != "lowered" && root != "content")
    throw UsageError(cat("--foot-lock-root must be 'lowered' or 'content', got '", root, "'"));
  const std::string anchor = a["foot-lock-anchor"].as<std::string>();
  if (anchor != "mean" && anchor != "landing")
    throw UsageError(cat("--foot-lock-anchor must be 'mean' or 'landing', got '", anchor, "'"));
  const std::string lean = a["side-lean"].as<std::string>();
  if (lean != "content" && lean != "pelvis" && lean != "model")
    throw UsageError(cat("--side-lean must be 'content', 'pelvis' or 'model', got '", lean, "'"));
  options.keep_side_lean = lean != "model";
  options.side_lean_pelvis_only = lean == "pelvis";
  options.foot_lock = a.count("no-foot-lock") == 0;
  options.foot_lock_height = a.count("foot-lock-planar") == 0;
  options.foot_lock_root = root == "lowered";
  options.foot_lock_anchor_mean = anchor == "mean";
  const long stream = a["foot-lock-stream"].as<long>();
  if (stream < 0 || stream > kMaxLockLookahead)
    throw UsageError(cat("--foot-lock-stream must be a lookahead of 0 to ", kMaxLockLookahead,
                         " frames, got ", stream));
  options.foot_lock_stream = stream;
  if (stream > 0 && a.count("foot-lock-anchor"))
    throw UsageError(
        "--foot-lock-stream anchors each stance from the content's hip path, as a stream does: "
        "it excludes --foot-lock-anchor");
  if (!options.foot_lock)
    for (const char* other :
         {"foot-lock-planar", "foot-lock-root", "foot-lock-anchor", "foot-lock-stream"})
      if (a.count(other))
        throw UsageError(cat("--no-foot-lock and --", other, " exclude each other"));
}

}  // namespace nmd::tools
