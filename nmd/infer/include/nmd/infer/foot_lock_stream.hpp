// Foot locking frame by frame, for a Stream (issue 12): the whole-clip lock
// (foot_lock.hpp) sees every frame of both clips; a stream has, when it emits
// output frame e, the content frames up to t = e + delay and the output
// frames up to e. The stream's delay is the lock's lookahead: no frame of
// latency is added.
//
// Per push, one way:
//   content frame t (root translation + local quaternions) -> FK -> its ankle
//   and toe positions into a ring of lookahead + 2 frames
//   -> the contact label of frame t - 1 (nmd::contacts: within the height
//      threshold of the floor, slower than the speed threshold by the central
//      difference); the floor is the lowest height seen so far (a stream has
//      no whole clip to take the lowest of: the first frames of a stream that
//      starts mid-stride may label late, never a swinging foot, which is fast)
//   -> output frame e: FK, then per foot joint a pin, as the whole-clip lock
//      places it but causally:
//        on a contact run [s, r]: A + L(f), A the anchor, L the content's
//          slide on the leash (foot_lock.hpp, make_pins);
//        on the `blend` frames before s (seen in the lookahead): the output's
//          position where the ramp began, moved as the content's foot moves,
//          so the anchor A = p(e0) + c(s) - c(e0) (horizontally), drawn toward
//          the content's own landing spot c(s) as far as the content's hip
//          path says the output's hip needs to reach it;
//        on the `blend` frames after r: A + L(r) + c(f) - c(r);
//        smoothstep weights as in the whole-clip lock (the ramp before s is
//        shorter when the lookahead is: delay >= blend + 1 gives it whole);
//   -> the leg solver both locks share (detail::lock_leg).
// With out_root (push), the output frame's root is lowered first, as the
// whole-clip lock's ground_root lowers it (nmd transfer's default), made
// causal: the decoded feet's float over the content's planted height, in an
// exponential average of blend + 1 frames instead of the centred average of
// 2 blend + 1 (which needs the output's next frames), held while no foot is
// planted; the pins stay on the content's root, the IK runs on the lowered one.
// The whole-clip lock places an anchor knowing the output's whole stance;
// this one knows the content's, which is why its result differs from
// whole-clip locking (docs/grounding.md gives both on the same pairs).
//
// init() allocates; push() and reset() are noexcept and allocation-free, and
// cost one FK of each frame and the IK of each leg: bounded per frame.
// One per stream (character); the rig is copied.
#pragma once

#include <vector>

#include "nmd/infer/foot_lock.hpp"

namespace nmd::infer {

template <class S>
class FootLockStreamT {
 public:
  using Vec3 = typename RigT<S>::Vec3;
  using Quat = typename RigT<S>::Quat;

  // lookahead: frames between the content frame pushed and the output frame
  // locked (a Stream's delay()); frame_time > 0 in seconds.
  Status init(const RigT<S>& rig, Index lookahead, double frame_time,
              const FootLockOptions& options = {}) noexcept {
    ready_ = false;
    const Status s = rig.check();
    if (!s) return s;
    if (lookahead < 1)
      return Status::failure(Code::kInvalidArgument, "the lock's lookahead must be >= 1 frame");
    if (!(frame_time > 0) || !std::isfinite(frame_time))
      return Status::failure(Code::kInvalidArgument, "the frame time must be positive");
    const Status o = detail::scaled_options(rig, options, options_);
    if (!o) return o;
    rig_ = rig;
    lookahead_ = lookahead;
    frame_time_ = frame_time;
    ring_ = lookahead + 2;  // frames e - 1 .. t
    const std::size_t J = static_cast<std::size_t>(rig.joints());
    const std::size_t tracks = 2 * rig.legs.size();
    const std::size_t R = static_cast<std::size_t>(ring_);
    G_.assign(J, Quat::Identity());
    P_.assign(J, Vec3::Zero());
    content_.assign(tracks * R, Vec3::Zero());
    content_hip_.assign(tracks * R, Vec3::Zero());
    contact_.assign(tracks * R, 0);
    root_.assign(3 * R, S(0));
    track_.assign(tracks, Track{});
    detail::leg_reach(rig, options.reach_epsilon, reach_);
    root_up_ = detail::root_channels_up(rig);
    ready_ = true;
    reset();
    return Status::success();
  }

