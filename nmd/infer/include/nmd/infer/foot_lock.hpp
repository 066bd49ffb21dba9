// Foot locking after decoding (issue 12): the decoder predicts local joint
// rotations only, and the output keeps the content clip's root trajectory, so
// a foot the content clip plants skates and floats in the output. FootLock
// pins each foot joint (ankle and toe) where the content clip plants it and
// moves the legs there by analytic two-bone IK; apply() never moves the root,
// and ground_root() (before it, the default of nmd transfer) lowers its
// height so that the decoded legs reach the ground without being straightened.
//
// The data path, one way (each step once per clip):
//   FK of the content clip and of the decoded output (root translation + local
//   quaternions, Rig)
//   -> contact labels of the content clip's ankles and toes
//      (nmd::contacts::label: the one definition of "planted")
//   -> per foot joint and contact run: a pin, the output's position at the
//      run's first frame (horizontally; the content's slide beyond a 3 mm
//      leash followed), at the content's own height (its ground is the output's);
//      smoothstep ramps of `blend` frames either side of the run, along the
//      content's own landing and lift-off (make_pins)
//   -> per frame: two-bone IK of hip and knee so the ankle reaches its
//      blended target, the ankle's world orientation kept, then the ankle
//      turned so the toe reaches its target and stays at or above the ground
//   -> the modified local quaternions of hip, knee and ankle.
//
// Header-only like the rest of nmd::infer: init() allocates every buffer for
// up to max_frames frames; apply() is noexcept and allocation-free.
// Dimensions: J rotating joints (Model::joint_names() order), D = 4 J,
// F frames. Quaternions are (w, x, y, z), local (child -> parent frame).
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "nmd/core/foot_contacts.hpp"
#include "nmd/core/types.hpp"
#include "nmd/infer/status.hpp"

namespace nmd::infer {

// The kinematic skeleton of a model's rotating joints (feature order).
template <class S>
struct RigT {
  using Vec3 = Eigen::Matrix<S, 3, 1>;
  using Quat = Eigen::Quaternion<S>;
  // Joint indices into the rotating joints, hip to toe.
  struct Leg {
    int upper = -1, lower = -1, foot = -1, toe = -1;
  };

  std::vector<int> parents;  // J: parent within the list, -1 for the root (joint 0 only)
  // J: the joint's translation in its parent's frame (BVH OFFSET with any
  // constant position channel values in place, io::local_translation); the
  // root's entry is unused (its translation comes per frame).
  std::vector<Vec3> offsets;
  // J: a fixed rotation between the parent's frame and the joint's rotation
  // channels, from static joints between them (identity when there are none):
  // G_j = G_parent pre_j q_j.
  std::vector<Quat> pre;
  // The fixed transform above the root (static ancestors, e.g. Bandai-Namco's
  // joint_Root): world = above_rotation x + above_translation.
  Quat above_rotation = Quat::Identity();
  Vec3 above_translation = Vec3::Zero();
  int up = 1;             // the up axis: 0 X, 1 Y, 2 Z
  std::vector<Leg> legs;  // usually left and right
  // Length units per centimetre of a Bandai-Namco body (io/joint_map.hpp):
  // FootLockT::init scales the options' lengths by it.
  S unit_scale = S(1);

  Index joints() const noexcept { return static_cast<Index>(parents.size()); }

