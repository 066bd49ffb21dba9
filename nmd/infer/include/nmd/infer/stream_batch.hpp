// Live stylisation of N characters in one call: push(frames) -> each
// character's stylised frame `delay` frames back. Each character is an
// independent stream (its own style code, delay, frames and reset); the
// batch shares the weights and runs the work of all N as matrix-matrix
// products. A Stream (stream.hpp) is a batch of one.
//
// One character, as a single stream: a window of T frames starts every hop
// frames (as in whole-clip transfer). The content encoder of every window in
// flight (slots = ceil(T / hop) of them) takes one step per pushed frame, and
// the decoder of a window runs a segment at a time: segment k's content code
// reads the encoder's state at the segment's last frame, so its L = T / n
// decoder steps can run as soon as that frame is in, long before the window
// ends. A scheduler decodes at most ceil(n / hop) segments per frame (the rate
// they become ready), the windows that end soonest first, and whatever a
// window that ends on this frame still lacks: every frame costs about the
// same, no frame carries a whole window (docs/embedding.md, the latency
// table), and no delay is added (StreamOptions::spread = false decodes each
// window on its last frame). A model with one content segment (n = 1) has its
// code only at the window's end and decodes the window there, as a burst. A
// window decodes with the style set when its first segment is decoded (its
// first L frames in). Each output frame is the blend of the windows that
// cover it and have ended by the time it is emitted, with hat weights over the
// last delay + 1 frames of a window (rising from the window's oldest usable
// frame, falling to its newest), so consecutive windows cross-fade instead of
// switching. delay = T - 1 uses every covering window with nmd transfer's
// triangular weights: the stream then equals whole-clip transfer frame for
// frame (up to the clip's last delay frames, which a stream has not emitted).
// delay = hop - 1 is the shortest (one window per frame, no cross-fade).
//
// N characters: the encoder states of all N slots windows sit side by side,
// window w of character i in column q = i slots + w, so a frame's encoder step
// is one input projection W_ih X (4H x D times D x N, the N frames) and one
// recurrent product W_hh H (4H x H times H x N slots) for every window of
// every character. The decoding is the single stream's schedule run per
// character in rounds: each round takes every character's next due segment
// (at most one per character, since a window's segments depend on each other)
// and decodes them all as one pass of detail::SegmentDecoder, whose GRU steps
// are GEMMs over the round's segments. With n / hop <= 1 (the shipped model:
// n = 8 = hop) a frame is one round of about N segments. The hop is the
// batch's (every character has the same slots, so the column blocks are
// uniform, and the same per-frame budget); the delay is each character's.
// Products go through kernels::SimdProduct (the AVX-512 / AVX2 micro-kernel
// of simd_product.hpp when compiled for one, else Eigen's tiled
// StackProduct), so no push allocates; the micro-kernel reads a weight
// matrix once for all the columns of a product, so a single stream's 4
// windows in flight cost one pass over W_hh, not 4 GEMVs. The style half of
// the decoder's input projection, W_ih[:, C:] z_s, is computed once per
// set_style and copied to a window when its style is fixed. Slots whose window has ended (hop not
// dividing T) step with the others and are never read: a GEMM over all columns is cheaper than
// gathering the live ones.
//
// Frames are laid out as in session.hpp (J unit quaternions, w x y z); N
// frames are D x N floats, character i's at frames + i D. The first T - 1
// pushes of a character are its warm-up: no window has ended, and its output
// is the (delayed) input frame, with stylised[i] = false.
//
// Threads: the caller owns them. A batch is used by one thread at a time;
// batches on different threads may share one Model (read-only after load).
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
  // With spread, in a batch of fewer than gather_below characters (a single
  // stream: 1): decode every segment as soon as it is ready, the ready
  // segments of all the windows in flight as one decoder pass (each product
  // then reads a weight matrix once for all of them: at one character, a
  // 4-column product instead of 4 matrix-vector products, each of which
  // reads the whole matrix from L2). When L divides hop (the shipped model)
  // one frame in L then carries a segment of each window in flight.
  // Otherwise at most ceil(n / hop) segments a frame per character, one
  // window at a time: every frame costs about the same. From 8 characters on
  // the products are wide already and gathering gains little (measured: the
  // same mean at 64 characters, 2x the p99 per push when the characters are
  // in step), hence the default. 0: never gather. The output is the same.
  Index gather_below = 8;
};

