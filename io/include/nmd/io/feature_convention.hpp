// The conventions that make a frame of quaternion features the same for the
// same pose wherever and however a take was recorded (docs/grounding.md):
//
// 1. Heading-free root. The root joint's rotation is expressed in its facing
//    frame: the yaw about the up axis (Y) that turns the hip line (the
//    root-local "side" axis, from the right to the left upper leg) onto +Z is
//    removed, frame by frame. The path and the heading come from the content
//    clip at transfer, so the model no longer has to regenerate an arbitrary
//    world yaw (set 2's arm actions face about 268 degrees and its walks 90 or
//    265: heading even correlated with content).
// 2. One quaternion sign per joint. q and -q are the same rotation; a take's
//    first frame picks the hemisphere of a per-joint reference rotation (the
//    principal axis of the training quaternions, which is sign-blind), and
//    continuity picks every later frame's. The old rule "first frame w >= 0"
//    is the reference (1, 0, 0, 0), a poor one for joints near w = 0 in this
//    skeleton (UpperLeg_L's training mean w is 0.036: the sign bit of a take
//    was random).
//
// Header-only and templated on the scalar: the data set (double features) and
// nmd::infer (float frames, noexcept) share one definition.
// Quaternions are (w, x, y, z), four consecutive scalars.
#pragma once

#include <cmath>

namespace nmd::io::convention {

// v' = q v q*, for a unit quaternion q: v' = v + 2 w (u x v) + 2 u x (u x v).
template <class S>
void rotate(const S* q, const S* v, S* out) noexcept {
  const S w = q[0], ux = q[1], uy = q[2], uz = q[3];
  const S tx = 2 * (uy * v[2] - uz * v[1]);  // t = 2 u x v
  const S ty = 2 * (uz * v[0] - ux * v[2]);
  const S tz = 2 * (ux * v[1] - uy * v[0]);
  out[0] = v[0] + w * tx + (uy * tz - uz * ty);
  out[1] = v[1] + w * ty + (uz * tx - ux * tz);
  out[2] = v[2] + w * tz + (ux * ty - uy * tx);
}

// The facing yaw of a root rotation q (radians, about +Y): the angle psi with
// R_y(psi) e_z along the horizontal part of R(q) side. Where the side axis is
// vertical (a body lying on its side) the yaw is undefined; atan2(0, 0) = 0.
template <class S>
S facing_yaw(const S* q, const S* side) noexcept {
  S h[3];
  rotate(q, side, h);
  return std::atan2(h[0], h[2]);
}

// out = R_y(angle) * q, quaternion product with (cos(a/2), 0, sin(a/2), 0):
// with p = (c, 0, s, 0), p q = (c w - s y, c x + s z, c y + s w, c z - s x).
// out may alias q.
template <class S>
void yaw_times(S angle, const S* q, S* out) noexcept {
  const S c = std::cos(angle / 2), s = std::sin(angle / 2);
  const S w = q[0], x = q[1], y = q[2], z = q[3];
  out[0] = c * w - s * y;
  out[1] = c * x + s * z;
  out[2] = c * y + s * w;
  out[3] = c * z - s * x;
}

// In place: the root quaternion of one frame in its facing frame,
// q' = R_y(-psi) q, so that R(q') side lies in the Y-Z plane on the +Z side.
// Returns psi, which restore_heading puts back.
template <class S>
S remove_heading(S* q, const S* side) noexcept {
  const S psi = facing_yaw(q, side);
  yaw_times(-psi, q, q);
  return psi;
}

// In place: q = R_y(psi) q', the inverse of remove_heading.
template <class S>
void restore_heading(S* q, S psi) noexcept {
  yaw_times(psi, q, q);
}

// The sign of a take's first quaternion: +1 when it lies in the reference's
// hemisphere (q . r >= 0), else -1.
template <class S>
S reference_sign(const S* q, const S* reference) noexcept {
  const S d = q[0] * reference[0] + q[1] * reference[1] + q[2] * reference[2] + q[3] * reference[3];
  return d < 0 ? S(-1) : S(1);
}

// The root path of F frames from its grounded root channels (features.hpp,
// grounded_channels): channels of frame f at root + f * stride, as (yaw rate,
// velocity x, velocity z, height) in the facing frame of frame f. Starting
// from the heading psi0 and the planar position (x0, z0) of frame 0:
//   psi_{f+1} = psi_f + r_f dt,
//   (x, z)_{f+1} = (x, z)_f + R_y(psi_f) (v_x, v_z)_f dt,
// with R_y(a) (x, z) = (x cos a + z sin a, -x sin a + z cos a) (a rotation
// about +Y: R_y(a) e_z = (sin a, 0, cos a), facing_yaw's convention). Writes
// yaw[f] and position[3 f .. 3 f + 2] = (x_f, height_f, z_f); the last
// frame's rates are not used.
template <class S>
void integrate_root(const S* root, long stride, long frames, S dt, S psi0, S x0, S z0, S* yaw,
                    S* position) noexcept {
  S psi = psi0, x = x0, z = z0;
  for (long f = 0; f < frames; ++f) {
    const S* c = root + f * stride;
    yaw[f] = psi;
    position[3 * f] = x, position[3 * f + 1] = c[3], position[3 * f + 2] = z;
    const S cs = std::cos(psi), sn = std::sin(psi);
    x += (c[1] * cs + c[2] * sn) * dt;
    z += (-c[1] * sn + c[2] * cs) * dt;
    psi += c[0] * dt;
  }
}

}  // namespace nmd::io::convention