  // A rig FootLock can run: parents before children, one root at 0, the legs'
  // chains linked parent to child.
  Status check() const noexcept {
    const Index J = joints();
    if (J < 1) return Status::failure(Code::kInvalidArgument, "the rig has no joints");
    if (static_cast<Index>(offsets.size()) != J || static_cast<Index>(pre.size()) != J)
      return Status::failure(Code::kInvalidArgument, "the rig's arrays differ in length");
    if (parents[0] != -1)
      return Status::failure(Code::kInvalidArgument, "rig joint 0 is not the root");
    for (Index j = 1; j < J; ++j)
      if (parents[static_cast<std::size_t>(j)] < 0 || parents[static_cast<std::size_t>(j)] >= j)
        return Status::failure(Code::kInvalidArgument, "a rig parent does not precede its child");
    if (up < 0 || up > 2)
      return Status::failure(Code::kInvalidArgument, "the rig's up axis is not 0, 1 or 2");
    if (legs.empty()) return Status::failure(Code::kInvalidArgument, "the rig has no legs");
    for (const Leg& l : legs) {
      const int c[4] = {l.upper, l.lower, l.foot, l.toe};
      for (int k = 0; k < 4; ++k)
        if (c[k] < 1 || c[k] >= J)
          return Status::failure(Code::kInvalidArgument, "a rig leg joint is out of range");
      for (int k = 1; k < 4; ++k)
        if (parents[static_cast<std::size_t>(c[k])] != c[k - 1])
          return Status::failure(Code::kInvalidArgument,
                                 "a rig leg is not a chain upper -> lower -> foot -> toe");
    }
    return Status::success();
  }
};
using Rig = RigT<float>;

namespace detail {

// World rotations G (J) and positions P (J) of one frame: the root at
// above (R t_root + t_above) with G_0 = R pre_0 q_0; below it
// P_j = P_p + G_p o_j, G_j = G_p pre_j q_j. q is J quaternions (w, x, y, z),
// re-normalised here.
template <class S>
void forward_kinematics(const RigT<S>& rig, const S* root_translation, const S* q,
                        typename RigT<S>::Quat* G, typename RigT<S>::Vec3* P) noexcept {
  using Quat = typename RigT<S>::Quat;
  using Vec3 = typename RigT<S>::Vec3;
  const Index J = rig.joints();
  for (Index j = 0; j < J; ++j) {
    const std::size_t k = static_cast<std::size_t>(j);
    const Quat local = Quat(q[4 * j], q[4 * j + 1], q[4 * j + 2], q[4 * j + 3]).normalized();
    const int p = rig.parents[k];
    if (p < 0) {
      G[j] = rig.above_rotation * rig.pre[k] * local;
      P[j] =
          rig.above_rotation * Vec3(root_translation[0], root_translation[1], root_translation[2]) +
          rig.above_translation;
    } else {
      G[j] = G[p] * rig.pre[k] * local;
      P[j] = P[p] + G[p] * rig.offsets[k];
    }
  }
}

// The step of the root's translation channels that moves the root by one
// unit up in the world: the channels are turned by the static transform
// above the root (world = above_rotation x + above_translation), so it is
// above_rotation^-1 e_up, the up channel alone when nothing above the root
// turns it (Bandai-Namco's joint_Root). Lowering the root by d moves its
// channels by -d times this.
template <class S>
typename RigT<S>::Vec3 root_channels_up(const RigT<S>& rig) noexcept {
  typename RigT<S>::Vec3 e_up = RigT<S>::Vec3::Zero();
  e_up[rig.up] = 1;
  return rig.above_rotation.conjugate() * e_up;
}

template <class S>
S clamp_unit(S x) noexcept {
  return std::min(S(1), std::max(S(-1), x));
}

// The smoothstep ramp w = x^2 (3 - 2 x) on [0, 1]: zero slope at both ends, so
// the blended target has no velocity jump where a lock starts or ends.
template <class S>
S smoothstep(S x) noexcept {
  x = std::min(S(1), std::max(S(0), x));
  return x * x * (S(3) - S(2) * x);
}

}  // namespace detail

// Analytic two-bone IK (hip a, knee b, ankle c) in world space, after
// D. Holden's "simple two-joint IK". ga, gb are the world rotations of the
// upper and lower leg, updated in place; positions are the current ones.
// 1. The reach d = |t - a|, clamped to [|l1 - l2| + eps, l1 + l2 - eps]
//    (l1 = |b - a|, l2 = |c - b|): an over-reach gives a straight leg
//    pointing at the target, eps short of full length (or as straight as it
//    already is).
// 2. In the plane of the current bend (normal n = (c - a) x (b - a)), the hip
//    turns by alpha1 - alpha0 and the knee by beta1 - beta0 about n, where
//    alpha is the angle at a between (c - a) and (b - a) and beta the angle at
//    b between (a - b) and (c - b); the new angles are those of the triangle
//    (l1, l2, d) by the law of cosines:
//      cos alpha1 = (l1^2 + d^2 - l2^2) / (2 l1 d),
//      cos beta1  = (l1^2 + l2^2 - d^2) / (2 l1 l2).
//    A rotation about n = u x v by a positive angle turns v away from u, so
//    both deltas are applied with their own sign. The ankle then lies on the
//    old ray a -> c at distance d: the knee bends in its current plane, to
//    its current side.
// 3. The whole leg swings by the shortest arc from (c' - a) to (t - a), which
//    keeps the knee on its side of the hip-target line.
// A straight leg has no bend plane: `hint` (e.g. the foot's forward
// direction, toe - ankle) gives one, n = (c - a) x hint, bending toward it.
template <class S>
void two_bone_ik(const typename RigT<S>::Vec3& a, const typename RigT<S>::Vec3& b,
                 const typename RigT<S>::Vec3& c, const typename RigT<S>::Vec3& t,
                 const typename RigT<S>::Vec3& hint, S eps, typename RigT<S>::Quat& ga,
                 typename RigT<S>::Quat& gb) noexcept {
  using Quat = typename RigT<S>::Quat;
  using Vec3 = typename RigT<S>::Vec3;
  using AngleAxis = Eigen::AngleAxis<S>;
  const S l1 = (b - a).norm(), l2 = (c - b).norm();
  if (!(l1 > S(0)) || !(l2 > S(0))) return;
  const Vec3 ac = c - a, ab = b - a;
  // A leg already straighter than l1 + l2 - eps is not bent to it: the
  // knee's position is ill-conditioned there (a 0.1 mm change of reach moves
  // a nearly straight knee by centimetres), so the bound is the larger of
  // the two.
  const S reach_max = std::max(l1 + l2 - eps, std::min(ac.norm(), l1 + l2));
  const S d = std::min(reach_max, std::max(std::abs(l1 - l2) + eps, (t - a).norm()));
  Vec3 n = ac.cross(ab);
  // sin(alpha0) below 1e-4: a straight leg, whose bend plane is noise.
  if (!(n.norm() > S(1e-4) * ac.norm() * l1)) n = ac.cross(hint);
  if (!(n.norm() > S(0))) n = ac.unitOrthogonal();
  n.normalize();
  const S alpha0 = std::acos(detail::clamp_unit<S>(ac.normalized().dot(ab / l1)));
  const S beta0 = std::acos(detail::clamp_unit<S>((a - b).dot(c - b) / (l1 * l2)));
  const S alpha1 = std::acos(detail::clamp_unit<S>((l1 * l1 + d * d - l2 * l2) / (S(2) * l1 * d)));
  const S beta1 = std::acos(detail::clamp_unit<S>((l1 * l1 + l2 * l2 - d * d) / (S(2) * l1 * l2)));
  const Quat r0(AngleAxis(alpha1 - alpha0, n));  // at the hip, about a
  const Quat r1(AngleAxis(beta1 - beta0, n));    // at the knee, about b' (n is kept by r0)
  // Positions after step 2, from the bone vectors: b' = a + r0 (b - a),
  // c' = b' + r1 r0 (c - b).
  const Vec3 b1 = a + r0 * ab;
  const Vec3 c1 = b1 + r1 * (r0 * (c - b));
  const Vec3 to = t - a;
  const Quat r2 = (to.norm() > S(0)) ? Quat::FromTwoVectors(c1 - a, to) : Quat::Identity();
  ga = (r2 * r0 * ga).normalized();
  gb = (r2 * r1 * r0 * gb).normalized();
}

namespace detail {

// Where one foot joint goes on one frame: the pin's weight w in [0, 1], the
// blended point (1 - w) y + w pin (y the unlocked position; read only where
// w > 0), and the floor it is held above.
template <class S>
struct FootTarget {
  S weight = 0;
  typename RigT<S>::Vec3 point = RigT<S>::Vec3::Zero();
  S floor = 0;
};

// The target of a foot joint that is now at `now`: the blended point where
// the weight is positive, else where the frame's earlier steps put it; never
// below the floor.
template <class S>
typename RigT<S>::Vec3 foot_target(const FootTarget<S>& t, const typename RigT<S>::Vec3& now,
                                   int up) noexcept {
  typename RigT<S>::Vec3 p = t.weight > 0 ? t.point : now;
  p[up] = std::max(p[up], t.floor);
  return p;
}

// Writes a local rotation, in the hemisphere of the joint's old one (the
// output stays sign-continuous).
template <class S>
void store_rotation(S* q, int j, typename RigT<S>::Quat r) noexcept {
  r.normalize();
  S* d = q + 4 * j;
  const S dot = d[0] * r.w() + d[1] * r.x() + d[2] * r.y() + d[3] * r.z();
  const S sign = dot < 0 ? S(-1) : S(1);
  d[0] = sign * r.w();
  d[1] = sign * r.x();
  d[2] = sign * r.y();
  d[3] = sign * r.z();
}

// One leg of one frame, shared by the whole-clip and the stream lock. G, P
// hold the frame's FK of q (J entries); hip and knee go by two-bone IK to the
// ankle's target with the ankle's world orientation kept, then the ankle
// turns so the toe reaches its target and stays off its floor. Writes q's
// leg entries and G, P of the joints it moved. Returns the distance between a
// fully weighted ankle and its target (an unreachable pin: the leg is too
// short at that frame), or -1 where the ankle was not fully locked.
template <class S>
S lock_leg(const RigT<S>& rig, const typename RigT<S>::Leg& leg, double reach_epsilon,
           const FootTarget<S>& ankle_pin, const FootTarget<S>& toe_pin, typename RigT<S>::Quat* G,
           typename RigT<S>::Vec3* P, S* q) noexcept {
  using Quat = typename RigT<S>::Quat;
  using Vec3 = typename RigT<S>::Vec3;
  const int a = leg.upper, b = leg.lower, c = leg.foot, t = leg.toe;
  const int up = rig.up;
  S miss = -1;
  Quat ga = G[a], gb = G[b], gc = G[c];
  Vec3 ankle = P[c];
  bool changed = false;
  // Where only the toe is planted (heel off), the ankle goes where the toe's
  // target puts it with the foot's world orientation kept, a = t_toe - G_c o_toe:
  // T_ankle = (1 - v) T_a + v (t_toe - G_c o_toe), v = w_toe (1 - w_ankle).
  Vec3 ankle_target = foot_target(ankle_pin, P[c], up);
  {
    const S v = toe_pin.weight * (S(1) - ankle_pin.weight);
    if (v > 0) {
      const Vec3 from_toe =
          foot_target(toe_pin, P[t], up) - gc * rig.offsets[static_cast<std::size_t>(t)];
      ankle_target = (S(1) - v) * ankle_target + v * from_toe;
    }
  }
  if ((ankle_target - P[c]).norm() > S(0)) {
    const S leg_length = (P[b] - P[a]).norm() + (P[c] - P[b]).norm();
    two_bone_ik<S>(P[a], P[b], P[c], ankle_target, P[t] - P[c],
                   static_cast<S>(reach_epsilon) * leg_length, ga, gb);
    ankle = P[a] + ga * rig.offsets[static_cast<std::size_t>(b)] +
            gb * rig.offsets[static_cast<std::size_t>(c)];
    if (ankle_pin.weight >= S(1)) miss = (ankle - ankle_target).norm();
    changed = true;
  }
  // The toe: the ankle turns by the shortest arc from its toe direction u to
  // the direction of the toe's target, v; then, if the toe is still below
  // its floor, down-tilt is taken out keeping the heading:
  // v_up = (floor - ankle_up), v_horizontal scaled to keep |v| = |u|.
  const Vec3& toe_offset = rig.offsets[static_cast<std::size_t>(t)];
  Vec3 u = gc * toe_offset;
  const S foot_length = u.norm();
  if (foot_length > S(0)) {
    const Vec3 toe_now = ankle + u;
    const Vec3 toe_target = foot_target(toe_pin, toe_now, up);
    if ((toe_target - toe_now).norm() > S(0)) {
      const Vec3 v = toe_target - ankle;
      if (v.norm() > S(0)) {
        gc = (Quat::FromTwoVectors(u, v) * gc).normalized();
        changed = true;
      }
    }
    u = gc * toe_offset;
    // ankle's up component through a dot product: ankle[up] here trips a
    // false -Warray-bounds of gcc 12 in the float, malloc-guarded build.
    const S ankle_up = ankle.dot(Vec3::Unit(up));
    if (ankle_up + u[up] < toe_pin.floor) {
      Vec3 v = u;
      v[up] = std::min(foot_length, toe_pin.floor - ankle_up);
      Vec3 h = u;
      h[up] = 0;
      const S hn = h.norm();
      const S keep = std::sqrt(std::max(S(0), foot_length * foot_length - v[up] * v[up]));
      if (hn > S(0))
        for (int i = 0; i < 3; ++i)
          if (i != up) v[i] = h[i] * keep / hn;
      gc = (Quat::FromTwoVectors(u, v) * gc).normalized();
      changed = true;
    }
  }
  if (!changed) return miss;
  // Back to local rotations: q_j = (G_parent pre_j)^-1 G_j.
  const int pa = rig.parents[static_cast<std::size_t>(a)];
  store_rotation<S>(q, a, (G[pa] * rig.pre[static_cast<std::size_t>(a)]).conjugate() * ga);
  store_rotation<S>(q, b, (ga * rig.pre[static_cast<std::size_t>(b)]).conjugate() * gb);
  store_rotation<S>(q, c, (gb * rig.pre[static_cast<std::size_t>(c)]).conjugate() * gc);
  G[a] = ga;
  G[b] = gb;
  G[c] = gc;
  P[b] = P[a] + ga * rig.offsets[static_cast<std::size_t>(b)];
  P[c] = ankle;
  P[t] = ankle + gc * toe_offset;
  return miss;
}

}  // namespace detail

// Lengths (the thresholds' height and speed, the slack) are in centimetres of
// a Bandai-Namco body: init() multiplies them by the rig's unit_scale, so one
// set of options serves metres, inches and other body sizes.
struct FootLockOptions {
  nmd::contacts::Thresholds thresholds;  // "planted" (core/foot_contacts.hpp)
  Index blend = 5;                       // frames of smoothstep ramp either side of a contact run
  double reach_epsilon = 1e-3;  // over-reach stops this fraction of the leg short of straight
  // The leash on the content's own planted slide (length units; make_pins):
  // below it the pin stands still, beyond it it follows the content.
  double slack = 0.3;
  // Pin the height too (the content's own planted height). Off, the decoded
  // height is kept, held off the ground: with the content's root height, a
  // pinned height makes the legs take the content's geometry (on set 2's
  // validation pairs SRA 94.9 pinned against 99.4 planar, docs/grounding.md).
  bool pin_height = true;
  // Anchor each contact run where it moves the decoded foot least over the
  // whole stance (the least-squares anchor, make_pins); off, where the
  // output's contact began (its landing spot). On the shipped model's
  // validation pairs, with the root lowered, CRA 95.5 against 91.9 at the
  // same planted speed (docs/grounding.md).
  bool anchor_mean = true;
};

namespace detail {

// `scaled` = options with its lengths (the thresholds, the slack) in the
// rig's units, once the options and the rig's unit are ones a lock can run with.
template <class S>
Status scaled_options(const RigT<S>& rig, const FootLockOptions& options,
                      FootLockOptions& scaled) noexcept {
  if (options.blend < 0) return Status::failure(Code::kInvalidArgument, "blend must be >= 0");
  if (!(options.reach_epsilon > 0 && options.reach_epsilon < 0.5))
    return Status::failure(Code::kInvalidArgument, "reach_epsilon must be in (0, 0.5)");
  if (!(options.slack >= 0)) return Status::failure(Code::kInvalidArgument, "slack must be >= 0");
  if (!(options.thresholds.height >= 0) || !(options.thresholds.speed > 0))
    return Status::failure(Code::kInvalidArgument, "the contact thresholds must be positive");
  if (!(rig.unit_scale > S(0)) || !std::isfinite(static_cast<double>(rig.unit_scale)))
    return Status::failure(Code::kInvalidArgument, "the rig's unit_scale must be positive");
  scaled = options;
  const double unit = static_cast<double>(rig.unit_scale);
  scaled.thresholds.height *= unit;
  scaled.thresholds.speed *= unit;
  scaled.slack *= unit;
  return Status::success();
}

// reach[2 l] (reach[2 l + 1]): the farthest leg l's ankle (toe) gets from its
// hip, l1 + l2 (+ the foot), less the over-reach margin.
template <class S>
void leg_reach(const RigT<S>& rig, double reach_epsilon, std::vector<S>& reach) {
  reach.assign(2 * rig.legs.size(), S(0));
  for (std::size_t l = 0; l < rig.legs.size(); ++l) {
    const auto& leg = rig.legs[l];
    const S legs = rig.offsets[static_cast<std::size_t>(leg.lower)].norm() +
                   rig.offsets[static_cast<std::size_t>(leg.foot)].norm();
    const S eps = static_cast<S>(reach_epsilon) * legs;
    reach[2 * l] = legs - eps;
    reach[2 * l + 1] = legs + rig.offsets[static_cast<std::size_t>(leg.toe)].norm() - eps;
  }
}

}  // namespace detail

// Locks the feet of decoded clips to the content clip's contacts. One per
// thread; init() sizes it for clips of up to max_frames frames.
template <class S>
class FootLockT {
 public:
  using Vec3 = typename RigT<S>::Vec3;
  using Quat = typename RigT<S>::Quat;
  static constexpr int kAnkle = 0, kToe = 1;

