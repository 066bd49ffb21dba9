// Forward kinematics over a whole motion. Dimensions: F frames, J joints.
#include "nmd/io/kinematics.hpp"

#include "nmd/core/error.hpp"

namespace nmd::io {

Eigen::Quaterniond local_rotation(const Joint& joint, const double* row) {
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  for (int r = 0; r < joint.num_rotations; ++r)
    q = q * axis_rotation(joint.rotation_axis[static_cast<std::size_t>(r)],
                          row[joint.rotation_column[static_cast<std::size_t>(r)]]);
  return q;
}

Eigen::Vector3d local_translation(const Joint& joint, const double* row) {
  Eigen::Vector3d t = joint.offset;
  for (int a = 0; a < 3; ++a)
    if (joint.position_column[static_cast<std::size_t>(a)] >= 0)
      t[a] = row[joint.position_column[static_cast<std::size_t>(a)]];
  return t;
}

Pose forward_kinematics(const Motion& motion) {
  const Skeleton& sk = motion.skeleton;
  if (motion.values.cols() != sk.num_channels())
    throw ShapeError(cat("forward_kinematics: values are ", shape_str(motion.values),
                         " but the skeleton has ", sk.num_channels(), " channels"));
  Pose pose;
  pose.frames = motion.num_frames();
  pose.joints = sk.num_joints();
  const Index J = pose.joints;
  pose.positions.resize(3, pose.frames * J);
  pose.rotations.resize(static_cast<std::size_t>(pose.frames * J));
  for (Index f = 0; f < pose.frames; ++f) {
    const double* row = motion.frame(f);
    for (int j = 0; j < sk.num_joints(); ++j) {
      const Joint& joint = sk.joint(j);
      const Eigen::Quaterniond lr = local_rotation(joint, row);
      const Eigen::Vector3d lt = local_translation(joint, row);
      const std::size_t k = static_cast<std::size_t>(f * J + j);
      if (joint.parent < 0) {
        pose.rotations[k] = lr;
        pose.positions.col(f * J + j) = lt;
      } else {
        // p_j = p_parent + G_parent t_j; G_j = G_parent L_j.
        const std::size_t kp = static_cast<std::size_t>(f * J + joint.parent);
        pose.rotations[k] = pose.rotations[kp] * lr;
        pose.positions.col(f * J + j) =
            pose.positions.col(f * J + joint.parent) + pose.rotations[kp] * lt;
      }
    }
  }
  return pose;
}

double skeleton_size(const Skeleton& skeleton) {
  if (skeleton.num_joints() == 0) return 0.0;
  std::vector<Eigen::Vector3d> p(static_cast<std::size_t>(skeleton.num_joints()));
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    const Joint& joint = skeleton.joint(j);
    const std::size_t k = static_cast<std::size_t>(j);
    p[k] = joint.offset +
           (joint.parent < 0 ? Eigen::Vector3d::Zero() : p[static_cast<std::size_t>(joint.parent)]);
    // Roots are left out of the box: a dummy root at the origin (Bandai-Namco's
    // joint_Root) would otherwise stretch it by the offset to the hips.
    if (joint.parent >= 0 || skeleton.num_joints() == 1) {
      lo = lo.cwiseMin(p[k]);
      hi = hi.cwiseMax(p[k]);
    }
    for (const Eigen::Vector3d& e : joint.end_sites) {
      lo = lo.cwiseMin(p[k] + e);
      hi = hi.cwiseMax(p[k] + e);
    }
  }
  return (hi - lo).norm();
}

}  // namespace nmd::io
