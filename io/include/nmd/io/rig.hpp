// The kinematic rig of a model's rotating joints (what the foot lock,
// nmd/infer/foot_lock.hpp, runs on), derived once here from a feature layout
// and a skeleton: nmd::transfer converts it to infer::RigT for whole-clip
// transfer, and the checkpoint writer (model_data.cpp) stores it so that an
// embedder without BVH files can lock feet (rig.* in checkpoint_schema.hpp).
// io cannot see nmd::infer, so this is a plain struct of the same fields.
// Dimensions: J rotating joints (feature order), L legs.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <vector>

#include "nmd/io/features.hpp"
#include "nmd/io/skeleton.hpp"

namespace nmd::io {

struct RigData {
  std::vector<int> parents;              // J: parent within the rotating joints, -1 for joint 0
  std::vector<Eigen::Vector3d> offsets;  // J: translation in the parent's frame (root's: zero)
  std::vector<Eigen::Quaterniond>
      pre;  // J: fixed rotation of static joints between parent and joint
  Eigen::Quaterniond above_rotation =
      Eigen::Quaterniond::Identity();  // static ancestors of the root
  Eigen::Vector3d above_translation = Eigen::Vector3d::Zero();
  int up = 1;                            // 0 X, 1 Y, 2 Z
  std::vector<std::array<int, 4>> legs;  // L: upper, lower, foot, toe (rotating-joint indices)
  double unit_scale = 1.0;  // length units per centimetre (JointMap::unit_scale of the skeleton)
};

// The rig of layout.rotating on `skeleton` (the layout's joints, hierarchy and
// channels; its own offsets), with the channels that do not rotate a rotating
// joint (constant positions, static joints' rotations, the static ancestors
// of the root) read from `row` (one frame of the skeleton's channels). The
// legs, the up axis and the unit come from the joint map (joint_map.hpp):
// layout.joint_map's rows resolved on `skeleton`, or found by name when the
// layout has none. Throws ValueError when the map cannot be found or a leg
// joint does not rotate.
RigData derive_rig(const FeatureLayout& layout, const Skeleton& skeleton, const double* row);

// The rig at rest on the layout's own skeleton: a row with every position
// channel at its joint's OFFSET and every rotation channel at 0, then the
// layout's constant channels in place. (Set 2's non-root position channels
// are not constant over the set, only within a clip, and equal the OFFSETs to
// 1e-5; a row of zeros there would give bones of zero length.) This is the
// rig a checkpoint stores.
RigData derive_rig(const FeatureLayout& layout);

}  // namespace nmd::io