  Status init(const RigT<S>& rig, Index max_frames, const FootLockOptions& options = {}) noexcept {
    ready_ = false;
    const Status s = rig.check();
    if (!s) return s;
    if (max_frames < 1) return Status::failure(Code::kInvalidArgument, "max_frames must be >= 1");
    const Status o = detail::scaled_options(rig, options, options_);
    if (!o) return o;
    rig_ = rig;
    max_frames_ = max_frames;
    const std::size_t J = static_cast<std::size_t>(rig.joints());
    const std::size_t tracks = 2 * rig.legs.size();  // ankle and toe of each leg
    const std::size_t F = static_cast<std::size_t>(max_frames);
    G_.assign(J, Quat::Identity());
    P_.assign(J, Vec3::Zero());
    content_.assign(tracks, std::vector<S>(3 * F));
    output_.assign(tracks, std::vector<S>(3 * F));
    hip_.assign(tracks, std::vector<S>(3 * F));
    detail::leg_reach(rig, options.reach_epsilon, reach_);
    contact_.assign(tracks, std::vector<unsigned char>(F));
    weight_.assign(tracks, std::vector<S>(F));
    pin_.assign(tracks, std::vector<Vec3>(F));
    content_floor_.assign(tracks, S(0));
    ready_ = true;
    return Status::success();
  }

