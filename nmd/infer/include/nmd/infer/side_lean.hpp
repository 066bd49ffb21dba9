// The content's mean sideways lean of the pelvis, kept in the output (issue
// 12): a decoded pelvis that leans to one side over a whole clip where the
// content clip stands upright looks drunk on a straight path, and the
// content judges of `nmd eval` read a side lean of 1 to 2 degrees as a turn
// (on the shipped model's validation transfers |lean_side| is 1.5 degrees
// against 0.4 in self-reconstruction, and 63% of walks read as walks against
// 83%). A style's forward lean (an elderly stoop), its sway about the mean
// and every other joint are its own and stay.
//
// With the root joint's world rotation G(f) = A pre_0 q_0(f) (A the static
// rotation above the root, RigT::above_rotation), the pelvis' up direction
// u = G o_spine (o_spine: the first spine joint's offset) and the hip line
// r = G (o_right - o_left) projected on the ground and normalised, as
// `nmd eval`'s lean_side reads them (nmd/eval/src/grounding.cpp), the side
// tilt of a frame is
//   s(f) = atan2(u . r, u . e_up),
// delta = mean_f s_output(f) - mean_f s_content(f), and every output frame's
// root rotation is turned by -delta about its forward axis fwd = e_up x r:
//   G'(f) = R(fwd(f), -delta) G(f),  q_0' = (A pre_0)^-1 R (A pre_0) q_0.
// A rotation about fwd turns the (r, up) components of u by exactly -delta
// and keeps r's ground direction, so the output's mean side tilt becomes the
// content's; the forward tilt and the sway (the tilt's spread about its
// mean) are kept. Only joint 0's quaternion changes: the body turns about the
// root's position with the pelvis, and the foot lock after it (foot_lock.hpp)
// plants the feet. The legs' order does not matter (swapped, s and delta
// change sign together with fwd).
// With pelvis_only the root's children (the spine, the upper legs) keep their
// world rotations: q_c' = pre_c^-1 (G'^-1 G) pre_c q_c, so that G_c' =
// G' pre_c q_c' = G pre_c q_c and only the pelvis itself tilts (the upper
// body and the legs are moved, not turned).
//
// Header-only like the rest of nmd::infer; noexcept and allocation-free.
// Dimensions: J rotating joints, D = 4 J, F frames; quaternions (w, x, y, z).
#pragma once

#include <cmath>

#include "nmd/infer/foot_lock.hpp"

namespace nmd::infer {

// out (frames x D) = `output` with the root's rotation turned so that its
// mean side tilt is `content`'s (frames x D each; out may be `output`).
// *delta (optional) receives the side lean removed, in radians; pelvis_only:
// the root's children keep their world rotations (above). Fails on a
// rig without two legs or a spine joint (a child of the root that is not a
// leg's upper joint), on null pointers, non-finite input or frames < 1.
template <class S>
Status keep_side_lean(const RigT<S>& rig, const S* content, const S* output, Index frames, S* out,
                      S* delta = nullptr, bool pelvis_only = false) noexcept {
  using Vec3 = typename RigT<S>::Vec3;
  using Quat = typename RigT<S>::Quat;
  if (const Status s = rig.check(); !s) return s;
  if (content == nullptr || output == nullptr || out == nullptr)
    return Status::failure(Code::kInvalidArgument, "a clip or output pointer is null");
  if (frames < 1) return Status::failure(Code::kInvalidArgument, "frames must be >= 1");
  if (rig.legs.size() < 2)
    return Status::failure(Code::kInvalidArgument, "the rig has fewer than two legs");
  int spine = -1;
  for (Index j = 1; j < rig.joints() && spine < 0; ++j) {
    bool leg = false;
    for (const auto& l : rig.legs) leg = leg || l.upper == j;
    if (rig.parents[static_cast<std::size_t>(j)] == 0 && !leg) spine = static_cast<int>(j);
  }
  if (spine < 0)
    return Status::failure(Code::kInvalidArgument, "the rig's root has no spine joint");
  const Index D = 4 * rig.joints();
  const int up = rig.up;
  const Quat base = rig.above_rotation * rig.pre[0];  // A pre_0
  const Vec3 o_spine = rig.offsets[static_cast<std::size_t>(spine)];
  const Vec3 o_hips = rig.offsets[static_cast<std::size_t>(rig.legs[1].upper)] -
                      rig.offsets[static_cast<std::size_t>(rig.legs[0].upper)];
  // The side tilt of a frame's root quaternion q (4 values), and its ground
  // hip line (zero when the hip line stands vertical: no tilt is defined).
  auto tilt = [&](const S* q, Vec3& r) {
    const Quat G = base * Quat(q[0], q[1], q[2], q[3]).normalized();
    const Vec3 u = G * o_spine;
    r = G * o_hips;
    r[up] = 0;
    const S n = r.norm();
    r = n > S(1e-9) ? Vec3(r / n) : Vec3(Vec3::Zero());
    return std::atan2(u.dot(r), u[up]);
  };
  S mean_content = 0, mean_output = 0;
  for (Index f = 0; f < frames; ++f) {
    for (Index i = 0; i < D; ++i)
      if (!std::isfinite(content[f * D + i]) || !std::isfinite(output[f * D + i]))
        return Status::failure(Code::kNumericError, "a clip has non-finite entries");
    Vec3 r;
    mean_content += tilt(content + f * D, r);
    mean_output += tilt(output + f * D, r);
  }
  const S d = (mean_output - mean_content) / static_cast<S>(frames);
  if (delta != nullptr) *delta = d;
  Vec3 e_up = Vec3::Zero();
  e_up[up] = 1;
  // x written over `to` in its hemisphere (the features' sign convention is
  // continuity within a clip: the turn is small).
  auto put = [](const Quat& x, S* to) {
    const S sign = x.w() * to[0] + x.x() * to[1] + x.y() * to[2] + x.z() * to[3] < 0 ? -1 : 1;
    to[0] = sign * x.w();
    to[1] = sign * x.x();
    to[2] = sign * x.y();
    to[3] = sign * x.z();
  };
  for (Index f = 0; f < frames; ++f) {
    if (out != output) std::copy(output + f * D, output + (f + 1) * D, out + f * D);
    S* q = out + f * D;
    Vec3 r;
    tilt(q, r);
    if (r.squaredNorm() == 0) continue;
    const Vec3 fwd = e_up.cross(r);
    const Quat turn(Eigen::AngleAxis<S>(-d, fwd));
    const Quat q0 = Quat(q[0], q[1], q[2], q[3]).normalized();
    const Quat next = (base.conjugate() * turn * base * q0).normalized();
    put(next, q);
    if (!pelvis_only) continue;
    const Quat undo = next.conjugate() * q0;  // G'^-1 G: base cancels
    for (Index c = 1; c < rig.joints(); ++c) {
      if (rig.parents[static_cast<std::size_t>(c)] != 0) continue;
      const Quat& pre = rig.pre[static_cast<std::size_t>(c)];
      S* qc = q + 4 * c;
      put((pre.conjugate() * undo * pre * Quat(qc[0], qc[1], qc[2], qc[3]).normalized())
              .normalized(),
          qc);
    }
  }
  return Status::success();
}

}  // namespace nmd::infer