  // Takes content frame t (root: the root joint's local translation, 3
  // floats; content: D = 4 J quaternions) and the decoded output frame
  // t - lookahead (D quaternions), and writes that output frame with its legs
  // locked into out (D; may be `output`). Before the lookahead has filled
  // (t < lookahead) there is no output frame yet: `output` is not read and
  // *locked (optional) is false. The output frame's root is the content's,
  // lookahead frames back (the caller keeps it, as with a Stream's frames),
  // unless out_root (3 floats, optional) is given: it then receives the
  // output frame's root translation lowered so the decoded legs reach the
  // ground unstraightened (lower_root), and the legs are locked on it.
  Status push(const S* root, const S* content, const S* output, S* out, bool* locked = nullptr,
              S* out_root = nullptr) noexcept {
    if (locked != nullptr) *locked = false;
    if (!ready_) return Status::failure(Code::kNotReady, "the foot lock is not initialised");
    if (root == nullptr || content == nullptr)
      return Status::failure(Code::kInvalidArgument, "a content pointer is null");
    const Index D = 4 * rig_.joints();
    for (Index i = 0; i < D; ++i)
      if (!std::isfinite(content[i]))
        return Status::failure(Code::kNumericError, "the content frame has non-finite entries");
    for (int i = 0; i < 3; ++i)
      if (!std::isfinite(root[i]))
        return Status::failure(Code::kNumericError, "the root translation has non-finite entries");
    const Index t = frames_;
    const Index e = t - lookahead_;
    if (e >= 0) {
      if (output == nullptr || out == nullptr)
        return Status::failure(Code::kInvalidArgument, "an output pointer is null");
      for (Index i = 0; i < D; ++i)
        if (!std::isfinite(output[i]))
          return Status::failure(Code::kNumericError, "the output frame has non-finite entries");
    }
    record_content(t, root, content);
    if (t >= 1) label(t - 1);
    ++frames_;
    if (e < 0) return Status::success();
    // The labels of frames up to t - 1 are known; frame e's is (lookahead >= 1).
    if (out != output) std::copy(output, output + D, out);
    const S* e_root = &root_[static_cast<std::size_t>(3 * slot(e))];
    detail::forward_kinematics(rig_, e_root, out, G_.data(), P_.data());
    if (out_root != nullptr) lower_root(e, e_root, out_root);
    for (std::size_t l = 0; l < rig_.legs.size(); ++l) {
      detail::FootTarget<S> pins[2];
      for (int k = 0; k < 2; ++k) pins[k] = pin(2 * l + static_cast<std::size_t>(k), e, t);
      const S miss = detail::lock_leg<S>(rig_, rig_.legs[l], options_.reach_epsilon, pins[kAnkle],
                                         pins[kToe], G_.data(), P_.data(), out);
      if (miss >= 0) {
        miss_ = std::max(miss_, static_cast<double>(miss));
        ++locked_frames_;
      }
    }
    if (locked != nullptr) *locked = true;
    return Status::success();
  }

  // A new stream (a cut, a new character): forgets every frame.
  void reset() noexcept {
    frames_ = 0;
    miss_ = 0;
    locked_frames_ = 0;
    root_drop_ = 0;
    for (Track& k : track_) k = Track{};
    std::fill(contact_.begin(), contact_.end(), static_cast<unsigned char>(0));
  }