  // out (frames x D) = `output` with the legs' local rotations changed so the
  // feet stand where `content` plants them. root_translation: frames x 3, the
  // root joint's local translation per frame (its BVH position channels: the
  // content's, and the output's too unless output_root is given, the root
  // ground_root lowered: the output's FK and IK run on it, the content's
  // contacts and pins on root_translation);
  // content, output: frames x D quaternions (w, x, y, z); frame_time > 0 in
  // seconds. out may be `output` itself, not `content`. labels: null, the
  // content's contacts (contacts::label of its foot joints); else the
  // planted flags (0 or 1) of track 2 l + kAnkle / kToe at labels + track *
  // frames that replace them (a model's predicted contacts, `nmd transfer
  // --contacts model`).
  Status apply(const S* root_translation, const S* content, const S* output, Index frames,
               double frame_time, S* out, const unsigned char* labels = nullptr,
               const S* output_root = nullptr) noexcept {
    if (!ready_) return Status::failure(Code::kNotReady, "the foot lock is not initialised");
    if (output_root == nullptr) output_root = root_translation;
    if (out == nullptr)
      return Status::failure(Code::kInvalidArgument, "a clip or output pointer is null");
    // 1. The foot joints of both clips, the content's contacts, the pins.
    if (const Status s = record_clips(root_translation, output_root, content, output, frames,
                                      frame_time, labels);
        !s)
      return s;
    const Index D = 4 * rig_.joints();
    const std::size_t tracks = content_.size();
    for (std::size_t k = 0; k < tracks; ++k) {
      content_floor_[k] =
          static_cast<S>(contacts::floor_height(content_[k].data(), frames, rig_.up));
      make_pins(k, frames);
    }

    // 2. Per frame, the legs moved to their targets.
    miss_ = 0;
    locked_ = 0;
    if (out != output) std::copy(output, output + frames * D, out);
    for (Index f = 0; f < frames; ++f) {
      S* q = out + f * D;
      detail::forward_kinematics(rig_, output_root + 3 * f, q, G_.data(), P_.data());
      for (std::size_t l = 0; l < rig_.legs.size(); ++l) lock_leg(l, f, q);
    }
    return Status::success();
  }

