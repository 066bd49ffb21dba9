// Whole BVH clips through a trained model, by way of nmd::infer: this is the
// thin adapter between motions (io) and the inference library's frames, so
// that a trained model runs through one implementation whether a game embeds
// it or `nmd transfer`, `encode` and `eval` run it (spec "Inference").
//
// The walk of one clip, each step once:
//   read (io::read_bvh, the caller)
//   -> at_model_rate: resample to the model's 30 fps, at the boundary
//   -> check_skeleton: the model's joints, hierarchy and channels
//   -> io::motion_to_features: raw unit quaternions, 4 J x F, sign-continuous
//      (and io::grounded_channels below them for a model with them: D x F)
//   -> infer::Session: z-score, encode, decode, de-normalise, blend the
//      windows in raw units (infer/session.hpp)
//   -> infer::FootLock (unless options.foot_lock is off): the feet pinned
//      where the content clip plants them, by IK of the legs (rig.hpp)
//   -> io::features_to_motion on the content clip at 30 fps
//   -> back to the content clip's own rate (the other boundary), its rotations
//      into a copy of the content clip, whose root trajectory, constant
//      channels, length and frame rate the result keeps
//   -> write (io::write_bvh, the caller).
// Dimensions: D features, T window frames, F clip frames, S style code,
// C content code, n content segments per window.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "nmd/core/types.hpp"
#include "nmd/infer/foot_lock.hpp"
#include "nmd/infer/model.hpp"
#include "nmd/infer/session.hpp"
#include "nmd/io/model_data.hpp"
#include "nmd/io/motion.hpp"
#include "nmd/transfer/rig.hpp"

namespace nmd {

// A trained model ready for clips: the inference weights and the motion data
// (skeleton, feature layout, statistics, labels), read from one checkpoint.
struct ClipModel {
  infer::Model weights;
  io::ModelData data;
};

// Throws IoError naming the file and what is wrong with it.
std::unique_ptr<ClipModel> load_clip_model(const std::string& path);
// The same from the file's bytes (name labels the messages; for the fuzzers).
std::unique_ptr<ClipModel> load_clip_model_bytes(std::vector<unsigned char> bytes,
                                                 const std::string& name);

struct TransferOptions {
  Index hop = 8;          // window hop in frames (at 30 fps), 1 <= hop <= T
  double strength = 1.0;  // 0: the content clip's own style code, 1: the style clip's
  // How a strength between 0 and 1 mixes the two styles: true, the outputs of
  // the two codes joint by joint (two decodes); false, one decode of the
  // blended code (infer/style.hpp says why outputs are the default).
  bool blend_outputs = true;
  // Pin the feet where the content clip plants them (infer/foot_lock.hpp),
  // on the content clip's own skeleton (make_rig) at 30 fps.
  bool foot_lock = true;
  // Pin their height too (the content's planted height). Off ("planar"): the
  // decoded height is kept above the ground and only the sliding is removed,
  // which keeps more of the style's leg posture (docs/grounding.md).
  bool foot_lock_height = true;
  // Before the lock, move the root down (or up) by the decoded feet's float
  // over the content's planted height (FootLockT::ground_root), so that the
  // lock does not straighten the decoded legs to reach the ground; the
  // output's root height is then the lowered one (`--foot-lock-root
  // lowered`, the default). Off (`--foot-lock-root content`): the content
  // clip's root height, the lock's legs reaching down to the content's feet.
  bool foot_lock_root = true;
  // Anchor each stance where it moves the decoded foot least
  // (FootLockOptions::anchor_mean, `--foot-lock-anchor mean`, the default);
  // off, at the output's landing spot (`--foot-lock-anchor landing`).
  bool foot_lock_anchor_mean = true;
  // > 0: lock as a stream does (infer::FootLockStream, `--foot-lock-stream
  // N`): frame by frame, each output frame seeing N content frames ahead (a
  // stream's delay) and none of the output's future, the root lowered
  // causally with foot_lock_root; the decode stays the whole clip's. The
  // clip's last content frame is held for the last N pushes. 0: the
  // whole-clip lock. Not with contacts_model (the stream locks on the
  // content's contacts) and its anchor is its own (foot_lock_anchor_mean is
  // not read).
  Index foot_lock_stream = 0;
  // Before the lock, turn the root so that the output's mean sideways lean
  // of the pelvis is the content clip's (infer/side_lean.hpp, `--side-lean
  // content`); off (`--side-lean model`), the decoded lean.
  bool keep_side_lean = false;
  // With keep_side_lean: only the pelvis tilts, the spine and the upper legs
  // keep their world rotations (`--side-lean pelvis`).
  bool side_lean_pelvis_only = false;
  // The output's root path and heading from the model (`nmd transfer --root
  // model`, a checkpoint with root channels): the decoded yaw rate and planar
  // velocity integrated from the content's first frame (integrate_root,
  // io/feature_convention.hpp), the decoded height taken as it is. Off: the
  // content clip's path and heading, as before. With the foot lock on, the
  // contacts are labelled on the content's legs moved along that path.
  bool root_model = false;
  // The foot lock's contacts from the model (`nmd transfer --contacts
  // model`, a checkpoint with a contact channel per foot joint): a joint is
  // planted where its decoded channel is above 1/2. Off: the content clip's
  // contacts (contacts::label), as before.
  bool contacts_model = false;
};

// Seconds spent in each step of Stylizer's calls, summed over calls (the
// breakdown of `nmd transfer --timings`); a stylizer adds to the one given to
// set_timings. Plain doubles: one per thread, added up by the caller.
struct TransferTimings {
  double prepare = 0;    // at_model_rate, check_skeleton, motion -> raw quaternion frames
  double style = 0;      // Session::encode_style (style codes, and the own code of strength < 1)
  double model = 0;      // Session::transfer: content encoding, decoding, window blend
  double rig = 0;        // the foot lock's rig of the content clip (make_rig) and FootLock::init
  double foot_lock = 0;  // root translations and FootLock::apply
  double convert = 0;    // features -> motion, back to the clip's rate, into the content clip
  TransferTimings& operator+=(const TransferTimings& o);
};

// One per thread: a Stylizer owns an inference Session; the ClipModel it reads
// may be shared by any number of them.
class Stylizer {
 public:
  // The model is borrowed and must outlive the stylizer.
  explicit Stylizer(const ClipModel& model);