  Index lookahead() const noexcept { return lookahead_; }
  // Content frames pushed since init or reset.
  Index frames() const noexcept { return frames_; }
  bool ready() const noexcept { return ready_; }
  const RigT<S>& rig() const noexcept { return rig_; }
  // Since init or reset: the largest distance of a fully locked ankle from
  // its pin, and the number of such frames.
  double largest_miss() const noexcept { return miss_; }
  Index locked_frames() const noexcept { return locked_frames_; }
  // How far the last push with out_root lowered the root (length units, along
  // the up axis; negative: raised).
  double root_drop() const noexcept { return static_cast<double>(root_drop_); }
  // Bytes of the lock's buffers.
  std::size_t memory_bytes() const noexcept {
    return sizeof(Vec3) * (content_.size() + content_hip_.size() + P_.size()) +
           sizeof(Quat) * G_.size() + contact_.size() + sizeof(S) * root_.size() +
           sizeof(Track) * track_.size();
  }

 private:
  static constexpr int kAnkle = 0, kToe = 1;

  // A foot joint's lock state (one per leg's ankle and toe).
  struct Track {
    S floor = S(INFINITY);         // the lowest content height seen
    bool in_run = false;           // frame e is in a contact run
    Index run_start = -1;          // s of the run in progress or being ramped into
    Vec3 anchor = Vec3::Zero();    // A (horizontal)
    Vec3 slide = Vec3::Zero();     // L(f): the content's slide on the leash
    Vec3 start_c = Vec3::Zero();   // c(s), horizontal
    Index ramp_in_from = -1;       // e0: the first frame of the ramp into run_start
    Index run_end = -1;            // r of the last run ended (ramp out)
    Vec3 out_base = Vec3::Zero();  // A + L(r) - c(r): the ramp out's pin, less c(f)
  };

  Index slot(Index f) const noexcept { return f % ring_; }
  std::size_t at(std::size_t k, Index f) const noexcept {
    return k * static_cast<std::size_t>(ring_) + static_cast<std::size_t>(slot(f));
  }
  Vec3 horizontal(Vec3 v) const noexcept {
    v[rig_.up] = 0;
    return v;
  }

  // FK of content frame t: its foot joints and hips into the ring.
  void record_content(Index t, const S* root, const S* q) noexcept {
    std::copy(root, root + 3, &root_[static_cast<std::size_t>(3 * slot(t))]);
    detail::forward_kinematics(rig_, root, q, G_.data(), P_.data());
    for (std::size_t l = 0; l < rig_.legs.size(); ++l) {
      const int js[2] = {rig_.legs[l].foot, rig_.legs[l].toe};
      for (int k = 0; k < 2; ++k) {
        const std::size_t track = 2 * l + static_cast<std::size_t>(k);
        const Vec3& p = P_[static_cast<std::size_t>(js[k])];
        content_[at(track, t)] = p;
        content_hip_[at(track, t)] = P_[static_cast<std::size_t>(rig_.legs[l].upper)];
        track_[track].floor = std::min(track_[track].floor, p[rig_.up]);
      }
    }
  }

  // Output frame e's root lowered (FootLockT::ground_root, causally): with
  // P_ the output's FK on the content's root,
  //   d(e) = mean over the tracks planted at e of (P_up(e) - c_up(e)),
  //   drop(e) = drop(e - 1) + (d(e) - drop(e - 1)) / (blend + 1),
  // drop(e) = drop(e - 1) on a frame with no planted track, drop(-1) = 0 (the
  // stream's first frames are its warm-up pass-through, whose feet are the
  // content's: d = 0). The root's channels move by -drop root_up_
  // (detail::root_channels_up), so the root and every joint move by
  // -drop e_up in the world: P_ is shifted, the rotations are unchanged.
  void lower_root(Index e, const S* e_root, S* out_root) noexcept {
    const int up = rig_.up;
    S sum = 0;
    int planted = 0;
    for (std::size_t l = 0; l < rig_.legs.size(); ++l) {
      const int js[2] = {rig_.legs[l].foot, rig_.legs[l].toe};
      for (int k = 0; k < 2; ++k) {
        const std::size_t track = 2 * l + static_cast<std::size_t>(k);
        if (!contact_[at(track, e)]) continue;
        sum += P_[static_cast<std::size_t>(js[k])][up] - content_[at(track, e)][up];
        ++planted;
      }
    }
    if (planted > 0)
      root_drop_ +=
          (sum / static_cast<S>(planted) - root_drop_) / static_cast<S>(options_.blend + 1);
    for (int a = 0; a < 3; ++a) out_root[a] = e_root[a] - root_drop_ * root_up_[a];
    for (Vec3& p : P_) p[up] -= root_drop_;
  }