class StreamBatch {
 public:
  // Sizes the buffers for `characters` streams (allocates; the model must
  // outlive the batch). options.hop and options.spread are the batch's;
  // delays (null: options.delay for all) gives each character's delay. Every
  // style starts unset: push refuses frames until each character has one.
  Status init(const Model& model, Index characters, const StreamOptions& options = {},
              const Index* delays = nullptr) noexcept {
    model_ = nullptr;
    if (!model.loaded()) return Status::failure(Code::kNotReady, "the model is not loaded");
    if (characters < 1)
      return Status::failure(Code::kInvalidArgument, "a stream batch needs at least 1 character");
    const ModelConfig& c = model.config();
    D_ = c.features, T_ = c.frames, S_ = c.style_dim, hop_ = options.hop, N_ = characters;
    if (hop_ < 1 || hop_ > T_)
      return Status::failure(Code::kInvalidArgument, "the window hop must be in [1, T]");
    delay_.assign(static_cast<std::size_t>(N_), 0);
    for (Index i = 0; i < N_; ++i) {
      const Index d = delays != nullptr ? delays[i] : options.delay;
      delay_[static_cast<std::size_t>(i)] = d < 0 ? std::min(2 * hop_ - 1, T_ - 1) : d;
      const Index di = delay_[static_cast<std::size_t>(i)];
      if (di < hop_ - 1 || di > T_ - 1)
        return Status::failure(Code::kInvalidArgument,
                               "the stream delay must be in [hop - 1, T - 1] frames");
    }
    H_ = c.hidden, n_ = c.content_segments, L_ = c.segment_frames();
    slots_ = (T_ + hop_ - 1) / hop_;
    const Index W = N_ * slots_;
    const std::size_t windows = static_cast<std::size_t>(W), chars = static_cast<std::size_t>(N_);
    starts_.assign(windows, -1);
    ready_.assign(windows, 0);
    decoded_.assign(windows, 0);
    frames_.assign(chars, 0);
    done_.assign(chars, 0);
    picks_.assign(windows, 0);
    order_.assign(windows, 0);
    picked_.assign(windows, 0);
    has_style_.assign(chars, 0);
    x_.resize(D_, N_);
    projection_.resize(4 * H_, N_);
    h_.resize(H_, W);
    c_.resize(H_, W);
    h_next_.resize(H_, W);
    c_next_.resize(H_, W);
    segment_h_.resize(H_, n_ * W);
    decoder_h_.resize(H_, W);
    slot_style_.resize(S_, W);
    slot_style_gx_.resize(3 * H_, W);
    budget_ = !options.spread             ? 0
              : N_ < options.gather_below ? n_ * slots_
                                          : (n_ + hop_ - 1) / hop_;
    lstm_ws_.size(step_shape(std::min(W, kPass)));
    decoder_.init(model, std::min(W, kPass));
    raw_.resize(D_, T_ * N_);
    acc_.resize(D_, T_ * N_);
    weight_.resize(T_, N_);
    yaw_.resize(T_, N_);
    yaw_.setZero();
    style_.resize(S_, N_);
    style_gx_.resize(3 * H_, N_);
    model_ = &model;
    for (Index i = 0; i < N_; ++i) reset(i);
    return Status::success();
  }

