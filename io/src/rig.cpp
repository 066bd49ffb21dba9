// The rig of a model's rotating joints (rig.hpp): the one derivation, used by
// nmd::transfer's make_rig and by the checkpoint writer; the legs from the
// joint map (joint_map.hpp).
#include "nmd/io/rig.hpp"

#include <string>

#include "nmd/core/error.hpp"
#include "nmd/io/joint_map.hpp"
#include "nmd/io/kinematics.hpp"

namespace nmd::io {
namespace {

// A rigid transform x -> R x + t.
struct Rigid {
  Eigen::Quaterniond r = Eigen::Quaterniond::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
};

}  // namespace

RigData derive_rig(const FeatureLayout& layout, const Skeleton& skeleton, const double* row) {
  const int J = static_cast<int>(layout.rotating.size());
  if (J < 1) throw ValueError("make_rig: the layout has no rotating joints");
  std::vector<int> index(static_cast<std::size_t>(skeleton.num_joints()), -1);  // skeleton -> rig
  for (int k = 0; k < J; ++k) {
    const int j = layout.rotating[static_cast<std::size_t>(k)];
    if (j < 0 || j >= skeleton.num_joints())
      throw ValueError(cat("make_rig: rotating joint ", j, " is not in the skeleton"));
    index[static_cast<std::size_t>(j)] = k;
  }
  RigData rig;
  const JointMap map = joint_map_for(skeleton, layout.joint_map);
  rig.up = map.up;
  rig.unit_scale = map.unit_scale;
  rig.parents.resize(static_cast<std::size_t>(J));
  rig.offsets.resize(static_cast<std::size_t>(J));
  rig.pre.resize(static_cast<std::size_t>(J));
  for (int k = 0; k < J; ++k) {
    const int j = layout.rotating[static_cast<std::size_t>(k)];
    const Joint& joint = skeleton.joint(j);
    // The static joints between the nearest rotating ancestor p and j compose
    // to one rigid transform M = T_s1 ... T_sm (s1 nearest p), T_s(x) =
    // R_s x + t_s with R_s, t_s the static joint's local rotation and
    // translation: j's offset in p's frame is M(t_j) and pre_j = R_s1 ... R_sm.
    Rigid m;
    int p = joint.parent;
    while (p >= 0 && index[static_cast<std::size_t>(p)] < 0) {
      const Joint& s = skeleton.joint(p);
      const Eigen::Quaterniond r = local_rotation(s, row);
      const Eigen::Vector3d t = local_translation(s, row);
      m.t = r * m.t + t;  // T_s o M
      m.r = r * m.r;
      p = s.parent;
    }
    const std::size_t kk = static_cast<std::size_t>(k);
    if (p < 0) {
      if (k != 0)
        throw ValueError(cat("make_rig: rotating joint '", joint.name,
                             "' has no rotating ancestor but is not the first"));
      rig.parents[kk] = -1;
      rig.above_rotation = m.r;
      rig.above_translation = m.t;
      rig.pre[kk] = Eigen::Quaterniond::Identity();
      rig.offsets[kk] = Eigen::Vector3d::Zero();
    } else {
      rig.parents[kk] = index[static_cast<std::size_t>(p)];
      rig.pre[kk] = m.r;
      rig.offsets[kk] = m.r * local_translation(joint, row) + m.t;
    }
  }
  for (const LegJoints& leg : map.legs) {
    std::array<int, 4> chain{};
    const int joints[4] = {leg.upper, leg.lower, leg.foot, leg.toe};
    for (std::size_t i = 0; i < 4; ++i) {
      if (joints[i] < 0)
        throw ValueError(cat("make_rig: the joint map has no lower leg above '",
                             skeleton.joint(leg.foot).name, "' (the foot lock needs the knee)"));
      chain[i] = index[static_cast<std::size_t>(joints[i])];
      if (chain[i] < 0)
        throw ValueError(
            cat("make_rig: leg joint '", skeleton.joint(joints[i]).name, "' does not rotate"));
    }
    rig.legs.push_back(chain);
  }
  return rig;
}

RigData derive_rig(const FeatureLayout& layout) {
  const Skeleton& sk = layout.skeleton;
  std::vector<double> row(static_cast<std::size_t>(sk.num_channels()), 0.0);
  for (int j = 0; j < sk.num_joints(); ++j) {
    const Joint& joint = sk.joint(j);
    for (std::size_t a = 0; a < 3; ++a)
      if (joint.position_column[a] >= 0)
        row[static_cast<std::size_t>(joint.position_column[a])] =
            joint.offset[static_cast<Index>(a)];
  }
  for (std::size_t i = 0; i < layout.constant_columns.size(); ++i)
    row[static_cast<std::size_t>(layout.constant_columns[i])] = layout.constant_values[i];
  return derive_rig(layout, sk, row.data());
}

}  // namespace nmd::io
