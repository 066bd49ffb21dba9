// The model's motion representation (spec "Motion representation"): per frame,
// the local rotation of every rotating joint as a unit quaternion (w, x, y, z),
// D = 4 J, sign-continuous along time; and the way back to BVH channels.
// Dimensions: F frames, J rotating joints, D = 4 J features, C channels.
#pragma once

#include <vector>

#include "nmd/core/types.hpp"
#include "nmd/io/joint_map.hpp"
#include "nmd/io/motion.hpp"

namespace nmd::io {

// What is needed to turn features back into a motion on the original skeleton.
struct FeatureLayout {
  Skeleton skeleton;
  std::vector<int> rotating;            // J joints in feature order (file order)
  int root = -1;                        // first joint whose position channels move, or -1
  std::vector<int> constant_columns;    // channels constant over the whole set
  std::vector<double> constant_values;  // their values
  std::vector<int> static_joints;       // joints with rotation channels, all constant

  // The canonical conventions (feature_convention.hpp); the legacy features
  // have neither: heading_joint -1 and no references (first frame w >= 0).
  int heading_joint = -1;  // feature index k of the root quaternion made heading-free
  Eigen::Vector3d side_axis = Eigen::Vector3d::Zero();  // root-local right -> left hip line
  std::vector<double> sign_reference;  // 4 J: joint k's reference rotation at [4k, 4k+4)

  // The joint roles (joint_map.hpp) as rows of names: given by a map file
  // (--joints) or found automatically; empty means automatic, as for
  // checkpoints written before the map was stored (joints.map).
  JointMapRows joint_map;

  bool canonical() const { return heading_joint >= 0 || !sign_reference.empty(); }

  Index dim() const { return 4 * static_cast<Index>(rotating.size()); }
};

// Detects constant channels over a whole set of motions on one skeleton
// (max - min <= tolerance, in degrees or length units). Joints whose rotation
// channels are all constant are static and left out of the features.
// Throws ValueError for differing skeletons, an empty set, or a moving joint
// with 1 or 2 rotation channels (features need whole Euler triples).
FeatureLayout make_feature_layout(const std::vector<const Motion*>& motions,
                                  double tolerance = 1e-4);

// D x F features (frame f in column f; quaternion of rotating[k] in rows
// 4k..4k+3 as w, x, y, z), sign-continuous, first frame w >= 0.
MatrixD motion_to_features(const Motion& motion, const FeatureLayout& layout);

// The root-local side axis of the skeleton: the joint map's left upper leg
// minus its right upper leg (joint_map.hpp; `map` empty: found by name), in
// the root's frame at the rest values of `row` (a frame row holding the
// constant position channels); without a map, the local translation of the
// first left/right pair of children of the root (mirror_joint_name), first
// minus second in file order. Throws ValueError when neither gives a direction.
Eigen::Vector3d root_side_axis(const Skeleton& skeleton, int root, const double* row,
                               const JointMapRows& map = {});
// The same for a layout's skeleton and root, at its constant channels' values.
Eigen::Vector3d root_side_axis(const FeatureLayout& layout);

// The per-joint reference rotations (4 J, w >= 0 each) of D x N features: the
// principal eigenvector of sum_f q_f q_f^T over the frames, which is the same
// for q and -q (Markley's quaternion average), so any sign the frames have
// gives the same reference.
std::vector<double> sign_references(const MatrixT<float>& frames);

// In place on one take (D x F, sign-continuous legacy features): the root
// quaternion made heading-free (when layout.heading_joint >= 0) and continuous
// again, then every joint's sequence negated when its first frame lies
// outside its reference's hemisphere (when layout has references).
void canonicalize_take(Eigen::Ref<MatrixT<float>> take, const FeatureLayout& layout);

// Features back to a motion on layout.skeleton: quaternions re-normalised and
// converted to each joint's Euler order (the equivalent angles nearest the
// previous frame's, the source's on the first frame); constant channels set to
// their values; every other channel (root trajectory, moving non-root
// positions) copied from `trajectory`'s first F frames, which must exist.
Motion features_to_motion(const MatrixD& features, const FeatureLayout& layout,
                          const Motion& trajectory);

}  // namespace nmd::io