  // The contact label of frame f, once frame f + 1 is in (contacts::label's
  // definition; a stream's first frame by the one-sided difference).
  void label(Index f) noexcept {
    for (std::size_t k = 0; k < track_.size(); ++k) {
      const Index a = f > 0 ? f - 1 : 0;
      const double v = (content_[at(k, f + 1)] - content_[at(k, a)]).norm() /
                       (static_cast<double>(f + 1 - a) * frame_time_);
      const double h = static_cast<double>(content_[at(k, f)][rig_.up] - track_[k].floor);
      contact_[at(k, f)] =
          (h <= options_.thresholds.height && v < options_.thresholds.speed) ? 1 : 0;
    }
  }

  S ramp(Index distance, Index n) const noexcept {
    return detail::smoothstep(static_cast<S>(n + 1 - distance) / static_cast<S>(n + 1));
  }

  // The pinned height of track k at frame e (as FootLockT::height).
  S height(std::size_t k, Index e, const Vec3& now) const noexcept {
    if (!options_.pin_height) return std::max(now[rig_.up], track_[k].floor);
    return content_[at(k, e)][rig_.up];
  }

  // The anchor of a run starting at s, from the point p0 the ramp starts at
  // (frame e0): A0 = p0 + c(s) - c(e0), moved toward c(s) until the content's
  // hip path, carried to the output's hip at e0, reaches the pin on the
  // run's frames seen so far (up to `seen`); bisection as in make_pins.
  Vec3 anchor(std::size_t k, Index s, Index e0, const Vec3& p0, const Vec3& hip0,
              Index seen) const noexcept {
    const Vec3 A1 = horizontal(content_[at(k, s)]);
    const Vec3 A0 = horizontal(p0) + horizontal(content_[at(k, s)] - content_[at(k, e0)]);
    auto reachable = [&](const Vec3& A) {
      for (Index f = s; f <= seen && (f == s || contact_[at(k, f)]); ++f) {
        const Vec3 hip = hip0 + content_hip_[at(k, f)] - content_hip_[at(k, e0)];
        Vec3 p = A;
        p[rig_.up] = content_[at(k, f)][rig_.up];
        if ((hip - p).norm() > reach_[k]) return false;
      }
      return true;
    };
    if (reachable(A0) || !reachable(A1)) return reachable(A0) ? A0 : A1;
    S lo = 0, hi = 1;
    for (int it = 0; it < 12; ++it) {
      const S mid = (lo + hi) / 2;
      (reachable(A0 + mid * (A1 - A0)) ? hi : lo) = mid;
    }
    return A0 + hi * (A1 - A0);
  }

