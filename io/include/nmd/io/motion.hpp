// A motion: a skeleton, the frame time, and F x C channel values (double, one
// row per frame, columns in the skeleton's channel order, i.e. file order).
#pragma once

#include <Eigen/Core>

#include "nmd/io/skeleton.hpp"

namespace nmd::io {

using FrameMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct Motion {
  Skeleton skeleton;
  double frame_time = 1.0 / 30.0;  // seconds
  FrameMatrix values;              // F x C

  Eigen::Index num_frames() const { return values.rows(); }
  double fps() const { return 1.0 / frame_time; }
  const double* frame(Eigen::Index f) const { return values.data() + f * values.cols(); }
};

}  // namespace nmd::io
