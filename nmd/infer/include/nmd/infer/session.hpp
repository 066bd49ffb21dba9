// Whole clips through a loaded model: the style code of a clip and the
// transfer of a content clip to a style, with the windowing and blending of
// `nmd transfer` (windows of T frames every hop frames, the last one ending at
// the clip's end; triangular weights; quaternions hemisphere-aligned, summed and
// re-normalised; clips shorter than T reflection-padded and cropped back).
// Buffers are sized by init(); every later call is noexcept and allocation-free.
// One Session per thread: a Session is not shared, the Model it reads may be.
//
// Clip layout: F frames of D floats, frame f at clip + f * D; a frame is the J
// unit quaternions (w, x, y, z) of Model::joint_names() in that order (local
// rotations, any sign: inputs are made sign-continuous as the training data
// was). Outputs are unit quaternions in the same layout. A model with
// grounded channels (ModelConfig::root_channels, contact_channels) reads and
// writes them after the quaternions, D = 4 J + R + K floats a frame (the
// input's from io::grounded_channels; the output's blended linearly, the
// root channels in the facing frame for integrate_root). A model trained on
// heading-free features (Model::heading_joint) reads each frame's root
// rotation without its heading, and the output's root takes the content
// frame's heading back: the path and the facing are the content clip's.
#pragma once

#include <algorithm>
#include <cstring>

#include "nmd/infer/window.hpp"

namespace nmd::infer {

struct SessionOptions {
  Index hop = 8;  // window hop in frames (nmd transfer's default), 1 <= hop <= T
};

class Session {
 public:
  // Sizes the buffers for `model` (allocates; the model must stay loaded and
  // outlive the session).
  Status init(const Model& model, const SessionOptions& options = {}) noexcept {
    model_ = nullptr;
    if (!model.loaded()) return Status::failure(Code::kNotReady, "the model is not loaded");
    const ModelConfig& c = model.config();
    if (options.hop < 1 || options.hop > c.frames)
      return Status::failure(Code::kInvalidArgument, "the window hop must be in [1, T]");
    D_ = c.features, Q_ = c.rotation_features(), T_ = c.frames, S_ = c.style_dim;
    hop_ = options.hop;
    runner_.init(model);
    batch_.init(model, kBatchWindows, hop_);
    span_.resize(D_, batch_.max_span(hop_));
    starts_.resize(kBatchWindows, 1);
    window_.resize(D_, T_);
    prev_.resize(D_, 1);
    fixed_.resize(D_, 1);
    code_.resize(S_, 1);
    model_ = &model;
    return Status::success();
  }

  // The unit style code (S floats) of a clip of `frames` frames: the mean of
  // its windows' unit codes, re-normalised.
  Status encode_style(const float* clip, Index frames, float* code) noexcept {
    Status s = check(clip, frames, code);
    if (!s) return s;
    detail::MMap sum(code, S_, 1);
    sum.setZero();
    const Index windows = num_windows(frames);
    for (Index w = 0; w < windows; ++w) {
      if (!(s = load_window(clip, frames, w))) return s;
      runner_.encode_style(window_.data(), code_.data());
      sum += code_;
    }
    sum /= static_cast<float>(windows);
    const float n = sum.norm();
    if (!(n > 1e-12f)) return Status::failure(Code::kNumericError, "the window codes cancel out");
    sum /= n;
    return Status::success();
  }

  // out (frames x D floats) = the content clip performed in the style of
  // `style_code` (S floats, a unit code from encode_style or a blend of such).
  // out must not overlap content.
  Status transfer(const float* content, Index frames, const float* style_code,
                  float* out) noexcept {
    Status s = check(content, frames, out);
    if (!s) return s;
    if (style_code == nullptr)
      return Status::failure(Code::kInvalidArgument, "the style code is null");
    if (!detail::CMap(style_code, S_, 1).allFinite())
      return Status::failure(Code::kNumericError, "the style code has non-finite entries");
    std::fill(out, out + frames * D_, 0.0f);  // out accumulates the weighted windows
    // The windows go through the model as the columns of batch_, in passes of
    // at most kBatchWindows; the windows are split evenly between the passes
    // so that no pass is left with a few (below 8 columns a product is a GEMV
    // per column). The blend adds the windows in clip order, as one at a time
    // would.
    const Index windows = num_windows(frames);
    const Index passes = (windows + kBatchWindows - 1) / kBatchWindows;
    const Index per_pass = (windows + passes - 1) / passes;
    span_first_ = span_end_ = 0;
    for (Index w0 = 0; w0 < windows; w0 += per_pass) {
      const Index B = std::min(per_pass, windows - w0);
      const Index first = window_start(frames, w0);
      if (!(s = load_span(content, frames, first, window_start(frames, w0 + B - 1) + T_))) return s;
      for (Index b = 0; b < B; ++b) starts_[b] = window_start(frames, w0 + b) - first;
      batch_.run(span_.data(), span_end_ - span_first_, starts_.data(), B, style_code);
      for (Index b = 0; b < B; ++b) {
        const Index start = window_start(frames, w0 + b);
        const Index count = std::min(T_, frames - start);  // a padded window is cropped
        for (Index k = 0; k < count; ++k)
          blend_add(batch_.frame(b, k), triangle(k), out + (start + k) * D_);
      }
    }
    for (Index f = 0; f < frames; ++f) {
      blend_finish(out + f * D_, coverage(frames, f));
      if (model_->heading_joint() >= 0) {
        // The path's heading at frame f is the content frame's (validated above).
        float* root = out + f * D_ + 4 * model_->heading_joint();
        const float psi = io::convention::facing_yaw(content + f * D_ + 4 * model_->heading_joint(),
                                                     model_->side_axis());
        io::convention::restore_heading(root, psi);
      }
    }
    return Status::success();
  }

