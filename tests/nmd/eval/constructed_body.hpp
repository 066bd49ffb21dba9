// A constructed body for the grounding and decisive-feature tests: joint_Root
// (rotation only, as Bandai-Namco's fixed root) with children Hips (position
// + rotation) and the given end joints (position channels under the root, so
// their world positions are set directly); Spine and the up-legs hang from
// Hips at fixed offsets. A body facing +Z: its left up-leg at +X.
// Channel columns: root rotation 0..2, Hips 3..8 (position, then Z, X, Y
// rotation), then x, y, z of each end joint in the order given, from 9 on.
#pragma once

#include <initializer_list>

#include "nmd/io/skeleton.hpp"

namespace nmd::test {

inline io::Skeleton constructed_body(std::initializer_list<const char*> end_joints) {
  using io::Channel;
  io::Skeleton s;
  io::Joint root;
  root.name = "joint_Root";
  root.channels = {Channel::Zrotation, Channel::Xrotation, Channel::Yrotation};
  s.add_joint(root);
  io::Joint hips;
  hips.name = "Hips";
  hips.parent = 0;
  hips.channels = {Channel::Xposition, Channel::Yposition, Channel::Zposition,
                   Channel::Zrotation, Channel::Xrotation, Channel::Yrotation};
  const int h = s.add_joint(hips);
  auto fixed = [&](const char* name, Eigen::Vector3d offset) {
    io::Joint j;
    j.name = name;
    j.parent = h;
    j.offset = offset;
    s.add_joint(j);
  };
  fixed("Spine", {0, 10, 0});
  fixed("UpperLeg_L", {10, 0, 0});
  fixed("UpperLeg_R", {-10, 0, 0});
  for (const char* name : end_joints) {
    io::Joint j;
    j.name = name;
    j.parent = 0;
    j.channels = {Channel::Xposition, Channel::Yposition, Channel::Zposition};
    s.add_joint(j);
  }
  return s;
}

}  // namespace nmd::test
