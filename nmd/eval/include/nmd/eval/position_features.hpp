// What the second content judge sees of a motion (issue 13): joint positions
// from forward kinematics in the pelvis' facing frame, frame by frame, so it
// cannot read the world path or the world heading, plus the root's planar
// velocity in that frame and the facing's turn rate. Positions are relative to
// the pelvis' ground point (its height is kept); facing as grounding.hpp
// defines it (about +Y, from the hip line). Units: the motion's lengths,
// seconds, radians. Y up.
// Dimensions: J judged joints, P = 3 J + 3 features, F frames.
#pragma once

#include <string>
#include <vector>

#include "nmd/core/types.hpp"
#include "nmd/io/kinematics.hpp"
#include "nmd/io/motion.hpp"

namespace nmd::eval {

// Names the features' layout in a classifier file (bumped when it changes).
inline constexpr const char* kPositionFeatures = "facing-frame-positions-1";

// P for J joints.
inline Index position_feature_dim(Index joints) {
  return 3 * joints + 3;
}

// P x F: for every joint of `joints` (found by name; ValueError naming a
// missing one) rows 3j..3j+2 its position minus the pelvis' ground point
// (x, z of the pelvis; y = 0), turned by minus the facing (facing forward is
// +Z, the left up-leg +X); then, in the slots of one more joint, the pelvis'
// velocity on the ground in that frame (rows 3J and 3J+2, x and z, per second;
// forward difference, the last frame repeating the one before) and the
// facing's rate of turn (row 3J+1, radians per second, wrapped, the same
// differences). A clip of one frame has zero velocities.
Matrix position_features(const io::Motion& motion, const std::vector<std::string>& joints);
// The same from the motion's forward kinematics already computed.
Matrix position_features(const io::Motion& motion, const io::Pose& pose,
                         const std::vector<std::string>& joints);

}  // namespace nmd::eval