  // root_out (frames x 3) = root_translation with its up coordinate moved so
  // that the output's planted feet stand at the content's planted height
  // before any leg is changed (`nmd transfer`, `--foot-lock-root lowered`,
  // the default). With the
  // content's root height a decoded leg that the style bends, or that floats,
  // leaves its foot above the content's; pinning that foot with the IK of
  // apply() then straightens the leg, and the rotation judge of `nmd eval`
  // reads the straightened legs (docs/grounding.md, "What the foot lock
  // costs the content"). Lowering the root first keeps the decoded legs:
  //   d(f) = mean over the tracks planted at f of (y_up(f) - c_up(f)),
  // y the output's and c the content's foot joint positions on the same
  // root, contacts from `labels` or the content (as apply()); frames with no
  // planted track take d linearly interpolated between the nearest planted
  // frames (held at the ends; 0 on a clip that never plants a foot); then d
  // is averaged over a window of 2 blend + 1 frames (truncated at the ends),
  // so the root moves smoothly; the root goes down by d(f) in the world.
  // root_out may be root_translation. Call apply() with root_out after it.
  Status ground_root(const S* root_translation, const S* content, const S* output, Index frames,
                     double frame_time, S* root_out,
                     const unsigned char* labels = nullptr) noexcept {
    if (!ready_) return Status::failure(Code::kNotReady, "the foot lock is not initialised");
    if (root_out == nullptr)
      return Status::failure(Code::kInvalidArgument, "a clip or output pointer is null");
    if (const Status s = record_clips(root_translation, root_translation, content, output, frames,
                                      frame_time, labels);
        !s)
      return s;
    const std::size_t tracks = content_.size();
    const int up = rig_.up;
    if (tracks < 2) return Status::failure(Code::kInvalidArgument, "the rig has no legs");
    // d(f) and its average in two rows of weight_ (scratch until apply()).
    std::vector<S>& d = weight_[0];
    std::vector<S>& smooth = weight_[1];
    Index last = -1;  // the last planted frame seen
    for (Index f = 0; f < frames; ++f) {
      S sum = 0;
      int n = 0;
      for (std::size_t k = 0; k < tracks; ++k)
        if (contact_[k][static_cast<std::size_t>(f)]) {
          sum += output_[k][static_cast<std::size_t>(3 * f + up)] -
                 content_[k][static_cast<std::size_t>(3 * f + up)];
          ++n;
        }
      if (n == 0) continue;
      d[static_cast<std::size_t>(f)] = sum / static_cast<S>(n);
      // The frames since the last planted one: interpolated (held before the first).
      for (Index g = last + 1; g < f; ++g)
        d[static_cast<std::size_t>(g)] =
            last < 0 ? d[static_cast<std::size_t>(f)]
                     : d[static_cast<std::size_t>(last)] +
                           (d[static_cast<std::size_t>(f)] - d[static_cast<std::size_t>(last)]) *
                               static_cast<S>(g - last) / static_cast<S>(f - last);
      last = f;
    }
    for (Index g = last + 1; g < frames; ++g)
      d[static_cast<std::size_t>(g)] = last < 0 ? S(0) : d[static_cast<std::size_t>(last)];
    const Index n = options_.blend;
    for (Index f = 0; f < frames; ++f) {
      S sum = 0;
      const Index lo = std::max<Index>(0, f - n), hi = std::min(frames - 1, f + n);
      for (Index g = lo; g <= hi; ++g) sum += d[static_cast<std::size_t>(g)];
      smooth[static_cast<std::size_t>(f)] = sum / static_cast<S>(hi - lo + 1);
    }
    if (root_out != root_translation)
      std::copy(root_translation, root_translation + 3 * frames, root_out);
    // d is along the world's up axis (detail::root_channels_up).
    const Vec3 down = detail::root_channels_up(rig_);
    for (Index f = 0; f < frames; ++f)
      for (int a = 0; a < 3; ++a)
        root_out[3 * f + a] -= smooth[static_cast<std::size_t>(f)] * down[a];
    return Status::success();
  }

