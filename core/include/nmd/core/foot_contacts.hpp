// Foot contact labels from joint positions: a foot joint is planted on a frame
// when it is near its floor and nearly still. One definition for the training
// labels, the foot lock after decoding and the skating metrics of `nmd eval`,
// so that "planted" means the same thing everywhere.
//
// Thresholds (Bandai-Namco set 2, centimetres, 30 fps; docs/grounding.md):
// within 2.5 cm of the floor and slower than 15 cm/s. On set 2's walks the
// mocap's own planted feet move at about 5 cm/s and stand 0.4 cm above their
// floor, so both thresholds sit well above the noise of a planted foot and
// well below a swinging one (over 100 cm/s).
//
// The floor of a joint is its lowest height over the clip: the ankle's floor
// is the ankle height of a planted foot, the toe's the toe's, so one height
// threshold serves every foot joint without a per-joint calibration.
// Dimensions: F frames.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace nmd::contacts {

struct Thresholds {
  double height = 2.5;  // above the joint's floor, in the clip's length unit
  double speed = 15.0;  // length units per second
};

// The speed of a joint at frame f, from positions xyz (frame f at p + 3 f):
// the central difference |p[f+1] - p[f-1]| / (2 dt), one-sided at the ends;
// 0 for a one-frame clip.
template <class S>
double joint_speed(const S* p, std::ptrdiff_t frames, std::ptrdiff_t f, double frame_time) {
  if (frames < 2) return 0.0;
  const std::ptrdiff_t a = f > 0 ? f - 1 : 0;
  const std::ptrdiff_t b = f + 1 < frames ? f + 1 : frames - 1;
  double d2 = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double d = static_cast<double>(p[3 * b + k]) - static_cast<double>(p[3 * a + k]);
    d2 += d * d;
  }
  return std::sqrt(d2) / (static_cast<double>(b - a) * frame_time);
}

// The lowest value of coordinate `up` over the clip.
template <class S>
double floor_height(const S* p, std::ptrdiff_t frames, int up) {
  double lo = INFINITY;
  for (std::ptrdiff_t f = 0; f < frames; ++f) lo = std::min(lo, static_cast<double>(p[3 * f + up]));
  return lo;
}

// contact[f] = 1 where the joint is planted, else 0. `up` is the up axis
// (0, 1, 2); frame_time > 0 in seconds. A non-finite position is never planted.
template <class S>
void label(const S* p, std::ptrdiff_t frames, int up, double frame_time,
           const Thresholds& thresholds, unsigned char* contact) {
  const double floor = floor_height(p, frames, up);
  for (std::ptrdiff_t f = 0; f < frames; ++f) {
    const double h = static_cast<double>(p[3 * f + up]) - floor;
    const double v = joint_speed(p, frames, f, frame_time);
    contact[f] = (h <= thresholds.height && v < thresholds.speed) ? 1 : 0;
  }
}

}  // namespace nmd::contacts
