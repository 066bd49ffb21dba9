// Forward kinematics: global joint rotations and positions per frame from a
// motion (root translation + offsets + local rotations).
// Dimensions: F frames, J joints.
#pragma once

#include <Eigen/Geometry>
#include <vector>

#include "nmd/io/motion.hpp"

namespace nmd::io {

// A joint's local rotation (child -> parent frame) from one frame row: the
// product of its rotation channels in channel order (identity without any).
Eigen::Quaterniond local_rotation(const Joint& joint, const double* row);
// A joint's local translation: OFFSET, with components that have a position
// channel replaced by the channel value.
Eigen::Vector3d local_translation(const Joint& joint, const double* row);

struct Pose {
  Eigen::Index frames = 0;
  int joints = 0;
  Eigen::Matrix3Xd positions;                 // 3 x (F*J), column f*J + j
  std::vector<Eigen::Quaterniond> rotations;  // F*J global rotations

  Eigen::Vector3d position(Eigen::Index f, int j) const { return positions.col(f * joints + j); }
  const Eigen::Quaterniond& rotation(Eigen::Index f, int j) const {
    return rotations[static_cast<std::size_t>(f * joints + j)];
  }
};

Pose forward_kinematics(const Motion& motion);

// The size of a skeleton: the diagonal of the bounding box of its non-root
// joints and End Sites placed by the rest offsets alone.
double skeleton_size(const Skeleton& skeleton);

}  // namespace nmd::io
