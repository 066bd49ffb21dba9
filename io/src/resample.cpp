// Frame-rate conversion: decimation for integer ratios, interpolation otherwise.
#include "nmd/io/resample.hpp"

#include <algorithm>
#include <cmath>

#include "nmd/core/error.hpp"
#include "nmd/io/kinematics.hpp"

namespace nmd::io {
namespace {

// Frame (s0 + u) between rows f0 and f0 + 1 of `in`, written to `out`.
void interpolate_frame(const Skeleton& sk, const double* a, const double* b, double u,
                       double* out) {
  for (const Joint& joint : sk.joints()) {
    for (int col : joint.position_column)
      if (col >= 0) out[col] = (1.0 - u) * a[col] + u * b[col];
    if (joint.num_rotations == 3) {
      const Eigen::Quaterniond q = slerp(local_rotation(joint, a), local_rotation(joint, b), u);
      Eigen::Vector3d near;
      for (int r = 0; r < 3; ++r) {
        const int col = joint.rotation_column[static_cast<std::size_t>(r)];
        near[r] = (1.0 - u) * a[col] + u * b[col];
      }
      const Eigen::Vector3d e = quat_to_euler_near(q, joint.euler_order(), near);
      for (int r = 0; r < 3; ++r) out[joint.rotation_column[static_cast<std::size_t>(r)]] = e[r];
    } else {
      // One or two rotation channels: rotations about fixed axes, interpolated
      // angle by angle.
      for (int r = 0; r < joint.num_rotations; ++r) {
        const int col = joint.rotation_column[static_cast<std::size_t>(r)];
        out[col] = (1.0 - u) * a[col] + u * b[col];
      }
    }
  }
}

}  // namespace

Motion resample(const Motion& motion, double fps) {
  if (!(fps > 0.0) || !(fps <= kMaxFps))
    throw ValueError(cat("resample: frame rate ", fps, " is outside (0, ", kMaxFps, "]"));
  // The source's rate too: a frame time of 1e-95 s (the BVH reader takes any
  // in (0, 1]) made the decimation step below a double out of the range of
  // Index (undefined behaviour; fuzz_transfer found it).
  if (!(motion.fps() > 0.0) || !(motion.fps() <= kMaxFps))
    throw ValueError(cat("resample: the source frame rate ", motion.fps(), " is outside (0, ",
                         kMaxFps, "] (frame time ", motion.frame_time, " s)"));
  const double ratio = motion.fps() / fps;  // source frames per output frame
  if (std::abs(ratio - 1.0) <= 1e-3) return motion;
  const Index F = motion.num_frames();
  const Index C = motion.values.cols();
  Motion out;
  out.skeleton = motion.skeleton;
  out.frame_time = 1.0 / fps;
  const double k = std::round(ratio);
  if (k >= 2.0 && std::abs(ratio - k) <= 1e-3 * ratio) {
    // A step beyond the clip keeps its first frame (and stays an Index).
    const Index step = k >= static_cast<double>(std::max<Index>(F, 1)) ? std::max<Index>(F, 1)
                                                                       : static_cast<Index>(k);
    const Index n = F == 0 ? 0 : (F - 1) / step + 1;
    out.values.resize(n, C);
    for (Index i = 0; i < n; ++i) out.values.row(i) = motion.values.row(i * step);
    return out;
  }
  // Output frame i sits at time i / fps; keep those within the source's span.
  const double duration = F == 0 ? -1.0 : static_cast<double>(F - 1) * motion.frame_time;
  const double count = F == 0 ? 0.0 : std::floor(duration * fps + 1e-9) + 1.0;
  if (count > static_cast<double>(kMaxResampledFrames))
    throw ValueError(cat("resample: ", F, " frames at ", motion.fps(), " fps would give ",
                         static_cast<long long>(count), " frames at ", fps, " fps, more than ",
                         kMaxResampledFrames));
  const Index n = static_cast<Index>(count);
  out.values.resize(n, C);
  for (Index i = 0; i < n; ++i) {
    const double s = static_cast<double>(i) * ratio;  // position in source frames
    Index f0 = static_cast<Index>(std::floor(s));
    if (f0 >= F - 1) f0 = std::max<Index>(F - 2, 0);
    if (F == 1) {
      out.values.row(i) = motion.values.row(0);
      continue;
    }
    const double u = std::min(std::max(s - static_cast<double>(f0), 0.0), 1.0);
    interpolate_frame(motion.skeleton, motion.frame(f0), motion.frame(f0 + 1), u,
                      out.values.data() + i * C);
  }
  return out;
}

}  // namespace nmd::io
