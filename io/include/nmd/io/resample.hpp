// Resampling a motion to another frame rate. An integer ratio of source to
// target rate (within 0.1%) decimates (Xia's 120 fps -> 30 fps keeps every 4th
// frame); any other ratio interpolates at t_i = i / fps, linearly for position
// channels and by slerp for each joint's rotation.
#pragma once

#include "nmd/io/motion.hpp"

namespace nmd::io {

// The output has frame time 1 / fps (the input unchanged when it is already at
// fps), frames i = 0.. covering the input's duration (F - 1) * frame_time.
Motion resample(const Motion& motion, double fps);

}  // namespace nmd::io
