// Grounding metrics of a transfer read from its output motion alone (issue 12):
// foot skating and floating on the frames where the content clip's foot is
// planted, facing and pelvis-turn errors against the content clip, pelvis lean
// and sway, and pace. Positions from io::forward_kinematics; "planted" is
// nmd::contacts::label (core/foot_contacts.hpp), never a second definition.
// Units: centimetres (of a Bandai-Namco-sized body: the clip's lengths over
// the joint map's unit_scale), seconds, degrees; Y up. Dimensions: F frames, K = 4 foot joints.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "nmd/core/types.hpp"
#include "nmd/io/joint_map.hpp"
#include "nmd/io/kinematics.hpp"
#include "nmd/io/motion.hpp"

namespace nmd::eval {

// The joints the metrics read, from the joint map (io/joint_map.hpp).
struct GroundingJoints {
  std::array<int, 4> feet{};  // left ankle, left toe, right ankle, right toe
  int up_leg_left = -1, up_leg_right = -1;
  int pelvis = -1;  // the moving root joint, Hips
  int spine = -1;   // the pelvis' child that gives its up direction
};
// From the map's rows on the skeleton (empty rows: found by the naming
// schemes). Throws ValueError naming the missing roles (io::find_joint_map).
// Y up only (the facing and tilt formulas): another up axis throws.
GroundingJoints find_grounding_joints(const io::Skeleton& skeleton,
                                      const io::JointMapRows& map = {});

// The world positions of those joints over a motion (from forward kinematics).
struct GroundingTrack {
  Index frames = 0;
  double frame_time = 1.0 / 30.0;
  std::array<Eigen::Matrix3Xd, 4> feet;  // 3 x F each, in GroundingJoints::feet order
  Eigen::Matrix3Xd up_leg_left, up_leg_right, pelvis, spine;  // 3 x F
  // Length units per centimetre (io::JointMap::unit_scale): the contact
  // thresholds are scaled by it, and lengths are reported in centimetres.
  double unit_scale = 1.0;
};
GroundingTrack grounding_track(const io::Motion& motion, const io::JointMapRows& map = {});
// The same from the motion's forward kinematics already computed (the
// decisive-feature checks read the same pose).
GroundingTrack grounding_track(const io::Motion& motion, const io::Pose& pose,
                               const io::JointMapRows& map = {});

// The metrics of one pair (content clip, style clip, output). NaN where a
// metric is undefined for the pair (no planted frame, a content tilt that
// never varies, a still reference for a pace ratio).
struct GroundingMetrics {
  double skate_planted = 0;      // cm/s, output foot XZ speed on content-planted frames
  double skate_floor = 0;        // cm/s, output foot XZ speed within 2.5 cm of its own floor
  double height_planted = 0;     // cm, output foot height above its floor on content-planted frames
  double heading_error = 0;      // degrees, mean |facing(output) - facing(content)|
  double pelvis_turn_error = 0;  // degrees, |total facing change (output) - (content)|
  double lean_side = 0;          // degrees, mean side tilt (output) - (content)
  double lean_forward = 0;       // degrees, the same forward
  double sway_side = 0;          // std of side tilt (output) / (content)
  double sway_forward = 0;       // the same forward
  double pace_content = 0;       // mean horizontal root speed, output / content clip
  double pace_style = 0;         // output / style clip
};

// The metric names in GroundingMetrics order (for the CSV, JSON and Markdown).
const std::vector<std::string>& grounding_metric_names();
// The metrics as an array in that order.
std::vector<double> grounding_values(const GroundingMetrics& m);

// Output and content are compared on their first min(F) frames; the style clip
// only enters pace_style, by its own mean speed over all its frames. All three
// must have the same frame time.
GroundingMetrics grounding_metrics(const GroundingTrack& content, const GroundingTrack& style,
                                   const GroundingTrack& output);
GroundingMetrics grounding_metrics(const io::Motion& content, const io::Motion& style,
                                   const io::Motion& output);

// Per-frame quantities, exposed for the tests and the figures.
// Facing in radians about +Y, atan2(forward.x, forward.z), where forward =
// up x (right up-leg - left up-leg) projected on the ground.
std::vector<double> facing_angles(const GroundingTrack& track);
// The facing change from frame 0 to frame n-1 in radians, unwrapped: the sum
// of the wrapped frame-to-frame differences (a turn of more than 180 degrees
// is counted whole).
double total_turn(const std::vector<double>& facing, std::size_t n);
// Pelvis tilt from vertical in radians, side (along the hip line, positive
// toward the right up-leg) and forward (along the facing).
void pelvis_tilt(const GroundingTrack& track, std::vector<double>& side,
                 std::vector<double>& forward);

}  // namespace nmd::eval