  // The content clip's contact labels of the last apply (frames entries):
  // joint kAnkle or kToe of leg `leg`.
  const unsigned char* contacts(std::size_t leg, int joint) const noexcept {
    return contact_[2 * leg + static_cast<std::size_t>(joint)].data();
  }
  // Of the last apply: the largest distance between a fully locked ankle and
  // its target (an unreachable pin: the leg is too short at that frame), and
  // the number of fully locked ankle frames.
  double largest_miss() const noexcept { return miss_; }
  Index locked_frames() const noexcept { return locked_; }
  const RigT<S>& rig() const noexcept { return rig_; }
  bool ready() const noexcept { return ready_; }

 private:
  // The world positions of every leg's ankle and toe over the clip (track
  // 2 l + kAnkle / kToe, frame f at 3 f).
  void record(const S* root, const S* q, Index frames, std::vector<std::vector<S>>& dst) noexcept {
    const Index D = 4 * rig_.joints();
    for (Index f = 0; f < frames; ++f) {
      detail::forward_kinematics(rig_, root + 3 * f, q + f * D, G_.data(), P_.data());
      for (std::size_t l = 0; l < rig_.legs.size(); ++l) {
        const int js[2] = {rig_.legs[l].foot, rig_.legs[l].toe};
        for (int k = 0; k < 2; ++k)
          for (int a = 0; a < 3; ++a) {
            dst[2 * l + static_cast<std::size_t>(k)][static_cast<std::size_t>(3 * f + a)] =
                P_[js[k]][a];
            hip_[2 * l + static_cast<std::size_t>(k)][static_cast<std::size_t>(3 * f + a)] =
                P_[rig_.legs[l].upper][a];
          }
      }
    }
  }