  // The pin of track k for output frame e (P_, G_ hold its unlocked FK), the
  // content known up to frame t (labels to t - 1). Advances the track's state.
  detail::FootTarget<S> pin(std::size_t k, Index e, Index t) noexcept {
    Track& s = track_[k];
    const Index n = options_.blend;
    const std::size_t leg = k / 2;
    const int joint = (k % 2 == 0) ? rig_.legs[leg].foot : rig_.legs[leg].toe;
    const Vec3 now = P_[static_cast<std::size_t>(joint)];
    const Vec3 hip = P_[static_cast<std::size_t>(rig_.legs[leg].upper)];
    const bool contact = contact_[at(k, e)] != 0;
    const Vec3 c = horizontal(content_[at(k, e)]);

    // A run that ended at e - 1: the ramp out starts.
    if (s.in_run && !contact) {
      s.in_run = false;
      s.run_end = e - 1;
      s.out_base = s.anchor + s.slide - horizontal(content_[at(k, e - 1)]);
      s.run_start = -1;
    }
    // The ramp out's weight and pin, if it still pulls.
    S w_out = 0;
    Vec3 p_out = Vec3::Zero();
    if (!s.in_run && s.run_end >= 0 && e - s.run_end <= n) {
      w_out = ramp(e - s.run_end, n);
      p_out = s.out_base + c;
    }
    // A run ahead in the lookahead (the first contact frame after e whose
    // predecessor is not), its ramp started once it is within n frames.
    if (!s.in_run && !contact && s.run_start < 0) {
      for (Index f = e + 1; f <= std::min(t - 1, e + n); ++f)
        if (contact_[at(k, f)] && !contact_[at(k, f - 1)]) {
          const Vec3 p0 = w_out > 0 ? Vec3((S(1) - w_out) * now + w_out * p_out) : now;
          s.run_start = f;
          s.ramp_in_from = e;
          s.anchor = anchor(k, f, e, p0, hip, t - 1);
          s.start_c = horizontal(content_[at(k, f)]);
          break;
        }
    }
    // A run that starts at e: ramped into, or unseen before (the stream's
    // first frames): anchored where the output's foot is.
    if (contact && !s.in_run) {
      if (s.run_start != e) {
        const Vec3 p0 = w_out > 0 ? Vec3((S(1) - w_out) * now + w_out * p_out) : now;
        s.anchor = anchor(k, e, e, p0, hip, t - 1);
        s.start_c = c;
      }
      s.in_run = true;
      s.run_start = e;
      s.slide = Vec3::Zero();
    }

    detail::FootTarget<S> target;
    target.floor = s.floor;
    Vec3 p;
    S w = 0;
    if (s.in_run) {
      // The leash (foot_lock.hpp): g = D(f) - L(f-1), D(f) = c(f) - c(s).
      const Vec3 g = (c - s.start_c) - s.slide;
      const S gn = g.norm();
      const S r = static_cast<S>(options_.slack);
      if (gn > r) s.slide += g * (S(1) - r / gn);
      p = s.anchor + s.slide;
      w = 1;
    } else {
      S w_in = 0;
      Vec3 p_in = Vec3::Zero();
      if (s.run_start > e) {
        const Index m = s.run_start - s.ramp_in_from;  // the ramp's length, <= n
        w_in = ramp(s.run_start - e, m);
        p_in = s.anchor + c - s.start_c;
      }
      if (w_in >= w_out) {
        w = w_in;
        p = p_in;
      } else {
        w = w_out;
        p = p_out;
      }
    }
    if (!(w > 0)) return target;  // weight 0: the joint stays where it is
    p[rig_.up] = height(k, e, now);
    target.weight = w;
    target.point = (S(1) - w) * now + w * p;
    return target;
  }

  bool ready_ = false;
  RigT<S> rig_;
  FootLockOptions options_;
  Index lookahead_ = 1, ring_ = 3, frames_ = 0, locked_frames_ = 0;
  double frame_time_ = 1.0 / 30.0, miss_ = 0;
  S root_drop_ = 0;                     // lower_root's drop(e)
  Vec3 root_up_ = Vec3::Zero();         // detail::root_channels_up(rig_)
  std::vector<Quat> G_;                 // J: world rotations of one frame
  std::vector<Vec3> P_;                 // J: world positions of one frame
  std::vector<Vec3> content_;           // tracks x ring: the content's foot joints
  std::vector<Vec3> content_hip_;       // tracks x ring: the content's hip of the track's leg
  std::vector<unsigned char> contact_;  // tracks x ring: the content's labels
  std::vector<S> root_;                 // 3 x ring: the content's root translations
  std::vector<Track> track_;            // tracks
  std::vector<S> reach_;                // tracks: the farthest from the hip
};
using FootLockStream = FootLockStreamT<float>;

}  // namespace nmd::infer
