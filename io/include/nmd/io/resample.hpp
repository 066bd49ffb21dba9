// Resampling a motion to another frame rate. An integer ratio of source to
// target rate (within 0.1%) decimates (Xia's 120 fps -> 30 fps keeps every 4th
// frame); any other ratio interpolates at t_i = i / fps, linearly for position
// channels and by slerp for each joint's rotation.
#pragma once

#include "nmd/io/motion.hpp"

namespace nmd::io {

// Bounds that keep a crafted rate or frame time from asking for unbounded
// memory: at most 10,000 fps, and at most 2^22 output frames (39 hours at
// 30 fps; the longest take of set 2 is 1,450 frames).
inline constexpr double kMaxFps = 10000.0;
inline constexpr long kMaxResampledFrames = 1L << 22;

// The output has frame time 1 / fps (the input unchanged when it is already at
// fps), frames i = 0.. covering the input's duration (F - 1) * frame_time.
// Throws ValueError for a target or source rate outside (0, kMaxFps] or an
// output longer than kMaxResampledFrames.
Motion resample(const Motion& motion, double fps);

}  // namespace nmd::io