  // Character i's style code (S floats), used from its next window on; may change at any time.
  Status set_style(Index i, const float* code) noexcept {
    if (model_ == nullptr) return Status::failure(Code::kNotReady, "the stream is not initialised");
    if (i < 0 || i >= N_)
      return Status::failure(Code::kInvalidArgument, "the character index is out of range");
    if (code == nullptr) return Status::failure(Code::kInvalidArgument, "the style code is null");
    if (!detail::CMap(code, S_, 1).allFinite())
      return Status::failure(Code::kNumericError, "the style code has non-finite entries");
    style_.col(i) = detail::CMap(code, S_, 1);
    decoder_.project_style(style_.col(i).data(), style_gx_.col(i).data());
    has_style_[static_cast<std::size_t>(i)] = 1;
    return Status::success();
  }

  // Takes frame t_i of every character i (frames: D x N floats) and writes
  // its frame t_i - delay(i) into out (D x N): stylised once warm, else the
  // input frame itself (frame 0 while t_i < delay(i)). stylised (optional, N
  // flags) tells which. A frame with a non-finite entry refuses the whole
  // push (kNumericError) and no character advances.
  Status push(const float* frames, float* out, bool* stylised = nullptr) noexcept {
    if (stylised != nullptr) std::fill(stylised, stylised + N_, false);
    if (model_ == nullptr) return Status::failure(Code::kNotReady, "the stream is not initialised");
    if (frames == nullptr || out == nullptr)
      return Status::failure(Code::kInvalidArgument, "a frame pointer is null");
    for (Index i = 0; i < N_; ++i)
      if (!has_style_[static_cast<std::size_t>(i)])
        return Status::failure(Code::kNotReady, "no style code set (set_style)");
    // Every frame in first, so a bad one changes nothing: the ring column it
    // overwrites holds frame t - T, which no output reads any more.
    for (Index i = 0; i < N_; ++i) {
      const Index t = frames_[static_cast<std::size_t>(i)];
      const float* prev = t > 0 ? ring(raw_, i, t - 1) : nullptr;
      if (!detail::prepare_frame(*model_, frames + i * D_, prev, ring(raw_, i, t),
                                 &yaw_(t % T_, i)))
        return Status::failure(Code::kNumericError, "the frame has non-finite entries");
    }
    encoder_step();
    decode_due();
    for (Index i = 0; i < N_; ++i) {
      bool done = false;
      emit(i, out + i * D_, &done);
      if (stylised != nullptr) stylised[i] = done;
      ++frames_[static_cast<std::size_t>(i)];
    }
    return Status::success();
  }

  // Starts character i over (a cut, a new character): forgets its frames, keeps its style.
  Status reset(Index i) noexcept {
    if (model_ == nullptr) return Status::failure(Code::kNotReady, "the stream is not initialised");
    if (i < 0 || i >= N_)
      return Status::failure(Code::kInvalidArgument, "the character index is out of range");
    frames_[static_cast<std::size_t>(i)] = 0;
    acc_.middleCols(i * T_, T_).setZero();
    weight_.col(i).setZero();
    h_.middleCols(i * slots_, slots_).setZero();
    c_.middleCols(i * slots_, slots_).setZero();
    for (Index w = i * slots_; w < (i + 1) * slots_; ++w) {
      const std::size_t q = static_cast<std::size_t>(w);
      starts_[q] = -1, ready_[q] = 0, decoded_[q] = 0;
    }
    return Status::success();
  }

  Index size() const noexcept { return N_; }
  Index hop() const noexcept { return hop_; }
  Index delay(Index i) const noexcept { return delay_[static_cast<std::size_t>(i)]; }
  // Frames pushed to character i since init or its reset.
  Index frames(Index i) const noexcept { return frames_[static_cast<std::size_t>(i)]; }
  // Decoder segments (L = T / n frames each) the last push ran, over all characters.
  Index segments_decoded() const noexcept { return last_segments_; }
  // Bytes of the batch's buffers (the model's weights not included).
  std::size_t memory_bytes() const noexcept {
    return decoder_.bytes() + detail::bytes_of(lstm_ws_) +
           detail::bytes_of({&x_, &projection_, &h_, &c_, &h_next_, &c_next_, &segment_h_,
                             &decoder_h_, &slot_style_, &slot_style_gx_, &raw_, &acc_, &weight_,
                             &yaw_, &style_, &style_gx_});
  }

