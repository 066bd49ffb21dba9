// Live stylisation: push_frame(frame) -> the stylised frame `delay` frames
// back. A window of T frames starts every hop frames (as in whole-clip
// transfer). The content encoder of every window in flight (ceil(T / hop) of
// them) takes one step per pushed frame, and the decoder of a window runs a
// segment at a time: segment k's content code reads the encoder's state at
// the segment's last frame, so its L = T / n decoder steps can run as soon as
// that frame is in, long before the window ends. A scheduler decodes at most
// ceil(n / hop) segments per frame (the rate they become ready), the windows
// that end soonest first, and whatever a window that ends on this frame still
// lacks: every frame costs about the same, no frame carries a whole window
// (docs/embedding.md, the latency table), and no delay is added
// (StreamOptions::spread = false decodes each window on its last frame). A model with
// one content segment (n = 1) has its code only at the window's end and
// decodes the window there, as a burst. A window decodes with the style set
// when its first segment is decoded (its first L frames in). Each output frame is the blend of the
// windows that cover it and have ended by the time it is emitted, with hat weights over the last
// delay + 1 frames of a window (rising from the window's oldest usable frame, falling to its
// newest), so consecutive windows cross-fade instead of switching. delay = T - 1 uses every
// covering window with nmd transfer's triangular weights: the stream then equals whole-clip
// transfer frame for frame (up to the clip's last delay frames, which a stream has not emitted).
// delay = hop - 1 is the shortest (one window per frame, no cross-fade).
//
// Frames are laid out as in session.hpp (J unit quaternions, w x y z). The
// first T - 1 pushes are the warm-up: no window has ended, and push_frame
// passes the (delayed) input frame through with stylised = false.
// One Stream per character; it is not shared, its Model may be.
#pragma once

#include <algorithm>
#include <cstring>
#include <vector>

#include "nmd/infer/window.hpp"

namespace nmd::infer {

struct StreamOptions {
  Index hop = 8;     // a window every hop frames, 1 <= hop <= T
  Index delay = -1;  // frames between input and output, hop - 1 <= delay <= T - 1;
                     // -1: 2 hop - 1 (two windows cross-fade on every frame), at most T - 1
  // Decode each window a segment at a time as its frames come in (every
  // frame costs about the same), or all of it on its last frame (a lower
  // mean per frame, but every hop-th frame carries a window's decoder). The
  // output is the same.
  bool spread = true;
};

class Stream {
 public:
  // Sizes the buffers (allocates; the model must outlive the stream). The
  // style starts unset: push_frame refuses frames until set_style.
  Status init(const Model& model, const StreamOptions& options = {}) noexcept {
    model_ = nullptr;
    if (!model.loaded()) return Status::failure(Code::kNotReady, "the model is not loaded");
    const ModelConfig& c = model.config();
    D_ = c.features, T_ = c.frames, S_ = c.style_dim, hop_ = options.hop;
    if (hop_ < 1 || hop_ > T_)
      return Status::failure(Code::kInvalidArgument, "the window hop must be in [1, T]");
    delay_ = options.delay < 0 ? std::min(2 * hop_ - 1, T_ - 1) : options.delay;
    if (delay_ < hop_ - 1 || delay_ > T_ - 1)
      return Status::failure(Code::kInvalidArgument,
                             "the stream delay must be in [hop - 1, T - 1] frames");
    runner_.init(model);
    H_ = c.hidden, n_ = c.content_segments, L_ = c.segment_frames();
    slots_ = (T_ + hop_ - 1) / hop_;
    starts_.assign(static_cast<std::size_t>(slots_), -1);
    x_.resize(D_, 1);
    projection_.resize(4 * H_, 1);
    h_.resize(H_, slots_);
    c_.resize(H_, slots_);
    h_next_.resize(H_, slots_);
    c_next_.resize(H_, slots_);
    segment_h_.resize(H_, n_ * slots_);
    decoder_h_.resize(H_, slots_);
    slot_style_.resize(S_, slots_);
    ready_.assign(static_cast<std::size_t>(slots_), 0);
    decoded_.assign(static_cast<std::size_t>(slots_), 0);
    budget_ = options.spread ? (n_ + hop_ - 1) / hop_ : 0;
    lstm_ws_.size(step_shape());
    raw_.resize(D_, T_);
    acc_.resize(D_, T_);
    weight_.resize(T_, 1);
    yaw_.resize(T_, 1);
    yaw_.setZero();
    style_.resize(S_, 1);
    has_style_ = false;
    model_ = &model;
    reset();
    return Status::success();
  }

  // The style code (S floats) used from the next window on; may change at any time.
  Status set_style(const float* code) noexcept {
    if (model_ == nullptr) return Status::failure(Code::kNotReady, "the stream is not initialised");
    if (code == nullptr) return Status::failure(Code::kInvalidArgument, "the style code is null");
    if (!detail::CMap(code, S_, 1).allFinite())
      return Status::failure(Code::kNumericError, "the style code has non-finite entries");
    style_ = detail::CMap(code, S_, 1);
    has_style_ = true;
    return Status::success();
  }