  // The content codes (C x n floats, segment k at code + k * C) of the window
  // starting at frame `start` (start + T <= frames), for tools and tests.
  Status content_codes(const float* clip, Index frames, Index start, float* code) noexcept {
    Status s = check(clip, frames, code);
    if (!s) return s;
    if (start < 0 || start + T_ > frames)
      return Status::failure(Code::kInvalidArgument, "the window runs past the clip");
    if (!(s = fill_window(clip, start, frames))) return s;
    runner_.encode_content(window_.data());
    std::memcpy(code, runner_.codes().data(), sizeof(float) * runner_.codes().size());
    return Status::success();
  }

  bool ready() const noexcept { return model_ != nullptr; }
  // Bytes of this session's buffers (the model's weights not included).
  std::size_t memory_bytes() const noexcept {
    return runner_.bytes() + batch_.bytes() +
           sizeof(float) * static_cast<std::size_t>(window_.size() + prev_.size() + fixed_.size() +
                                                    code_.size() + span_.size()) +
           sizeof(Index) * static_cast<std::size_t>(starts_.size());
  }
  Index hop() const noexcept { return hop_; }

 private:
  // Validates a call's arguments and forgets the window of the previous call.
  Status check(const float* in, Index frames, const float* out) noexcept {
    have_ = -1;
    if (model_ == nullptr)
      return Status::failure(Code::kNotReady, "the session is not initialised");
    if (in == nullptr || out == nullptr)
      return Status::failure(Code::kInvalidArgument, "a clip or output pointer is null");
    if (frames < 1) return Status::failure(Code::kInvalidArgument, "the clip has no frames");
    return Status::success();
  }

  // Windows start every hop frames while they fit; one more ends at the clip's
  // end when the last regular one does not. A clip shorter than T has one.
  Index regular_windows(Index frames) const noexcept {
    return frames <= T_ ? 1 : (frames - T_) / hop_ + 1;
  }
  Index num_windows(Index frames) const noexcept {
    const Index r = regular_windows(frames);
    return frames > T_ && (r - 1) * hop_ + T_ < frames ? r + 1 : r;
  }
  Index window_start(Index frames, Index w) const noexcept {
    return w < regular_windows(frames) ? w * hop_ : frames - T_;
  }

  // The window blend of one frame: the quaternions hemisphere-aligned
  // (detail::blend_add), the grounded channels after them (Q_ on) summed as
  // they are; then divided by the weight, the quaternions re-normalised.
  void blend_add(const float* frame, float w, float* acc) const noexcept {
    detail::blend_add(frame, w, acc, Q_);
    for (Index i = Q_; i < D_; ++i) acc[i] += w * frame[i];
  }
  void blend_finish(float* acc, float weight) const noexcept {
    detail::blend_finish(acc, weight, Q_);
    for (Index i = Q_; i < D_; ++i) acc[i] /= weight;
  }

  // Never zero, so a frame covered once keeps its value (transfer.cpp).
  float triangle(Index k) const noexcept { return static_cast<float>(std::min(k + 1, T_ - k)); }

  // The sum of the triangular weights of the windows covering frame f.
  float coverage(Index frames, Index f) const noexcept {
    if (frames <= T_) return triangle(f);
    float sum = 0;
    const Index r = regular_windows(frames);
    const Index first = f >= T_ ? (f - T_ + hop_) / hop_ : 0;  // ceil((f - T + 1) / hop)
    for (Index w = first; w < r && w * hop_ <= f; ++w) sum += triangle(f - w * hop_);
    if (num_windows(frames) > r && f >= frames - T_) sum += triangle(f - (frames - T_));
    return sum;
  }

  // window_ = the z-scored frames [start, start + T) of the clip, made
  // sign-continuous from frame 0 on; a short clip is reflection-padded to T
  // (..., 2, 1, 0, 1, 2, ... at the end). Consecutive windows reuse the frames
  // they share, so every frame is prepared once per clip.
  Status load_window(const float* clip, Index frames, Index w) noexcept {
    if (frames >= T_) return fill_window(clip, window_start(frames, w), frames);
    Status s = fill_window(clip, 0, frames);
    if (!s) return s;
    for (Index i = frames; i < T_; ++i) window_.col(i) = window_.col(detail::reflected(i, frames));
    return Status::success();
  }