 private:
  // Character i's column of ring m (D x T per character) holding frame f.
  float* ring(Mat& m, Index i, Index f) noexcept { return m.col(i * T_ + f % T_).data(); }

  // Hat weight of window position p (0 = oldest frame) for delay d; zero
  // before the first frame that can still be emitted when the window ends.
  float hat(Index p, Index d) const noexcept {
    const Index first = T_ - 1 - d;
    return p < first ? 0.0f : static_cast<float>(std::min(p - first + 1, T_ - p));
  }

  kernels::SeqShape step_shape(Index B) const noexcept { return {D_, H_, B, 1, false}; }

  // Each character's frame into every window in flight: a window starts in
  // its slot every hop frames from a zero state; a segment's last frame keeps
  // the hidden state, and the segment is ready to decode.
  void encoder_step() noexcept {
    for (Index i = 0; i < N_; ++i) {
      const Index t = frames_[static_cast<std::size_t>(i)];
      if (t % hop_ == 0) {
        const Index q = i * slots_ + (t / hop_) % slots_;
        starts_[static_cast<std::size_t>(q)] = t;
        h_.col(q).setZero();
        c_.col(q).setZero();
        // The slot's previous window was decoded by its last frame (decode_due).
        ready_[static_cast<std::size_t>(q)] = 0;
        decoded_[static_cast<std::size_t>(q)] = 0;
      }
      detail::zscore(ring(raw_, i, t), model_->mean(), model_->stddev(), x_.col(i).data(), D_);
    }
    // The windows of a character see the same frame: one input projection per
    // character, W_ih X (4H x N), copied to its slots' gate columns; then the
    // recurrent product W_hh h of all N slots windows and their gate maths.
    const kernels::SimdProduct mul;
    const kernels::LstmParams<float> lstm = model_->content_lstm().params();
    // The step runs in blocks of at most kPass windows, so a block's gates
    // (4H x kPass) stay in cache between the product and the gate maths.
    mul(projection_, lstm.w_ih, x_, false);
    const Index W = N_ * slots_;
    for (Index q0 = 0; q0 < W; q0 += kPass) {
      const Index B = std::min(kPass, W - q0);
      for (Index b = 0; b < B; ++b) lstm_ws_.gates.col(b) = projection_.col((q0 + b) / slots_);
      kernels::lstm_forward_recurrence<float>(lstm, step_shape(B), h_.col(q0).data(),
                                              c_.col(q0).data(), h_next_.middleCols(q0, B),
                                              c_next_.middleCols(q0, B), lstm_ws_, mul);
    }
    h_.swap(h_next_);  // swaps the buffers, no copy or allocation
    c_.swap(c_next_);
    for (Index q = 0; q < N_ * slots_; ++q) {
      const Index start = starts_[static_cast<std::size_t>(q)];
      const Index p = frames_[static_cast<std::size_t>(q / slots_)] - start;  // position in window
      if (start < 0 || p >= T_ || (p + 1) % L_ != 0) continue;
      segment_h_.col(q * n_ + (p + 1) / L_ - 1) = h_.col(q);
      ready_[static_cast<std::size_t>(q)] = (p + 1) / L_;
    }
  }