  // Throws ValueError naming the joints that differ when `motion`'s skeleton is
  // not the model's (names, hierarchy and channels). `what` names the clip.
  void check_skeleton(const io::Motion& motion, const std::string& what) const;

  // The unit style code (S) of a clip: the mean of its windows' codes, re-normalised.
  Vector style_code(const io::Motion& clip, Index hop = 8, const std::string& what = "clip");
  // The content codes mu of every window of a clip, (n*C) x windows (segment k
  // of a window in rows [k*C, (k+1)*C)), and the window starts (frames at 30 fps).
  Matrix content_codes(const io::Motion& clip, Index hop, std::vector<Index>* starts = nullptr,
                       const std::string& what = "clip");

  // The content clip performed in the style `style` (a unit code; blended with
  // the content clip's own code by options.strength), on the content clip's
  // skeleton, with its root trajectory, frame rate and length.
  io::Motion transfer(const io::Motion& content, const Vector& style,
                      const TransferOptions& options, const std::string& what = "content clip");
  io::Motion transfer(const io::Motion& content, const io::Motion& style_clip,
                      const TransferOptions& options);

  const ClipModel& model() const { return model_; }
  // Adds each call's step times to *t from now on (null: no timing).
  void set_timings(TransferTimings* t) { timings_ = t; }

 private:
  // The clip at 30 fps, checked, as raw quaternion frames (D x F floats, frame
  // f in column f: the Session's layout), the grounded channels below the
  // quaternions for a model with them.
  MatrixT<float> frames_of(const io::Motion& clip30, const std::string& what) const;
  infer::Session& session(Index hop);

  // lock_ ready for `rig` and clips of `frames` frames: initialised again only
  // when the rig or the options differ from the last clip's or the clip is
  // longer than any before (apply() keeps nothing from one clip to the next,
  // so a reused lock gives the same result as a fresh one).
  // The stream's lock over a whole clip (TransferOptions::foot_lock_stream):
  // root 3 x F and xq, yq D x F at 30 fps; yq locked in place and, with
  // foot_lock_root, the lowered root written into `lowered` (3 x F).
  void stream_lock(const RigD& rig, const MatrixD& root, const MatrixD& xq, MatrixD& yq,
                   double frame_time, const TransferOptions& options, MatrixD& lowered,
                   const std::string& what);
  infer::FootLockT<double>& foot_lock(const RigD& rig, Index frames,
                                      const infer::FootLockOptions& options,
                                      const std::string& what);

  const ClipModel& model_;
  infer::Session session_;
  Index session_hop_ = 0;  // the hop session_ was initialised with (0: none)
  infer::FootLockT<double> lock_;
  RigD lock_rig_;                        // the rig lock_ was initialised with
  infer::FootLockOptions lock_options_;  // and its options
  Index lock_frames_ = 0;                // and its max_frames (0: not initialised)
  TransferTimings* timings_ = nullptr;
};

// --root model (TransferOptions::root_model) for a layout with root channels:
// the output's world root path integrated from its decoded root channels
// (output: D x F raw features, the root quaternion with the content's
// heading, as Session::transfer gives it back), from the content clip's
// first frame (its heading and world root position; content30 at the
// model's rate). The output's and the content's (content_q: 4 J x F) root
// quaternions are turned onto the integrated heading. Returns 3 x F: the
// integrated path less the content's world root path, what the root's
// position channels gain.
MatrixD integrate_model_root(const io::FeatureLayout& layout, const io::Motion& content30,
                             MatrixD& content_q, MatrixD& output);

// The clip at the model's 30 fps: itself when it already is, else resampled.
io::Motion at_model_rate(const io::Motion& clip);

}  // namespace nmd