  // span_ columns [0, end - first) = the z-scored frames [first, end) of the
  // clip, sign-continuous from frame 0 on (end - first <= batch_.max_span).
  // Passes come in clip order and overlap: the frames the previous pass
  // prepared from `first` on move to the front, the rest are prepared, so
  // every frame is prepared once per clip. A clip shorter than T (one window,
  // first = 0, end = T) is reflection-padded to T.
  Status load_span(const float* clip, Index frames, Index first, Index end) noexcept {
    Index from = first;  // first frame still to prepare
    if (first < span_end_ && first >= span_first_) {
      const Index keep = span_end_ - first;
      std::memmove(span_.data(), span_.col(first - span_first_).data(),
                   sizeof(float) * static_cast<std::size_t>(keep * D_));
      from = span_end_;
    } else {
      span_end_ = 0;  // nothing kept: the chain of signs restarts at frame 0
      for (Index f = 0; f < first; ++f)
        if (!prepare(clip, f, nullptr)) return non_finite();
    }
    const Index last = std::min(end, frames);
    for (Index f = from; f < last; ++f)
      if (!prepare(clip, f, span_.col(f - first).data())) return non_finite();
    for (Index i = last; i < end; ++i)
      span_.col(i - first) = span_.col(detail::reflected(i, frames) - first);
    span_first_ = first, span_end_ = end;
    return Status::success();
  }

  // Prepares frame f of the clip after frame f - 1 (prev_), z-scored into z
  // (null: only the sign chain advances).
  bool prepare(const float* clip, Index f, float* z) noexcept {
    float yaw;
    if (!detail::prepare_frame(*model_, clip + f * D_, f > 0 ? prev_.data() : nullptr,
                               fixed_.data(), &yaw)) {
      span_first_ = span_end_ = 0;
      return false;
    }
    prev_ = fixed_;
    if (z != nullptr) detail::zscore(fixed_.data(), model_->mean(), model_->stddev(), z, D_);
    return true;
  }
  static Status non_finite() noexcept {
    return Status::failure(Code::kNumericError, "the clip has non-finite entries");
  }

  // window_ columns [0, min(T, frames - start)) = frames from `start` on.
  Status fill_window(const float* clip, Index start, Index frames) noexcept {
    const Index count = std::min(T_, frames - start);
    Index from = 0;  // first column still to prepare
    if (start == 0) {
      have_ = -1;
    } else if (have_ >= 0 && start > have_ && start < have_ + T_) {
      // Slide: the frames already prepared move to the front.
      const Index shift = start - have_;
      std::memmove(window_.data(), window_.data() + shift * D_,
                   sizeof(float) * static_cast<std::size_t>((T_ - shift) * D_));
      from = T_ - shift;
    } else if (have_ < 0 || start != have_) {
      // Not a forward slide: recompute the signs from the clip's start.
      have_ = -1;
      for (Index f = 0; f < start; ++f) {
        const float* prev = f > 0 ? prev_.data() : nullptr;
        float yaw;
        if (!detail::prepare_frame(*model_, clip + f * D_, prev, fixed_.data(), &yaw))
          return Status::failure(Code::kNumericError, "the clip has non-finite entries");
        prev_ = fixed_;
      }
    } else {
      return Status::success();  // the same window again
    }
    const Mat& mean = model_->mean();
    const Mat& sd = model_->stddev();
    for (Index k = from; k < count; ++k) {
      const Index f = start + k;
      const float* prev = f > 0 ? prev_.data() : nullptr;
      float yaw;
      if (!detail::prepare_frame(*model_, clip + f * D_, prev, fixed_.data(), &yaw)) {
        have_ = -1;
        return Status::failure(Code::kNumericError, "the clip has non-finite entries");
      }
      prev_ = fixed_;
      detail::zscore(fixed_.data(), mean, sd, window_.col(k).data(), D_);
    }
    have_ = start;
    return Status::success();
  }

  const Model* model_ = nullptr;
  Index D_ = 0, Q_ = 0, T_ = 0, S_ = 0, hop_ = 8;  // Q_: the quaternion rows, 4 J
  // Windows per pass of whole-clip transfer: a set-2 clip has about 16 at hop
  // 8; 16 columns make the recurrent products GEMMs while the gate buffer
  // (4H x 16 T floats, 1 MiB for the shipped model) stays in cache.
  static constexpr Index kBatchWindows = 16;

  detail::WindowRunner runner_;  // encode_style and content_codes: a window at a time
  detail::WindowBatch batch_;    // transfer: a clip's windows at once
  Mat span_;                     // D x max_span: the frames of a pass, z-scored
  Eigen::Matrix<Index, Eigen::Dynamic, 1> starts_;  // each window's first column in span_
  Index span_first_ = 0, span_end_ = 0;             // the clip frames span_ holds
  Mat window_;                                      // D x T: the current window, z-scored
  Mat prev_;         // D x 1: the last prepared frame, sign-fixed (raw)
  Mat fixed_;        // D x 1: scratch for one sign-fixed frame
  Mat code_;         // S x 1: one window's style code
  Index have_ = -1;  // start of the window in window_ (-1: none)
};

}  // namespace nmd::infer
