// The model's motion representation (spec "Motion representation"): per frame,
// the local rotation of every rotating joint as a unit quaternion (w, x, y, z),
// D = 4 J, sign-continuous along time; and the way back to BVH channels.
// Dimensions: F frames, J rotating joints, D = 4 J features, C channels.
#pragma once

#include <vector>

#include "nmd/core/types.hpp"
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

// Features back to a motion on layout.skeleton: quaternions re-normalised and
// converted to each joint's Euler order (the equivalent angles nearest the
// previous frame's, the source's on the first frame); constant channels set to
// their values; every other channel (root trajectory, moving non-root
// positions) copied from `trajectory`'s first F frames, which must exist.
Motion features_to_motion(const MatrixD& features, const FeatureLayout& layout,
                          const Motion& trajectory);

}  // namespace nmd::io