  // Character i's next segment to decode on its frame t (a window column q),
  // or -1: ready segments of windows not yet picked in this round,
  // earliest-ending window first (a window's segments in order), up to
  // budget_ of them a frame; beyond the budget only what a window ending at t
  // still lacks, which it needs now. Work arrives at n / hop segments a frame
  // and the budget is at least its ceiling, so the backlog stays bounded and a
  // window's last segment is mostly all that is left when it ends.
  Index next_segment(Index i) const noexcept {
    const Index t = frames_[static_cast<std::size_t>(i)];
    Index best = -1, best_end = 0;
    for (Index q = i * slots_; q < (i + 1) * slots_; ++q) {
      const std::size_t k = static_cast<std::size_t>(q);
      if (starts_[k] < 0 || decoded_[k] >= ready_[k] || picked_[k]) continue;
      const Index end = starts_[k] + T_ - 1;
      if (best < 0 || end < best_end) best = q, best_end = end;
    }
    if (best < 0 || (best_end > t && done_[static_cast<std::size_t>(i)] >= budget_)) return -1;
    return best;
  }

  // The decoding of this frame, in rounds: a round takes every character's
  // due segments (next_segment), at most one per window since a window's
  // segments follow each other, and decodes them as one pass. Each character
  // gets the segments its own stream would decode, each window's in order.
  void decode_due() noexcept {
    last_segments_ = 0;
    std::fill(done_.begin(), done_.end(), Index(0));
    for (;;) {
      Index M = 0;
      for (Index i = 0; i < N_; ++i)
        for (Index q = next_segment(i); q >= 0; q = next_segment(i)) {
          picks_[static_cast<std::size_t>(M++)] = q;
          picked_[static_cast<std::size_t>(q)] = 1;
          ++done_[static_cast<std::size_t>(i)];
        }
      if (M == 0) return;
      // Windows' first segments first: their decoder state starts from the code.
      Index fresh = 0;
      for (Index b = 0; b < M; ++b)
        if (decoded_[static_cast<std::size_t>(picks_[static_cast<std::size_t>(b)])] == 0)
          order_[static_cast<std::size_t>(fresh++)] = picks_[static_cast<std::size_t>(b)];
      for (Index b = 0, m = fresh; b < M; ++b)
        if (decoded_[static_cast<std::size_t>(picks_[static_cast<std::size_t>(b)])] != 0)
          order_[static_cast<std::size_t>(m++)] = picks_[static_cast<std::size_t>(b)];
      // Passes of at most kPass segments: the decoder's buffers of a pass
      // (about 14.5 kB a segment) then stay in L2 with the weights.
      for (Index first = 0; first < M; first += kPass) {
        const Index P = std::min(kPass, M - first);
        const Index pass_fresh = std::clamp<Index>(fresh - first, 0, P);
        for (Index b = 0; b < P; ++b) {
          const Index q = order_[static_cast<std::size_t>(first + b)];
          const Index k = decoded_[static_cast<std::size_t>(q)];
          if (k == 0) {  // the window's style, fixed here
            slot_style_.col(q) = style_.col(q / slots_);
            slot_style_gx_.col(q) = style_gx_.col(q / slots_);
          }
          detail::MMap(decoder_.encoder_h(b), H_, 1) = segment_h_.col(q * n_ + k);
          detail::MMap(decoder_.style(b), S_, 1) = slot_style_.col(q);
          detail::MMap(decoder_.style_projection(b), 3 * H_, 1) = slot_style_gx_.col(q);
          if (k > 0) detail::MMap(decoder_.state(b), H_, 1) = decoder_h_.col(q);
        }
        decoder_.run(P, pass_fresh);
        for (Index b = 0; b < P; ++b) blend_segment(order_[static_cast<std::size_t>(first + b)], b);
      }
      last_segments_ += M;
    }
  }