  // The checks of apply() and ground_root(), then the foot joints of both
  // clips (content on root_translation, output on output_root) and the
  // content's contacts (or `labels`) into content_, output_ and contact_.
  Status record_clips(const S* root_translation, const S* output_root, const S* content,
                      const S* output, Index frames, double frame_time,
                      const unsigned char* labels) noexcept {
    if (!ready_) return Status::failure(Code::kNotReady, "the foot lock is not initialised");
    if (root_translation == nullptr || output_root == nullptr || content == nullptr ||
        output == nullptr)
      return Status::failure(Code::kInvalidArgument, "a clip or output pointer is null");
    if (frames < 1 || frames > max_frames_)
      return Status::failure(Code::kInvalidArgument,
                             "the clip's frame count is not in [1, max_frames]");
    if (!(frame_time > 0) || !std::isfinite(frame_time))
      return Status::failure(Code::kInvalidArgument, "the frame time must be positive");
    const Index D = 4 * rig_.joints();
    for (Index i = 0; i < frames * D; ++i)
      if (!std::isfinite(content[i]) || !std::isfinite(output[i]))
        return Status::failure(Code::kNumericError, "the clip has non-finite entries");
    for (Index i = 0; i < frames * 3; ++i)
      if (!std::isfinite(root_translation[i]) || !std::isfinite(output_root[i]))
        return Status::failure(Code::kNumericError, "the root translation has non-finite entries");
    record(root_translation, content, frames, content_);
    record(output_root, output, frames, output_);
    for (std::size_t k = 0; k < content_.size(); ++k) {
      if (labels != nullptr)
        std::copy(labels + static_cast<Index>(k) * frames,
                  labels + static_cast<Index>(k + 1) * frames, contact_[k].data());
      else
        contacts::label(content_[k].data(), frames, rig_.up, frame_time, options_.thresholds,
                        contact_[k].data());
    }
    return Status::success();
  }

  Vec3 at(const std::vector<S>& track, Index f) const noexcept {
    const std::size_t i = static_cast<std::size_t>(3 * f);
    return Vec3(track[i], track[i + 1], track[i + 2]);
  }

  // weight_[k][f] in [0, 1] and pin_[k][f], the pin of track k: its target
  // is (1 - w) y(f) + w pin(f), y the output's unlocked position.
  //
  // A contact run [s, e] anchors the pin at A: by default (anchor_mean) the
  // mean over the run of the output's position less the slide L below;
  // else the output's position where the contact began (the locked one, if
  // the previous run's ramp still pulls there): A = (1 - w(s)) y(s) +
  // w(s) pin_prev(s). Either is then moved toward the content's spot as far
  // as reach needs (below). Horizontally
  //   pin(f) = A + L(f)                      on the run, weight 1,
  //   pin(f) = A + c(f) - c(s)               on the n = blend frames before,
  //   pin(f) = A + L(e) + c(f) - c(e)        on the n frames after,
  // c the content's position: around the run the pin moves as the content's
  // foot lands and lifts, so a foot that already lands where the content's
  // does is not changed, and the landing speed is the content's, not the
  // output's skate. L is the content's slide over the stance on a leash of
  // length r (options.slack): L(s) = 0, and with g = D(f) - L(f-1),
  // D(f) = c(f) - c(s) horizontally,
  //   L(f) = L(f-1) + g (1 - r / |g|)  when |g| > r, else L(f-1):
  // the planted mocap's jitter (under r) is removed, its slow roll over the
  // stance (about 1 cm in set 2) kept, and a clip locked against itself moves
  // by at most r. Vertically pin(f) = c_up(f) everywhere: the content's own
  // planted height on the content's ground.
  // Off the run w = smoothstep((n + 1 - distance) / (n + 1)); where ramps of
  // two runs overlap the heavier wins.
  void make_pins(std::size_t k, Index frames) noexcept {
    std::vector<S>& w = weight_[k];
    std::vector<Vec3>& pin = pin_[k];
    const std::vector<S>& y = output_[k];
    const std::vector<S>& c = content_[k];
    const unsigned char* contact = contact_[k].data();
    const int up = rig_.up;
    const S r = static_cast<S>(options_.slack);
    std::fill(w.begin(), w.begin() + frames, S(0));
    const Index n = options_.blend;
    auto horizontal = [up](Vec3 v) {
      v[up] = 0;
      return v;
    };
    // The step a point on a leash of length r takes toward a target g away:
    // none while |g| <= r, else to r short of it (the slide and the anchor).
    auto leash = [r](const Vec3& g) {
      const S gn = g.norm();
      return gn > r ? Vec3(g * (S(1) - r / gn)) : Vec3(Vec3::Zero());
    };
    for (Index s = 0; s < frames;) {
      if (!contact[s]) {
        ++s;
        continue;
      }
      Index e = s;
      while (e + 1 < frames && contact[e + 1]) ++e;
      const std::size_t ss = static_cast<std::size_t>(s);
      const Vec3 A0_landing =
          horizontal(w[ss] > 0 ? Vec3((S(1) - w[ss]) * at(y, s) + w[ss] * pin[ss]) : at(y, s));
      Vec3 L = Vec3::Zero();
      for (Index f = s; f <= e; ++f) {
        L += leash(horizontal(at(c, f) - at(c, s)) - L);
        pin[static_cast<std::size_t>(f)] = L;  // the slide; the anchor is added below
        pin[static_cast<std::size_t>(f)][up] = height(k, f);
        w[static_cast<std::size_t>(f)] = S(1);
      }
      // The least-squares anchor: A0 = argmin_A sum_f |y(f) - (A + L(f))|^2
      // = mean over the run of y(f) - L(f) (horizontally), the pin that turns
      // the decoded leg least over the stance. The landing spot instead pins
      // a foot the decoder lets drift at its first frame, and the IK then
      // turns hip and ankle more the longer the stance (a standing take is one
      // run: the judges read the turned legs, docs/grounding.md).
      // On the same leash r as the slide: the anchor leaves the landing spot
      // only by what the mean is beyond r from it, so a clip locked against
      // itself (whose residual is its own jitter, under r) keeps the landing
      // spot and moves by at most r, as with the landing anchor.
      Vec3 A0 = A0_landing;
      if (options_.anchor_mean) {
        Vec3 m = Vec3::Zero();
        for (Index f = s; f <= e; ++f)
          m += horizontal(at(y, f)) - horizontal(pin[static_cast<std::size_t>(f)]);
        A0 += leash(m / static_cast<S>(e - s + 1) - A0_landing);
      }
      // The anchor moves from A0 toward the content's spot, A1 = c(s), as
      // little as lets the output's hip reach the pin on every frame of the
      // stance: A = A0 + lambda (A1 - A0), lambda the smallest in [0, 1]
      // (bisection) with |hip(f) - pin(f)| <= reach. The content's own spot
      // is reachable by construction (same bones, a hip near the content's);
      // an anchor the decoder put a stride away is not, and pinning it would
      // leave the ankle short and sliding.
      const Vec3 A1 = horizontal(at(c, s));
      auto reachable = [&](const Vec3& A) {
        for (Index f = s; f <= e; ++f)
          if ((at(hip_[k], f) - (A + pin[static_cast<std::size_t>(f)])).norm() > reach_[k])
            return false;
        return true;
      };
      Vec3 A = A0;
      if (!reachable(A0)) {
        S lo = 0, hi = 1;
        if (reachable(A1))
          for (int it = 0; it < 12; ++it) {
            const S mid = (lo + hi) / 2;
            (reachable(A0 + mid * (A1 - A0)) ? hi : lo) = mid;
          }
        A = A0 + hi * (A1 - A0);
      }
      for (Index f = s; f <= e; ++f) pin[static_cast<std::size_t>(f)] += A;
      L = horizontal(pin[static_cast<std::size_t>(e)] - A);
      for (Index f = std::max<Index>(0, s - n); f <= std::min(frames - 1, e + n); ++f) {
        if (f >= s && f <= e) continue;
        const Index dist = f < s ? s - f : f - e;
        const S wf = detail::smoothstep(static_cast<S>(n + 1 - dist) / static_cast<S>(n + 1));
        if (wf > w[static_cast<std::size_t>(f)]) {
          w[static_cast<std::size_t>(f)] = wf;
          pin[static_cast<std::size_t>(f)] = f < s ? Vec3(A + horizontal(at(c, f) - at(c, s)))
                                                   : Vec3(A + L + horizontal(at(c, f) - at(c, e)));
        }
      }
      s = e + 1;
    }
    for (Index f = 0; f < frames; ++f) pin[static_cast<std::size_t>(f)][up] = height(k, f);
  }

