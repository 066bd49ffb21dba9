// A motion written onto another rig of the same topology (`--rig target.bvh`
// of `nmd transfer` and `nmd convert`): the target file's hierarchy, joint
// names, offsets, channel order and frame time, with the rotations carried
// across in world space and the rest-pose differences accounted for.
//
// The maths (rotations are child -> parent, G global, L local, o a joint's
// rest translation in its parent's frame; s source, t target):
//   the joints correspond by position in the hierarchy (same parents), and the
//   joint maps of both (joint_map.hpp) must give the same roles to the same
//   positions, so a rig that is not the same topology is refused by name;
//   per joint j a constant rest correction K_j is chosen so that the target's
//   bones, posed with G^t_j = G^s_j K_j, point where the source's bones do:
//   K_j o^t_c || o^s_c for each child c (End Sites included). One child: the
//   shortest rotation between the two directions; several: the rotation
//   that best maps one set onto the other (Kabsch, weighted by length); no
//   child: K_parent. Then per frame
//     L^t_j = (G^t_parent)^-1 G^s_j K_j,
//   written in the target joint's Euler order (the angles nearest the
//   previous frame's). Positions: the hips and the joints above them take the
//   source's world positions times u = unit^t / unit^s (the joint maps' unit
//   scales, so centimetres become metres), expressed in the target parent's
//   frame; every other position channel holds the target's OFFSET.
// A twist about a single bone does not move any joint, so the positions of
// the target follow the source's exactly when both rigs have the same bone
// directions at rest up to scale (the round trip test), and the twist of a
// rig with other rest directions is the shortest one (no roll is guessed).
// Dimensions: F frames, J joints (the same count on both rigs).
#pragma once

#include <string>

#include "nmd/io/joint_map.hpp"
#include "nmd/io/motion.hpp"

namespace nmd::io {

// `source` (resampled to the target's frame time when it differs) on the
// skeleton of `target` (its frame rows are not read). Throws ValueError
// naming the first joint whose parent differs, a role the two maps place on
// different joints, or a moving target joint with 1 or 2 rotation channels.
Motion retarget(const Motion& source, const Motion& target, const JointMapRows& source_map = {},
                const JointMapRows& target_map = {});

}  // namespace nmd::io
