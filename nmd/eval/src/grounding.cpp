// Grounding metrics from forward kinematics of the output, the content clip and
// the style clip (formulas in grounding.hpp and docs/evaluation.md).
#include "nmd/eval/grounding.hpp"

#include <algorithm>
#include <cmath>

#include "nmd/core/error.hpp"
#include "nmd/core/foot_contacts.hpp"
#include "nmd/io/kinematics.hpp"

namespace nmd::eval {
namespace {

constexpr int kUp = 1;  // Y up
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = 180.0 / kPi;
const double kNaN = std::nan("");

// Rows of one joint out of a Pose: 3 x F.
Eigen::Matrix3Xd joint_positions(const io::Pose& pose, int j) {
  Eigen::Matrix3Xd out(3, pose.frames);
  for (Index f = 0; f < pose.frames; ++f) out.col(f) = pose.position(f, j);
  return out;
}

// Horizontal speed at frame f: contacts::joint_speed (the central difference
// of the contact labels) on the positions with their height set to 0, so the
// result is |p_xz[f+1] - p_xz[f-1]| / (2 dt).
std::vector<double> horizontal_speeds(const Eigen::Matrix3Xd& p, double frame_time) {
  Eigen::Matrix3Xd flat = p;
  flat.row(kUp).setZero();
  std::vector<double> v(static_cast<std::size_t>(p.cols()));
  for (Index f = 0; f < p.cols(); ++f)
    v[static_cast<std::size_t>(f)] = contacts::joint_speed(flat.data(), p.cols(), f, frame_time);
  return v;
}

double mean_of(const std::vector<double>& v, std::size_t n) {
  if (n == 0) return kNaN;
  double s = 0;
  for (std::size_t i = 0; i < n; ++i) s += v[i];
  return s / static_cast<double>(n);
}

// Population standard deviation of the first n values.
double std_of(const std::vector<double>& v, std::size_t n) {
  const double m = mean_of(v, n);
  double s = 0;
  for (std::size_t i = 0; i < n; ++i) s += (v[i] - m) * (v[i] - m);
  return n == 0 ? kNaN : std::sqrt(s / static_cast<double>(n));
}

// a - b wrapped to (-pi, pi].
double angle_diff(double a, double b) {
  return std::remainder(a - b, 2 * kPi);
}

double ratio(double a, double b) {
  return std::abs(b) > 1e-9 && std::isfinite(a) ? a / b : kNaN;
}

// The horizontal unit vector from the left to the right up-leg at frame f
// (zero when the hip line is vertical).
Eigen::Vector3d hip_line(const GroundingTrack& t, Index f) {
  Eigen::Vector3d r = t.up_leg_right.col(f) - t.up_leg_left.col(f);
  r[kUp] = 0;
  const double n = r.norm();
  return n > 1e-12 ? Eigen::Vector3d(r / n) : Eigen::Vector3d::Zero();
}

// forward = up x right = (r.z, 0, -r.x): the right-hand rule about +Y turns
// the left->right line a quarter turn to the front (a body facing +Z has its
// right up-leg at -X).
Eigen::Vector3d forward_of(const Eigen::Vector3d& right) {
  return {right.z(), 0.0, -right.x()};
}

// The metrics' joints from the map: the hips as the pelvis and the first
// spine joint for its up direction.
GroundingJoints grounding_joints(const io::JointMap& map) {
  if (map.up != kUp)
    throw ValueError(cat("grounding metrics: the joint map's up axis is ", "xyz"[map.up],
                         "; the metrics assume Y up"));
  GroundingJoints g;
  g.feet = {map.legs[0].foot, map.legs[0].toe, map.legs[1].foot, map.legs[1].toe};
  g.up_leg_left = map.legs[0].upper;
  g.up_leg_right = map.legs[1].upper;
  g.pelvis = map.hips;
  g.spine = map.spine.front();
  return g;
}

}  // namespace

GroundingJoints find_grounding_joints(const io::Skeleton& s, const io::JointMapRows& rows) {
  return grounding_joints(io::joint_map_for(s, rows));
}

GroundingTrack grounding_track(const io::Motion& motion, const io::JointMapRows& rows) {
  return grounding_track(motion, io::forward_kinematics(motion), rows);
}

GroundingTrack grounding_track(const io::Motion& motion, const io::Pose& pose,
                               const io::JointMapRows& rows) {
  const io::JointMap map = io::joint_map_for(motion.skeleton, rows);
  const GroundingJoints g = grounding_joints(map);
  GroundingTrack t;
  t.frames = pose.frames;
  t.frame_time = motion.frame_time;
  for (int k = 0; k < 4; ++k)
    t.feet[static_cast<std::size_t>(k)] =
        joint_positions(pose, g.feet[static_cast<std::size_t>(k)]);
  t.up_leg_left = joint_positions(pose, g.up_leg_left);
  t.up_leg_right = joint_positions(pose, g.up_leg_right);
  t.pelvis = joint_positions(pose, g.pelvis);
  t.spine = joint_positions(pose, g.spine);
  t.unit_scale = map.unit_scale;
  return t;
}

const std::vector<std::string>& grounding_metric_names() {
  static const std::vector<std::string> names = {
      "skate_planted",     "skate_floor",  "height_planted", "heading_error",
      "pelvis_turn_error", "lean_side",    "lean_forward",   "sway_side",
      "sway_forward",      "pace_content", "pace_style"};
  return names;
}

std::vector<double> grounding_values(const GroundingMetrics& m) {
  return {m.skate_planted,     m.skate_floor,  m.height_planted, m.heading_error,
          m.pelvis_turn_error, m.lean_side,    m.lean_forward,   m.sway_side,
          m.sway_forward,      m.pace_content, m.pace_style};
}

double total_turn(const std::vector<double>& facing, std::size_t n) {
  double t = 0;
  for (std::size_t f = 1; f < std::min(n, facing.size()); ++f)
    t += angle_diff(facing[f], facing[f - 1]);
  return t;
}

std::vector<double> facing_angles(const GroundingTrack& t) {
  std::vector<double> a(static_cast<std::size_t>(t.frames));
  for (Index f = 0; f < t.frames; ++f) {
    const Eigen::Vector3d fw = forward_of(hip_line(t, f));
    a[static_cast<std::size_t>(f)] = std::atan2(fw.x(), fw.z());
  }
  return a;
}

void pelvis_tilt(const GroundingTrack& t, std::vector<double>& side, std::vector<double>& forward) {
  side.assign(static_cast<std::size_t>(t.frames), 0.0);
  forward.assign(static_cast<std::size_t>(t.frames), 0.0);
  for (Index f = 0; f < t.frames; ++f) {
    const Eigen::Vector3d up =
        t.spine.col(f) - t.pelvis.col(f);  // the Hips->Spine offset in the world
    const Eigen::Vector3d right = hip_line(t, f);
    // The tilt's two components: the angle of `up` from +Y within the vertical
    // plane through the hip line (side) and through the facing (forward).
    side[static_cast<std::size_t>(f)] = std::atan2(up.dot(right), up[kUp]);
    forward[static_cast<std::size_t>(f)] = std::atan2(up.dot(forward_of(right)), up[kUp]);
  }
}

GroundingMetrics grounding_metrics(const GroundingTrack& content, const GroundingTrack& style,
                                   const GroundingTrack& output) {
  for (const GroundingTrack* t : {&style, &output})
    if (std::abs(t->frame_time - content.frame_time) >
        1e-4 * content.frame_time)  // 0.0333333 vs 1/30
      throw ValueError(cat("grounding metrics: frame times ", content.frame_time, " s (content), ",
                           style.frame_time, " s (style), ", output.frame_time,
                           " s (output) differ"));
  if (content.frames < 1 || output.frames < 1 || style.frames < 1)
    throw ValueError("grounding metrics: an empty clip");
  const std::size_t n = static_cast<std::size_t>(std::min(content.frames, output.frames));
  const double dt = content.frame_time;
  // The one definition of planted, in the content clip's units; lengths are
  // reported in centimetres (over unit_scale, the same for the three clips of
  // one skeleton).
  const double unit = content.unit_scale;
  contacts::Thresholds th;
  th.height *= unit;
  th.speed *= unit;
  GroundingMetrics m;

  // Feet: pooled over the four joints and their frames.
  double skate_p = 0, height_p = 0, skate_f = 0;
  std::size_t planted = 0, near_floor = 0;
  std::vector<unsigned char> contact(static_cast<std::size_t>(content.frames));
  for (std::size_t k = 0; k < 4; ++k) {
    const Eigen::Matrix3Xd& pc = content.feet[k];
    const Eigen::Matrix3Xd& po = output.feet[k];
    contacts::label(pc.data(), pc.cols(), kUp, dt, th, contact.data());
    const std::vector<double> vo = horizontal_speeds(po, dt);
    const double floor_o = contacts::floor_height(po.data(), po.cols(), kUp);
    for (std::size_t f = 0; f < n; ++f)
      if (contact[f]) {
        skate_p += vo[f];
        height_p += po(kUp, static_cast<Index>(f)) - floor_o;
        ++planted;
      }
    for (Index f = 0; f < po.cols(); ++f)  // the output's own floor contacts, by height alone
      if (po(kUp, f) - floor_o <= th.height) {
        skate_f += vo[static_cast<std::size_t>(f)];
        ++near_floor;
      }
  }
  m.skate_planted = planted ? skate_p / static_cast<double>(planted) / unit : kNaN;
  m.height_planted = planted ? height_p / static_cast<double>(planted) / unit : kNaN;
  m.skate_floor = near_floor ? skate_f / static_cast<double>(near_floor) / unit : kNaN;

  // Facing: mean |wrap(facing_o - facing_c)|, and the difference of the total turns.
  const std::vector<double> fc = facing_angles(content), fo = facing_angles(output);
  double heading = 0;
  for (std::size_t f = 0; f < n; ++f) heading += std::abs(angle_diff(fo[f], fc[f]));
  m.heading_error = kDeg * heading / static_cast<double>(n);
  m.pelvis_turn_error = kDeg * std::abs(total_turn(fo, n) - total_turn(fc, n));

  // Lean: difference of mean tilts; sway: ratio of their (population) stds.
  std::vector<double> sc, fwc, so, fwo;
  pelvis_tilt(content, sc, fwc);
  pelvis_tilt(output, so, fwo);
  m.lean_side = kDeg * (mean_of(so, n) - mean_of(sc, n));
  m.lean_forward = kDeg * (mean_of(fwo, n) - mean_of(fwc, n));
  auto sway = [&](const std::vector<double>& o, const std::vector<double>& c) {
    const double sd_c = std_of(c, n);
    return sd_c > 1e-6 ? std_of(o, n) / sd_c : kNaN;  // a content tilt that never varies: no ratio
  };
  m.sway_side = sway(so, sc);
  m.sway_forward = sway(fwo, fwc);

  // Pace: mean horizontal pelvis speed.
  const std::vector<double> rc = horizontal_speeds(content.pelvis, dt);
  const std::vector<double> ro = horizontal_speeds(output.pelvis, dt);
  const std::vector<double> rs = horizontal_speeds(style.pelvis, dt);
  m.pace_content = ratio(mean_of(ro, n), mean_of(rc, n));
  m.pace_style = ratio(mean_of(ro, ro.size()), mean_of(rs, rs.size()));
  return m;
}

GroundingMetrics grounding_metrics(const io::Motion& content, const io::Motion& style,
                                   const io::Motion& output) {
  return grounding_metrics(grounding_track(content), grounding_track(style),
                           grounding_track(output));
}

}  // namespace nmd::eval