  // Takes frame t (D floats) and writes frame t - delay() into out (D floats):
  // stylised once warm, else the input frame itself (frame 0 while t < delay).
  // *stylised (optional) tells which.
  Status push_frame(const float* frame, float* out, bool* stylised = nullptr) noexcept {
    if (stylised != nullptr) *stylised = false;
    if (model_ == nullptr) return Status::failure(Code::kNotReady, "the stream is not initialised");
    if (!has_style_) return Status::failure(Code::kNotReady, "no style code set (set_style)");
    if (frame == nullptr || out == nullptr)
      return Status::failure(Code::kInvalidArgument, "a frame pointer is null");
    const Index t = frames_, slot = t % T_;
    const float* prev = t > 0 ? raw_.col((t - 1) % T_).data() : nullptr;
    if (!detail::prepare_frame(*model_, frame, prev, raw_.col(slot).data(), &yaw_(slot, 0)))
      return Status::failure(Code::kNumericError, "the frame has non-finite entries");
    encoder_step(t, raw_.col(slot).data());
    decode_due(t);

    const Index e = t - delay_;  // the frame due now
    const Index es = (e < 0 ? 0 : e) % T_;
    if (e >= 0 && weight_(es, 0) > 0) {
      std::memcpy(out, acc_.col(es).data(), sizeof(float) * static_cast<std::size_t>(D_));
      detail::blend_finish(out, weight_(es, 0), D_);
      if (stylised != nullptr) *stylised = true;
    } else {
      std::memcpy(out, raw_.col(es).data(), sizeof(float) * static_cast<std::size_t>(D_));
    }
    detail::restore_heading(*model_, out, yaw_(es, 0));
    if (e >= 0) {
      acc_.col(es).setZero();
      weight_(es, 0) = 0;
    }
    ++frames_;
    return Status::success();
  }

  // Starts a new stream (a cut, a new character): forgets every frame, keeps the style.
  void reset() noexcept {
    frames_ = 0;
    acc_.setZero();
    weight_.setZero();
    h_.setZero();
    c_.setZero();
    std::fill(starts_.begin(), starts_.end(), Index(-1));
    std::fill(ready_.begin(), ready_.end(), Index(0));
    std::fill(decoded_.begin(), decoded_.end(), Index(0));
  }

  Index delay() const noexcept { return delay_; }
  Index hop() const noexcept { return hop_; }
  // Bytes of this stream's buffers (the model's weights not included).
  std::size_t memory_bytes() const noexcept {
    std::size_t n = runner_.bytes();
    for (const Mat* m : {&x_,
                         &projection_,
                         &h_,
                         &c_,
                         &h_next_,
                         &c_next_,
                         &segment_h_,
                         &decoder_h_,
                         &slot_style_,
                         &lstm_ws_.gates,
                         &lstm_ws_.cell,
                         &lstm_ws_.tcell,
                         &lstm_ws_.gx,
                         &lstm_ws_.dgates,
                         &lstm_ws_.dgsum,
                         &lstm_ws_.dh,
                         &lstm_ws_.dc,
                         &lstm_ws_.bias,
                         &lstm_ws_.dbias,
                         &raw_,
                         &acc_,
                         &weight_,
                         &yaw_,
                         &style_})
      n += static_cast<std::size_t>(m->size()) * sizeof(float);
    return n;
  }
  // Frames pushed since init or reset.
  Index frames() const noexcept { return frames_; }
  // Decoder segments (L = T / n frames each) the last push_frame ran.
  Index segments_decoded() const noexcept { return last_segments_; }

 private:
  // Hat weight of window position p (0 = oldest frame); zero before the first
  // frame that can still be emitted when the window ends.
  float hat(Index p) const noexcept {
    const Index first = T_ - 1 - delay_;
    return p < first ? 0.0f : static_cast<float>(std::min(p - first + 1, T_ - p));
  }

  kernels::SeqShape step_shape() const noexcept { return {D_, H_, 1, 1, false}; }