  // The pinned height of track k at frame f: the content's own, c_up(f). The
  // output walks the content's root path, so the content's ground is its
  // ground (pinning above the output's own lowest point left locked feet 2 to
  // 7 cm under the content's ground, where the decoded legs reach lower).
  S height(std::size_t k, Index f) const noexcept {
    if (!options_.pin_height)
      return std::max(output_[k][static_cast<std::size_t>(3 * f + rig_.up)], content_floor_[k]);
    return content_[k][static_cast<std::size_t>(3 * f + rig_.up)];
  }

  // Leg l of frame f (G_, P_ hold the frame's FK of q), by the solver the
  // stream's lock shares (detail::lock_leg).
  void lock_leg(std::size_t l, Index f, S* q) noexcept {
    const std::size_t ka = 2 * l + kAnkle, kt = 2 * l + kToe, i = static_cast<std::size_t>(f);
    const detail::FootTarget<S> ankle{weight_[ka][i], blended(ka, f), content_floor_[ka]};
    const detail::FootTarget<S> toe{weight_[kt][i], blended(kt, f), content_floor_[kt]};
    const S miss = detail::lock_leg<S>(rig_, rig_.legs[l], options_.reach_epsilon, ankle, toe,
                                       G_.data(), P_.data(), q);
    if (miss >= 0) {
      miss_ = std::max(miss_, static_cast<double>(miss));
      ++locked_;
    }
  }

  // (1 - w) y(f) + w pin(f) of track k (meaningful where w > 0).
  Vec3 blended(std::size_t k, Index f) const noexcept {
    const std::size_t i = static_cast<std::size_t>(f);
    const S w = weight_[k][i];
    return (S(1) - w) * at(output_[k], f) + w * pin_[k][i];
  }

  bool ready_ = false;
  RigT<S> rig_;
  FootLockOptions options_;
  Index max_frames_ = 0;
  double miss_ = 0;
  Index locked_ = 0;
  std::vector<Quat> G_;                           // J: world rotations of one frame
  std::vector<Vec3> P_;                           // J: world positions of one frame
  std::vector<std::vector<S>> content_, output_;  // tracks x 3F: foot joint positions
  std::vector<std::vector<S>> hip_;  // tracks x 3F: the output's hip of the track's leg
  std::vector<S> reach_;             // tracks: the farthest from the hip
  std::vector<std::vector<unsigned char>> contact_;  // tracks x F: content contacts
  std::vector<std::vector<S>> weight_;               // tracks x F: lock weight
  std::vector<std::vector<Vec3>> pin_;               // tracks x F: lock target
  std::vector<S> content_floor_;                     // tracks: the ground under each
};
using FootLock = FootLockT<float>;

}  // namespace nmd::infer
