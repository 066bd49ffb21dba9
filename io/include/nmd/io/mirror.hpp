// Mirroring: left/right joint pairing by name, reflection of a motion across
// the character's sagittal plane, and mirrored labels.
//
// The reflection: each joint j has a local mirror A_j (a signed permutation
// with det -1) relating its frame to its counterpart j', the world has W (a
// reflection of one horizontal axis). The mirrored motion has local rotations
// L'_j' = A_parent(j) L_j A_j^T and translations t'_j' = A_parent(j) t_j, so its
// global positions are W times the original ones. A_j is constrained by the
// rest offsets (A_j o_c = o_c' for each child c) and, where offsets leave a
// choice (twist about a bone, leaf joints), chosen from reference poses: the
// rotation that best maps the joint's frame to its counterpart's in the pose
// reflected across the plane through the paired joints. This handles
// skeletons whose joint frames follow the bones (Bandai-Namco, Maya-style) as
// well as world-aligned ones (CMU).
#pragma once

#include <Eigen/Core>
#include <string>
#include <string_view>
#include <vector>

#include "nmd/io/motion.hpp"

namespace nmd::io {

// The counterpart name of a joint by the naming rules (suffix _L/_R, .L/.R,
// _l/_r; prefix or infix Left/Right, left/right; prefix L/R before an upper-case
// letter as in CMU's LHipJoint), or the name itself when it has no side.
std::string mirror_joint_name(std::string_view name);

// Counterpart index of every joint (itself when unpaired). Throws ValueError
// when pairs do not mirror the hierarchy (parents must be counterparts).
std::vector<int> mirror_pairs(const Skeleton& skeleton);

// A label with left and right swapped: "wave-left-hand" -> "wave-right-hand",
// "walk-turn-left" -> "walk-turn-right"; case-preserving, whole words only.
std::string mirror_label(std::string_view label);

struct MirrorMap {
  std::vector<int> counterpart;        // J
  std::vector<Eigen::Matrix3d> local;  // J local mirrors A_j
  int lateral_axis = 0;                // world axis reflected (0, 1, 2)
  Eigen::Matrix3d world() const;
};

// Builds the map for `skeleton`. `reference` motions (on that skeleton) choose
// what the offsets leave open; lateral_axis -1 detects the world lateral axis
// from the paired joints' positions in the reference poses (else 0 = X,
// 1 = Y, 2 = Z). Throws ValueError when a pair's channels differ.
MirrorMap make_mirror_map(const Skeleton& skeleton, const std::vector<const Motion*>& reference,
                          int lateral_axis = -1);

Motion mirror(const Motion& motion, const MirrorMap& map);
// The map built from the motion itself.
Motion mirror(const Motion& motion);

}  // namespace nmd::io