  // Segment b of the decoder's last pass, the next of window q, into its
  // character's acc_: the frames of it that are still to be emitted when the
  // window ends, with their hat weights.
  void blend_segment(Index q, Index b) noexcept {
    const std::size_t s = static_cast<std::size_t>(q);
    const Index i = q / slots_, k = decoded_[s], start = starts_[s], d = delay(i);
    for (Index p = std::max(k * L_, T_ - 1 - d); p < (k + 1) * L_; ++p) {
      const float weight = hat(p, d);
      detail::blend_add(decoder_.frame(b, p - k * L_), weight, ring(acc_, i, start + p), D_);
      weight_((start + p) % T_, i) += weight;
    }
    decoder_h_.col(q) = detail::CMap(decoder_.state(b), H_, 1);
    ++decoded_[s];
    picked_[s] = 0;
  }

  // Character i's frame due now (t - delay) into out, and its ring column cleared.
  void emit(Index i, float* out, bool* stylised) noexcept {
    const Index e = frames_[static_cast<std::size_t>(i)] - delay(i);
    const Index es = (e < 0 ? 0 : e) % T_;
    if (e >= 0 && weight_(es, i) > 0) {
      std::memcpy(out, ring(acc_, i, es), sizeof(float) * static_cast<std::size_t>(D_));
      detail::blend_finish(out, weight_(es, i), D_);
      *stylised = true;
    } else {
      std::memcpy(out, ring(raw_, i, es), sizeof(float) * static_cast<std::size_t>(D_));
    }
    detail::restore_heading(*model_, out, yaw_(es, i));
    if (e >= 0) {
      MMap(ring(acc_, i, es), D_, 1).setZero();
      weight_(es, i) = 0;
    }
  }

  using MMap = detail::MMap;

  // Segments a decoder pass takes at most (a round of more runs as several).
  static constexpr Index kPass = 32;

  const Model* model_ = nullptr;
  Index D_ = 0, T_ = 0, S_ = 0, H_ = 0, n_ = 1, L_ = 0, hop_ = 8, N_ = 0;
  Index slots_ = 0;              // windows in flight per character, ceil(T / hop)
  std::vector<Index> delay_;     // N: each character's delay
  std::vector<Index> frames_;    // N: frames pushed since init or reset
  std::vector<char> has_style_;  // N
  std::vector<Index> starts_;    // N slots: first frame of the window in each (-1: none yet)
  std::vector<Index> ready_;     // N slots: segments whose encoder state is in
  std::vector<Index> decoded_;   // N slots: segments decoded into acc_
  std::vector<Index> done_;      // N: segments decoded on this frame
  std::vector<Index> picks_;     // N slots: a round's windows
  std::vector<Index> order_;     // N slots: the same, windows' first segments first
  std::vector<char> picked_;     // N slots: picked in the current round
  Index last_segments_ = 0;      // segments the last push decoded
  Index budget_ = 1;  // segments decoded a frame beyond those due: ceil(n / hop), 0 unspread
  Mat x_;             // D x N: the z-scored frames
  Mat projection_;    // 4H x N: W_ih x of each frame
  Mat h_, c_;         // H x (N slots): the encoder state of each window in flight, q = i slots + w
  Mat h_next_, c_next_;  // H x (N slots): the step's output, swapped in
  Mat segment_h_;      // H x (n N slots): hidden states at segment ends, window q at [q n, (q+1) n)
  Mat decoder_h_;      // H x (N slots): each window's decoder state after its last decoded segment
  Mat slot_style_;     // S x (N slots): each window's style code
  Mat slot_style_gx_;  // 3H x (N slots): its projection W_ih[:, C:] z_s (SegmentDecoder)
  kernels::LstmWorkspace<float> lstm_ws_;
  detail::SegmentDecoder decoder_;
  Mat raw_;  // D x (T N) rings: each character's last T frames, prepared (frame f at i T + f % T)
  Mat acc_;  // D x (T N) rings: weighted sums of the frames not yet emitted
  Mat weight_;    // T x N rings: their weights
  Mat yaw_;       // T x N rings: the heading removed from each input frame (0: none)
  Mat style_;     // S x N
  Mat style_gx_;  // 3H x N: W_ih[:, C:] of each style code, computed by set_style
};

}  // namespace nmd::infer
