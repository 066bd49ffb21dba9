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

  // The grounded channels (docs/grounding.md, "Root and contact channels"),
  // rows after the 4 J quaternions: with root_channels, kRootChannels rows of
  // the root in its facing frame (yaw rate, planar velocity x and z, height),
  // then one 0/1 row per contact joint (planted: contacts::label). Neither in
  // the legacy or canonical features before them: dim() is then 4 J.
  bool root_channels = false;
  std::vector<int> contact_joints;  // skeleton joints: each leg's foot, then its toe

  bool canonical() const { return heading_joint >= 0 || !sign_reference.empty(); }

  // The quaternion rows, 4 J.
  Index rotation_dim() const { return 4 * static_cast<Index>(rotating.size()); }
  // The first root channel's row and the first contact channel's row.
  Index root_row() const { return rotation_dim(); }
  Index contact_row() const { return rotation_dim() + (root_channels ? kRootChannels : 0); }
  Index contact_dim() const { return static_cast<Index>(contact_joints.size()); }
  // Every channel the model reads and writes.
  Index dim() const { return contact_row() + contact_dim(); }

  static constexpr Index kRootChannels = 4;
};

// Detects constant channels over a whole set of motions on one skeleton
// (max - min <= tolerance, in degrees or length units). Joints whose rotation
// channels are all constant are static and left out of the features.
// Throws ValueError for differing skeletons, an empty set, or a moving joint
// with 1 or 2 rotation channels (features need whole Euler triples).
FeatureLayout make_feature_layout(const std::vector<const Motion*>& motions,
                                  double tolerance = 1e-4);

// 4 J x F features (frame f in column f; quaternion of rotating[k] in rows
// 4k..4k+3 as w, x, y, z), sign-continuous, first frame w >= 0. The grounded
// channels are grounded_channels' (a layout with them has dim() > 4 J).
MatrixD motion_to_features(const Motion& motion, const FeatureLayout& layout);

// The grounded channels of a motion (docs/grounding.md), (dim() - 4 J) x F,
// frame f in column f, dt = motion.frame_time, Y up:
//  - with layout.root_channels, from the root joint's world rotation q_f and
//    position p_f (forward kinematics), psi_f = facing_yaw(q_f, side_axis):
//      yaw rate   wrap(psi_{f+1} - psi_f) / dt     (radians per second)
//      velocity   R_y(-psi_f) (p_{f+1} - p_f) / dt, its x and z (facing frame)
//      height     p_f's y
//    the last frame repeating the one before (forward differences); so that
//    integrate_root (feature_convention.hpp) gives the path back exactly;
//  - one row per layout.contact_joints: contacts::label of the joint's world
//    position (thresholds times the joint map's unit_scale), 1 planted, 0 not.
// Throws ValueError for a layout without a heading joint and root channels.
MatrixD grounded_channels(const Motion& motion, const FeatureLayout& layout);

// The contact joints of a skeleton: each leg's foot and toe (joint_map.hpp,
// `map` empty: found by name; a leg without a toe gives its foot only).
std::vector<int> contact_joints(const Skeleton& skeleton, const JointMapRows& map = {});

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

// Features back to a motion on layout.skeleton (rows: 4 J, or dim(), whose
// grounded channels are not read here): quaternions re-normalised and
// converted to each joint's Euler order (the equivalent angles nearest the
// previous frame's, the source's on the first frame); constant channels set to
// their values; every other channel (root trajectory, moving non-root
// positions) copied from `trajectory`'s first F frames, which must exist.
Motion features_to_motion(const MatrixD& features, const FeatureLayout& layout,
                          const Motion& trajectory);

}  // namespace nmd::io
