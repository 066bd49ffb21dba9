// Whole clips through nmd::infer (stylizer.hpp): the boundaries (rate,
// skeleton, features <-> motion) around one inference Session.
#include "nmd/transfer/stylizer.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "nmd/core/error.hpp"
#include "nmd/infer/foot_lock.hpp"
#include "nmd/infer/foot_lock_stream.hpp"
#include "nmd/infer/side_lean.hpp"
#include "nmd/infer/style.hpp"
#include "nmd/infer/window.hpp"
#include "nmd/io/feature_convention.hpp"
#include "nmd/io/features.hpp"
#include "nmd/io/kinematics.hpp"
#include "nmd/io/resample.hpp"
#include "nmd/io/safetensors.hpp"
#include "nmd/transfer/rig.hpp"

namespace nmd {
namespace {

constexpr double kModelFps = 30.0;

bool at_rate(const io::Motion& m, double fps) {
  return std::abs(m.fps() - fps) < 1e-6;
}

// Throws ValueError for a failed inference call; `what` names the clip.
void check(const infer::Status& s, const std::string& what) {
  if (!s) throw ValueError(cat(what, ": ", s.message));
}

// Adds the seconds from construction to destruction to *sum (nothing when
// sum is null: timing off costs one branch).
class Timed {
 public:
  explicit Timed(double* sum) : sum_(sum) {
    if (sum_ != nullptr) start_ = std::chrono::steady_clock::now();
  }
  ~Timed() {
    if (sum_ != nullptr)
      *sum_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  Timed(const Timed&) = delete;
  Timed& operator=(const Timed&) = delete;

 private:
  double* sum_;
  std::chrono::steady_clock::time_point start_;
};

// Field by field: a rig derived again from a clip of the same performer is
// equal to the last one, and the lock initialised for it can be reused.
bool same_rig(const RigD& a, const RigD& b) {
  auto same_quats = [](const std::vector<RigD::Quat>& x, const std::vector<RigD::Quat>& y) {
    if (x.size() != y.size()) return false;
    for (std::size_t i = 0; i < x.size(); ++i)
      if (x[i].coeffs() != y[i].coeffs()) return false;
    return true;
  };
  if (a.parents != b.parents || a.offsets != b.offsets || !same_quats(a.pre, b.pre) ||
      a.above_rotation.coeffs() != b.above_rotation.coeffs() ||
      a.above_translation != b.above_translation || a.up != b.up || a.unit_scale != b.unit_scale ||
      a.legs.size() != b.legs.size())
    return false;
  for (std::size_t l = 0; l < a.legs.size(); ++l) {
    const RigD::Leg &x = a.legs[l], &y = b.legs[l];
    if (x.upper != y.upper || x.lower != y.lower || x.foot != y.foot || x.toe != y.toe)
      return false;
  }
  return true;
}

bool same_options(const infer::FootLockOptions& a, const infer::FootLockOptions& b) {
  return a.thresholds.height == b.thresholds.height && a.thresholds.speed == b.thresholds.speed &&
         a.blend == b.blend && a.reach_epsilon == b.reach_epsilon && a.slack == b.slack &&
         a.pin_height == b.pin_height && a.anchor_mean == b.anchor_mean;
}

}  // namespace

TransferTimings& TransferTimings::operator+=(const TransferTimings& o) {
  prepare += o.prepare;
  style += o.style;
  model += o.model;
  rig += o.rig;
  foot_lock += o.foot_lock;
  convert += o.convert;
  return *this;
}

io::Motion at_model_rate(const io::Motion& clip) {
  return at_rate(clip, kModelFps) ? clip : io::resample(clip, kModelFps);
}

std::unique_ptr<ClipModel> load_clip_model(const std::string& path) {
  // One read of the file: the inference library parses the weights from the
  // bytes, io the motion data from the same bytes.
  std::vector<unsigned char> bytes;
  const Status read = read_file_bytes(path, bytes, io::kMaxSafetensorsBytes);
  if (!read) throw IoError(cat("checkpoint ", path, ": ", read.message));
  return load_clip_model_bytes(std::move(bytes), path);
}

std::unique_ptr<ClipModel> load_clip_model_bytes(std::vector<unsigned char> bytes,
                                                 const std::string& name) {
  auto m = std::make_unique<ClipModel>();
  const infer::Status s = m->weights.load_buffer(bytes.data(), bytes.size());
  if (!s) throw IoError(cat(name, ": ", m->weights.error()));
  const io::Checkpoint c = io::Checkpoint::from_bytes(std::move(bytes), name);
  m->data = io::read_model_data(c, m->weights.config().features);
  return m;
}

Stylizer::Stylizer(const ClipModel& model) : model_(model) {}

infer::Session& Stylizer::session(Index hop) {
  if (hop != session_hop_) {
    infer::SessionOptions o;
    o.hop = hop;
    const infer::Status s = session_.init(model_.weights, o);
    if (!s)
      throw UsageError(cat("transfer: ", s.message, " (hop ", hop,
                           ", T = ", model_.weights.config().frames, ")"));
    session_hop_ = hop;
  }
  return session_;
}

void Stylizer::check_skeleton(const io::Motion& motion, const std::string& what) const {
  const io::Skeleton& want = model_.data.layout.skeleton;
  const io::Skeleton& got = motion.skeleton;
  std::string diff;
  int shown = 0;
  auto note = [&](const std::string& s) {
    if (shown++ < 8) diff += (diff.empty() ? "" : "; ") + s;
  };
  const int n = std::max(want.num_joints(), got.num_joints());
  for (int j = 0; j < n; ++j) {
    if (j >= want.num_joints()) {
      note(cat("extra joint '", got.joint(j).name, "'"));
      continue;
    }
    if (j >= got.num_joints()) {
      note(cat("missing joint '", want.joint(j).name, "'"));
      continue;
    }
    const io::Joint& a = want.joint(j);
    const io::Joint& b = got.joint(j);
    if (a.name != b.name) {
      note(cat("joint ", j, " is '", b.name, "', the model expects '", a.name, "'"));
    } else if (a.parent != b.parent) {
      note(cat("joint '", a.name, "' has another parent"));
    } else if (a.channels != b.channels) {
      note(cat("joint '", a.name, "' has other channels"));
    }
  }
  if (!diff.empty()) {
    if (shown > 8) diff += cat("; and ", shown - 8, " more");
    throw ValueError(cat(what, ": the skeleton differs from the model's: ", diff));
  }
}

MatrixT<float> Stylizer::frames_of(const io::Motion& clip30, const std::string& what) const {
  check_skeleton(clip30, what);
  if (clip30.num_frames() < 1) throw ValueError(cat(what, ": the clip has no frames"));
  const io::FeatureLayout& layout = model_.data.layout;
  if (layout.dim() == layout.rotation_dim())
    return io::motion_to_features(clip30, layout).cast<float>();
  MatrixT<float> out(layout.dim(), clip30.num_frames());
  out.topRows(layout.rotation_dim()) = io::motion_to_features(clip30, layout).cast<float>();
  out.bottomRows(layout.dim() - layout.rotation_dim()) =
      io::grounded_channels(clip30, layout).cast<float>();
  return out;
}

Vector Stylizer::style_code(const io::Motion& clip, Index hop, const std::string& what) {
  MatrixT<float> x;
  {
    const Timed t(timings_ != nullptr ? &timings_->prepare : nullptr);
    x = frames_of(at_model_rate(clip), what);
  }
  const Timed t(timings_ != nullptr ? &timings_->style : nullptr);
  VectorT<float> code(model_.weights.config().style_dim);
  check(session(hop).encode_style(x.data(), x.cols(), code.data()), what);
  return code.cast<Scalar>();
}

infer::FootLockT<double>& Stylizer::foot_lock(const RigD& rig, Index frames,
                                              const infer::FootLockOptions& options,
                                              const std::string& what) {
  if (lock_frames_ == 0 || frames > lock_frames_ || !same_options(options, lock_options_) ||
      !same_rig(rig, lock_rig_)) {
    // Sized for the longest clip so far: a shorter clip after it reuses the buffers.
    const Index capacity = std::max(frames, lock_frames_);
    lock_frames_ = 0;  // until init succeeds
    check(lock_.init(rig, capacity, options), what);
    lock_rig_ = rig;
    lock_options_ = options;
    lock_frames_ = capacity;
  }
  return lock_;
}

void Stylizer::stream_lock(const RigD& rig, const MatrixD& root, const MatrixD& xq, MatrixD& yq,
                           double frame_time, const TransferOptions& options, MatrixD& lowered,
                           const std::string& what) {
  infer::FootLockOptions lock_options;
  lock_options.pin_height = options.foot_lock_height;
  infer::FootLockStreamT<double> lock;
  const Index lookahead = options.foot_lock_stream, F = xq.cols();
  check(lock.init(rig, lookahead, frame_time, lock_options), what);
  for (Index t = 0; t < F + lookahead; ++t) {
    // Content frame t (the last one held once the clip has ended), output frame
    // e = t - N; before e = 0 the lock neither reads nor writes the output.
    const Index c = std::min(t, F - 1), e = std::max<Index>(t - lookahead, 0);
    check(lock.push(root.col(c).data(), xq.col(c).data(), yq.col(e).data(), yq.col(e).data(),
                    nullptr, options.foot_lock_root ? lowered.col(e).data() : nullptr),
          what);
  }
}

Matrix Stylizer::content_codes(const io::Motion& clip, Index hop, std::vector<Index>* starts,
                               const std::string& what) {
  const infer::ModelConfig& c = model_.weights.config();
  MatrixT<float> x = frames_of(at_model_rate(clip), what);
  const Index t = c.frames, frames = x.cols();
  if (frames < t) {
    // Reflection padding (..., 2, 1, 0, 1, 2, ... at the end), as the Session
    // pads a short clip for transfer.
    MatrixT<float> padded(x.rows(), t);
    for (Index i = 0; i < t; ++i) padded.col(i) = x.col(infer::detail::reflected(i, frames));
    x = padded;
  }
  std::vector<Index> window_starts;
  for (Index at = 0; at + t <= x.cols(); at += hop) window_starts.push_back(at);
  if (window_starts.back() + t < x.cols()) window_starts.push_back(x.cols() - t);
  infer::Session& s = session(hop);
  MatrixT<float> codes(c.content_dim * c.content_segments,
                       static_cast<Index>(window_starts.size()));
  for (std::size_t w = 0; w < window_starts.size(); ++w)
    check(s.content_codes(x.data(), x.cols(), window_starts[w],
                          codes.col(static_cast<Index>(w)).data()),
          what);
  if (starts != nullptr) *starts = window_starts;
  return codes.cast<Scalar>();
}

io::Motion Stylizer::transfer(const io::Motion& content, const Vector& style,
                              const TransferOptions& options, const std::string& what) {
  const infer::ModelConfig& c = model_.weights.config();
  const io::FeatureLayout& layout = model_.data.layout;
  if (options.root_model && !layout.root_channels)
    throw UsageError(cat(what,
                         ": --root model needs a checkpoint with root channels (trained with "
                         "nmd train --grounded-channels); this one has none: use --root content"));
  if (options.foot_lock_stream < 0 ||
      (options.foot_lock_stream > 0 && (!options.foot_lock || options.contacts_model)))
    throw UsageError(cat(what, ": the stream's foot lock (lookahead ", options.foot_lock_stream,
                         ") needs the foot lock on the content's contacts and a lookahead >= 0"));
  if (options.contacts_model && (!options.foot_lock || layout.contact_joints.empty()))
    throw UsageError(cat(what,
                         ": --contacts model needs the foot lock and a checkpoint with contact "
                         "channels (trained with nmd train --grounded-channels)"));
  if (style.size() != c.style_dim)
    throw ShapeError(
        cat("transfer: a style code of ", style.size(), " entries, the model's has ", c.style_dim));
  if (!(options.strength >= 0.0 && options.strength <= 1.0))
    throw UsageError(cat("transfer: strength must be in [0, 1], got ", options.strength));
  // Where a step's seconds go (null: not timed).
  auto in = [this](double TransferTimings::*step) {
    return timings_ != nullptr ? &(timings_->*step) : nullptr;
  };
  io::Motion content30;
  MatrixT<float> x;
  {
    const Timed t(in(&TransferTimings::prepare));
    content30 = at_model_rate(content);
    x = frames_of(content30, what);
  }
  infer::Session& s = session(options.hop);
  VectorT<float> code = style.cast<float>();
  VectorT<float> own;
  const float a = static_cast<float>(options.strength);
  const bool two_decodes = options.blend_outputs && a > 0.0f && a < 1.0f;
  if (a < 1.0f) {
    // Mixed with the content clip's own style code (infer/style.hpp).
    const Timed t(in(&TransferTimings::style));
    own.resize(c.style_dim);
    check(s.encode_style(x.data(), x.cols(), own.data()), what);
    if (!two_decodes)
      check(infer::blend_styles(own.data(), code.data(), a, c.style_dim, code.data()), what);
  }
  MatrixT<float> y(x.rows(), x.cols());
  {
    const Timed t(in(&TransferTimings::model));
    check(s.transfer(x.data(), x.cols(), code.data(), y.data()), what);
    if (two_decodes) {
      MatrixT<float> y_own(x.rows(), x.cols());
      check(s.transfer(x.data(), x.cols(), own.data(), y_own.data()), what);
      // Joint by joint; the grounded channels after the quaternions linearly.
      const Index Q = layout.rotation_dim(), D = layout.dim();
      for (Index f = 0; f < y.cols(); ++f) {
        check(infer::blend_motions(y_own.col(f).data(), y.col(f).data(), a, Q / 4, y.col(f).data()),
              what);
        y.col(f).segment(Q, D - Q) =
            (1.0f - a) * y_own.col(f).segment(Q, D - Q) + a * y.col(f).segment(Q, D - Q);
      }
    }
  }
  const Index Q = layout.rotation_dim();
  MatrixD yd = y.cast<double>();
  MatrixD root = root_translations(layout, content30);  // 3 x F, the root's local translation
  MatrixD xq = x.topRows(Q).cast<double>();             // the content's quaternions
  MatrixD shift;  // 3 x F: --root model's world path less the content's
  if (options.root_model) {
    const Timed t(in(&TransferTimings::convert));
    shift = integrate_model_root(layout, content30, xq, yd);
    root += shift;
  }
  MatrixD yq = yd.topRows(Q);
  // The content clip's skeleton (its offsets, its constant channels from
  // frame 0), for the side lean and the foot lock.
  RigD rig;
  if (options.foot_lock || options.keep_side_lean) {
    const Timed t(in(&TransferTimings::rig));
    try {
      rig = make_rig(layout, content30.skeleton, content30.frame(0));
    } catch (const ValueError& e) {
      throw ValueError(
          cat(what, ": foot lock: ", e.what(), " (--no-foot-lock --side-lean model turns it off)"));
    }
  }
  if (options.keep_side_lean) {
    const Timed t(in(&TransferTimings::foot_lock));
    check(infer::keep_side_lean<double>(rig, xq.data(), yq.data(), xq.cols(), yq.data(), nullptr,
                                        options.side_lean_pelvis_only),
          what);
  }
  // The root the lock runs on: lowered by it unless --foot-lock-root content.
  MatrixD lowered = root;
  if (options.foot_lock && options.foot_lock_stream > 0) {
    const Timed t(in(&TransferTimings::foot_lock));
    stream_lock(rig, root, xq, yq, content30.frame_time, options, lowered, what);
  } else if (options.foot_lock) {
    // The content clip's contacts, its root trajectory, which the output keeps.
    infer::FootLockT<double>* lock = nullptr;
    {
      const Timed t(in(&TransferTimings::rig));
      infer::FootLockOptions lock_options;
      lock_options.pin_height = options.foot_lock_height;
      lock_options.anchor_mean = options.foot_lock_anchor_mean;
      lock = &foot_lock(rig, x.cols(), lock_options, what);
    }
    const Timed t(in(&TransferTimings::foot_lock));
    std::vector<unsigned char> labels;
    if (options.contacts_model) {
      // The decoded contact rows, planted above 1/2, in the lock's track
      // order (each leg's ankle, then its toe: the contact joints' order).
      const Index K = layout.contact_dim(), F = yd.cols();
      if (K != 2 * static_cast<Index>(lock->rig().legs.size()))
        throw ValueError(cat(what, ": --contacts model: ", K, " contact channels for ",
                             lock->rig().legs.size(), " legs of ankle and toe"));
      labels.resize(static_cast<std::size_t>(K * F));
      for (Index k = 0; k < K; ++k)
        for (Index f = 0; f < F; ++f)
          labels[static_cast<std::size_t>(k * F + f)] = yd(layout.contact_row() + k, f) > 0.5;
    }
    const unsigned char* planted = labels.empty() ? nullptr : labels.data();
    if (options.foot_lock_root)
      check(lock->ground_root(root.data(), xq.data(), yq.data(), xq.cols(), content30.frame_time,
                              lowered.data(), planted),
            what);
    check(lock->apply(root.data(), xq.data(), yq.data(), xq.cols(), content30.frame_time, yq.data(),
                      planted, lowered.data()),
          what);
  }
  if (options.foot_lock && options.foot_lock_root) {
    // The lowered root goes into the output through `shift`, as --root model's path does.
    if (shift.size() == 0) shift = MatrixD::Zero(3, root.cols());
    shift += lowered - root;
  }

  const Timed t(in(&TransferTimings::convert));
  io::Motion out30 = io::features_to_motion(yq, model_.data.layout, content30);
  const io::Joint& root_joint = layout.skeleton.joint(layout.root >= 0 ? layout.root : 0);
  if (shift.size() > 0)
    for (Index f = 0; f < out30.num_frames(); ++f)
      for (int axis = 0; axis < 3; ++axis)
        if (root_joint.position_column[static_cast<std::size_t>(axis)] >= 0)
          out30.values(f, root_joint.position_column[static_cast<std::size_t>(axis)]) +=
              shift(axis, f);
  // Back at the content clip's rate, its rotations go into a copy of the
  // content clip: trajectory, constant channels, length and rate stay its own.
  const io::Motion back = at_rate(content, kModelFps) ? out30 : io::resample(out30, content.fps());
  const Index frames = std::min(back.num_frames(), content.num_frames());
  io::Motion result = content;
  for (int j : model_.data.layout.rotating) {
    const io::Joint& joint = model_.data.layout.skeleton.joint(j);
    for (int r = 0; r < joint.num_rotations; ++r) {
      const int col = joint.rotation_column[static_cast<std::size_t>(r)];
      result.values.col(col).head(frames) = back.values.col(col).head(frames);
    }
  }
  // --root model's path, --foot-lock-root's height: only the axes that moved
  // (the others keep the content's own values, not their resampled round trip).
  if (shift.size() > 0)
    for (int axis = 0; axis < 3; ++axis) {
      const int col = root_joint.position_column[static_cast<std::size_t>(axis)];
      if (col >= 0 && shift.row(axis).cwiseAbs().maxCoeff() > 0)
        result.values.col(col).head(frames) = back.values.col(col).head(frames);
    }
  return result;
}

MatrixD integrate_model_root(const io::FeatureLayout& layout, const io::Motion& content30,
                             MatrixD& content_q, MatrixD& output) {
  if (!layout.root_channels || layout.heading_joint < 0 || layout.root < 0)
    throw ValueError("integrate_model_root: the layout has no root channels");
  if (output.rows() != layout.dim() || content_q.rows() != layout.rotation_dim() ||
      content_q.cols() != output.cols() || content30.num_frames() < output.cols())
    throw ShapeError(cat("integrate_model_root: output ", shape_str(output), ", content ",
                         shape_str(content_q), " for ", layout.dim(), " features"));
  const Index F = output.cols(), D = output.rows(), k = 4 * layout.heading_joint;
  const io::Pose pose = io::forward_kinematics(content30);
  // The content's heading and world path, frame by frame (the session gave
  // the output's root the content's heading back).
  std::vector<double> psi_content(static_cast<std::size_t>(F)), psi(static_cast<std::size_t>(F));
  MatrixD path(3, F);
  for (Index f = 0; f < F; ++f)
    psi_content[static_cast<std::size_t>(f)] =
        io::convention::facing_yaw(content_q.col(f).data() + k, layout.side_axis.data());
  const Eigen::Vector3d p0 = pose.position(0, layout.root);
  io::convention::integrate_root(output.data() + layout.root_row(), static_cast<long>(D),
                                 static_cast<long>(F), content30.frame_time, psi_content[0], p0.x(),
                                 p0.z(), psi.data(), path.data());
  MatrixD shift(3, F);
  for (Index f = 0; f < F; ++f) {
    const std::size_t i = static_cast<std::size_t>(f);
    // The root's heading: R_y(psi_model - psi_content) on both the output and
    // the content (whose legs the foot lock labels along the model's path).
    io::convention::yaw_times(psi[i] - psi_content[i], output.col(f).data() + k,
                              output.col(f).data() + k);
    io::convention::yaw_times(psi[i] - psi_content[i], content_q.col(f).data() + k,
                              content_q.col(f).data() + k);
    const Eigen::Vector3d p = pose.position(f, layout.root);
    for (int axis = 0; axis < 3; ++axis)
      shift(axis, f) =
          path(axis, f) - p[axis];  // (a column assignment trips gcc 12's -Warray-bounds)
  }
  return shift;
}

io::Motion Stylizer::transfer(const io::Motion& content, const io::Motion& style_clip,
                              const TransferOptions& options) {
  return transfer(content, style_code(style_clip, options.hop, "style clip"), options);
}

}  // namespace nmd