  // Frame t (sign-fixed, raw) into every window in flight: a window starts in
  // its slot every hop frames from a zero state; a segment's last frame keeps
  // the hidden state, and the segment is ready to decode.
  void encoder_step(Index t, const float* raw) noexcept {
    if (t % hop_ == 0) {
      const Index w = (t / hop_) % slots_;
      starts_[static_cast<std::size_t>(w)] = t;
      h_.col(w).setZero();
      c_.col(w).setZero();
      // The slot's previous window was decoded by its last frame (decode_due).
      ready_[static_cast<std::size_t>(w)] = 0;
      decoded_[static_cast<std::size_t>(w)] = 0;
    }
    detail::zscore(raw, model_->mean(), model_->stddev(), x_.data(), D_);
    // Every window sees the same frame: one input projection W_ih x for all.
    // Then a step per window at batch 1: Eigen's matrix-vector products need
    // no heap, where a batch of the slots would take its GEMM blocking buffers
    // from the heap (and measured no faster: it packs the weights on every
    // call). A slot whose window has ended (or not begun) rests.
    const kernels::LstmParams<float> lstm = model_->content_lstm().params();
    projection_.noalias() = lstm.w_ih * x_;
    for (Index w = 0; w < slots_; ++w) {
      if (!in_window(t, w)) continue;
      lstm_ws_.gates = projection_;
      kernels::lstm_forward_recurrence<float>(lstm, step_shape(), h_.col(w).data(),
                                              c_.col(w).data(), h_next_.col(w), c_next_.col(w),
                                              lstm_ws_);
    }
    h_.swap(h_next_);  // swaps the buffers, no copy or allocation
    c_.swap(c_next_);
    for (Index w = 0; w < slots_; ++w) {
      if (!in_window(t, w)) continue;
      const Index p = t - starts_[static_cast<std::size_t>(w)];  // position in the window
      if ((p + 1) % L_ == 0) {
        segment_h_.col(w * n_ + (p + 1) / L_ - 1) = h_.col(w);
        ready_[static_cast<std::size_t>(w)] = (p + 1) / L_;
      }
    }
  }

  // The decoding of frame t: ready segments, earliest-ending window first
  // (a window's segments in order), up to budget_ of them; beyond the budget
  // only what a window ending at t still lacks, which it needs now. Work
  // arrives at n / hop segments a frame and the budget is its ceiling, so the
  // backlog stays bounded and a window's last segment is mostly all that is
  // left when it ends.
  void decode_due(Index t) noexcept {
    last_segments_ = 0;
    for (Index done = 0;; last_segments_ = done) {
      Index best = -1, best_end = 0;
      for (Index w = 0; w < slots_; ++w) {
        const std::size_t k = static_cast<std::size_t>(w);
        if (starts_[k] < 0 || decoded_[k] >= ready_[k]) continue;
        const Index end = starts_[k] + T_ - 1;
        if (best < 0 || end < best_end) best = w, best_end = end;
      }
      if (best < 0) return;
      if (best_end > t && done >= budget_) return;
      decode_segment(best);
      ++done;
    }
  }

  // The next segment of the window in slot w into acc_: the frames of it that
  // are still to be emitted when the window ends, with their hat weights.
  void decode_segment(Index w) noexcept {
    const std::size_t s = static_cast<std::size_t>(w);
    const Index k = decoded_[s], start = starts_[s];
    if (k == 0) slot_style_.col(w) = style_;  // the window's style, fixed from here
    const Index first = T_ - 1 - delay_;
    runner_.decode_segment(k, segment_h_.col(w * n_ + k).data(), slot_style_.col(w).data(),
                           decoder_h_.col(w).data(), first);
    for (Index p = std::max(k * L_, first); p < (k + 1) * L_; ++p) {
      const Index slot = (start + p) % T_;
      const float weight = hat(p);
      detail::blend_add(runner_.decoded().col(p).data(), weight, acc_.col(slot).data(), D_);
      weight_(slot, 0) += weight;
    }
    ++decoded_[s];
  }

  // Frame t lies in the window of slot w (slots outlast their window when hop does not divide T).
  bool in_window(Index t, Index w) const noexcept {
    const Index start = starts_[static_cast<std::size_t>(w)];
    return start >= 0 && t - start < T_;
  }

  const Model* model_ = nullptr;
  Index D_ = 0, T_ = 0, S_ = 0, H_ = 0, n_ = 1, L_ = 0, hop_ = 8, delay_ = 15;
  Index slots_ = 0;  // windows in flight, ceil(T / hop)
  Index frames_ = 0;
  detail::WindowRunner runner_;
  std::vector<Index> starts_;  // first frame of the window in each slot (-1: none yet)
  Mat x_;                      // D x 1: the z-scored frame
  Mat projection_;             // 4H x 1: W_ih x of the frame
  Mat h_, c_;                  // H x slots: the encoder state of each window in flight
  Mat h_next_, c_next_;        // H x slots: the step's output, swapped in
  Mat segment_h_;   // H x (n slots): hidden states at segment ends, slot w at [w n, (w+1) n)
  Mat decoder_h_;   // H x slots: each window's decoder state after its last decoded segment
  Mat slot_style_;  // S x slots: each window's style code
  std::vector<Index> ready_;    // slots: segments whose encoder state is in
  std::vector<Index> decoded_;  // slots: segments decoded into acc_
  Index last_segments_ = 0;     // segments the last push decoded
  Index budget_ = 1;  // segments decoded a frame beyond those due: ceil(n / hop), 0 unspread
  kernels::LstmWorkspace<float> lstm_ws_;
  Mat raw_;     // D x T ring: the last T input frames, prepared (frame f in column f % T)
  Mat acc_;     // D x T ring: weighted sums of the frames not yet emitted
  Mat weight_;  // T x 1 ring: their weights
  Mat yaw_;     // T x 1 ring: the heading removed from each input frame (0: none)
  Mat style_;   // S x 1
  bool has_style_ = false;
};

}  // namespace nmd::infer
