// One window of T frames through the model at batch 1, on the kernels of
// core/kernels, plus the per-frame pieces shared by whole-clip transfer and
// streaming: sign continuity and z-scores of input frames, and the overlap
// blend of decoded windows (hemisphere-aligned weighted sums, re-normalised),
// exactly as nmd transfer (nmd/src/transfer.cpp) does them.
// Dimensions: D features, T frames, H hidden, C content, S style code, n segments
// of L = T / n frames. A window is D x T column-major (frame k in column k).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstring>
#include <initializer_list>

#include "nmd/core/kernels/gru.hpp"
#include "nmd/core/kernels/linear.hpp"
#include "nmd/core/kernels/lstm.hpp"
#include "nmd/core/kernels/simd_product.hpp"
#include "nmd/infer/model.hpp"
#include "nmd/io/feature_convention.hpp"

namespace nmd::infer::detail {

using CMap = Eigen::Map<const Mat>;
using MMap = Eigen::Map<Mat>;

// out = in with each quaternion negated when it points away from prev's (or,
// for a first frame without prev, from its reference's: the model's
// sign_reference, (1, 0, 0, 0) when null, i.e. w < 0): the rule the training
// features follow. False (out unspecified) when `in` has a non-finite entry.
// out may alias in.
inline bool sign_continuous(const float* in, const float* prev, const float* reference, float* out,
                            Index D) noexcept {
  for (Index j = 0; j + 3 < D; j += 4) {
    float dot = 0;
    for (Index i = 0; i < 4; ++i) {
      if (!std::isfinite(in[j + i])) return false;
      if (prev != nullptr)
        dot += in[j + i] * prev[j + i];
      else if (reference != nullptr)
        dot += in[j + i] * reference[j + i];
    }
    const bool flip = prev != nullptr || reference != nullptr ? dot < 0 : in[j] < 0;
    for (Index i = 0; i < 4; ++i) out[j + i] = flip ? -in[j + i] : in[j + i];
  }
  return true;
}

// out = frame `in` as the model reads it (io/feature_convention.hpp): the
// root quaternion made heading-free when the model's features are, then
// sign_continuous with `prev` (the previous prepared frame, null on a clip's
// first). *yaw = the heading removed (0 when none), which restore_heading
// puts back on the decoded frame. False on a non-finite entry. The grounded
// channels after the 4 J quaternions (ModelConfig) are copied as they are.
inline bool prepare_frame(const Model& m, const float* in, const float* prev, float* out,
                          float* yaw) noexcept {
  const Index D = m.config().features, Q = m.config().rotation_features();
  for (Index i = 0; i < D; ++i) out[i] = in[i];
  *yaw = 0.0f;
  if (m.heading_joint() >= 0) {
    *yaw = io::convention::remove_heading(out + 4 * m.heading_joint(), m.side_axis());
    if (!std::isfinite(*yaw)) return false;
  }
  for (Index i = Q; i < D; ++i)
    if (!std::isfinite(out[i])) return false;
  return sign_continuous(out, prev, m.sign_reference(), out, Q);
}

// A decoded frame back in the world: the root's heading `yaw` (from the input
// frame it stands for) re-applied when the model's features are heading-free.
inline void restore_heading(const Model& m, float* frame, float yaw) noexcept {
  if (m.heading_joint() >= 0) io::convention::restore_heading(frame + 4 * m.heading_joint(), yaw);
}

// The frame that padding position i of a clip of `frames` frames repeats:
// reflection (..., 2, 1, 0, 1, 2, ... at the end), bouncing back and forth
// for very short clips; a one-frame clip repeats its frame.
inline Index reflected(Index i, Index frames) noexcept {
  if (frames <= 1) return 0;
  const Index period = 2 * (frames - 1);
  const Index k = i % period;
  return k >= frames ? period - k : k;
}

// z = (raw - mean) / std, one frame.
inline void zscore(const float* raw, const Mat& mean, const Mat& stddev, float* z,
                   Index D) noexcept {
  for (Index i = 0; i < D; ++i) z[i] = (raw[i] - mean(i, 0)) / stddev(i, 0);
}

// acc += w q, each quaternion of q first flipped into acc's hemisphere.
inline void blend_add(const float* q, float w, float* acc, Index D) noexcept {
  for (Index j = 0; j + 3 < D; j += 4) {
    float dot = 0;
    for (Index i = 0; i < 4; ++i) dot += acc[j + i] * q[j + i];
    const float sign = dot < 0 ? -1.0f : 1.0f;
    for (Index i = 0; i < 4; ++i) acc[j + i] += w * (sign * q[j + i]);
  }
}

// acc /= weight, then every quaternion re-normalised ((1, 0, 0, 0) if it vanished).
inline void blend_finish(float* acc, float weight, Index D) noexcept {
  for (Index i = 0; i < D; ++i) acc[i] /= weight;
  for (Index j = 0; j + 3 < D; j += 4) {
    float* q = acc + j;
    const float n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (n > 1e-8f) {
      for (Index i = 0; i < 4; ++i) q[i] /= n;
    } else {
      q[0] = 1, q[1] = q[2] = q[3] = 0;
    }
  }
}

// x / max(||x||, 1e-12): the style encoder's normalisation (ag::l2_normalize_cols).
inline void l2_normalize(float* x, Index n) noexcept {
  MMap v(x, n, 1);
  v /= std::max(v.norm(), 1e-12f);
}

// Bytes of matrices, and of the kernels' workspaces (which include their
// backward buffers, which inference leaves untouched): what memory_bytes()
// reports.
inline std::size_t bytes_of(std::initializer_list<const Mat*> ms) noexcept {
  std::size_t n = 0;
  for (const Mat* m : ms) n += static_cast<std::size_t>(m->size()) * sizeof(float);
  return n;
}
inline std::size_t bytes_of(const kernels::LstmWorkspace<float>& w) noexcept {
  return bytes_of(
      {&w.gates, &w.cell, &w.tcell, &w.gx, &w.dgates, &w.dgsum, &w.dh, &w.dc, &w.bias, &w.dbias});
}
inline std::size_t bytes_of(const kernels::GruWorkspace<float>& w) noexcept {
  return bytes_of({&w.act, &w.hn, &w.gh, &w.gx, &w.dgx, &w.dgh, &w.dgsum, &w.dh, &w.db});
}

// out (D x cols) = the raw features of decoder states y (H x cols): the
// output layer, de-normalised (x = z .* std + mean).
template <typename Mul = kernels::EigenProduct>
void decoder_output(const Model& m, const ConstMatRef<float>& y, MatRef<float> out,
                    const Mul& mul = Mul{}) noexcept {
  const LinearWeights& w = m.decoder_out();
  kernels::linear_forward<float>(w.w, w.b, y, out, mul);
  const Mat& mean = m.mean();
  const Mat& sd = m.stddev();
  for (Index k = 0; k < out.cols(); ++k)
    out.col(k) = (out.col(k).array() * sd.array() + mean.array()).matrix();
}

// The model's forward pass over one window with buffers sized by init().
class WindowRunner {
 public:
  // Sizes every buffer for the model (the only allocation); the model is
  // borrowed and must outlive the runner.
  void init(const Model& m) {
    model_ = &m;
    const ModelConfig& c = m.config();
    D_ = c.features, T_ = c.frames, H_ = c.hidden, C_ = c.content_dim, S_ = c.style_dim;
    n_ = c.content_segments, L_ = c.segment_frames();
    lstm_y_.resize(H_, T_);
    lstm_c_.resize(H_, 1);
    lstm_ws_.size(lstm_shape());
    segment_h_.resize(H_, n_);
    codes_.resize(C_, n_);
    code_in_.resize(C_ + S_, 1);
    h0_.resize(H_, 1);
    gru_y_.resize(H_, T_);
    gru_ws_.size(gru_shape());
    decoded_.resize(D_, T_);
  }

  // The content codes mu (C x n) of a z-scored window x (D x T): segment k's
  // code reads the LSTM's hidden state at the segment's last frame.
  void encode_content(const float* x) noexcept {
    kernels::lstm_forward<float>(model_->content_lstm().params(), CMap(x, D_, T_), lstm_shape(),
                                 nullptr, nullptr, lstm_y_, lstm_c_, lstm_ws_);
    for (Index k = 0; k < n_; ++k) segment_h_.col(k) = lstm_y_.col((k + 1) * L_ - 1);
    content_from_hidden(segment_h_.data());
  }

  // The content codes from the encoder's hidden states at the n segment ends
  // (H x n). (A stream decodes a segment at a time: SegmentDecoder.)
  void content_from_hidden(const float* segment_h) noexcept {
    const LinearWeights& mu = model_->content_mu();
    kernels::linear_forward<float>(mu.w, mu.b, CMap(segment_h, H_, n_), codes_);
  }

  // The unit style code (S) of a z-scored window x (D x T), into code.
  void encode_style(const float* x, float* code) noexcept {
    kernels::lstm_forward<float>(model_->style_lstm().params(), CMap(x, D_, T_), lstm_shape(),
                                 nullptr, nullptr, lstm_y_, lstm_c_, lstm_ws_);
    const LinearWeights& out = model_->style_out();
    kernels::linear_forward<float>(out.w, out.b, CMap(lstm_y_.col(T_ - 1).data(), H_, 1),
                                   MMap(code, S_, 1));
    l2_normalize(code, S_);
  }

  // G_M on the codes of the last encode_content and the style code `style`
  // (S): decoded() frames [first, T) become raw (de-normalised) features.
  // Steps of segment k take [z_c(k); z_s]; h0 = tanh(init([z_c(0); z_s])).
  void decode(const float* style, Index first = 0) noexcept {
    for (Index k = 0; k < n_; ++k)
      decoder_segment(k, codes_.col(k).data(), style,
                      k == 0 ? nullptr : gru_y_.col(k * L_ - 1).data());
    project(first, T_);
  }

  // Bytes of the buffers (the kernels' workspaces include their backward
  // buffers, which inference leaves untouched).
  std::size_t bytes() const noexcept {
    return bytes_of(
               {&lstm_y_, &lstm_c_, &segment_h_, &codes_, &code_in_, &h0_, &gru_y_, &decoded_}) +
           bytes_of(lstm_ws_) + bytes_of(gru_ws_);
  }

  const Mat& codes() const noexcept { return codes_; }      // C x n
  const Mat& decoded() const noexcept { return decoded_; }  // D x T

 private:
  // The GRU steps of segment k from state h_prev (null: h0 from the code)
  // into gru_y_ columns [k L, (k + 1) L).
  void decoder_segment(Index k, const float* code, const float* style,
                       const float* h_prev) noexcept {
    code_in_.topRows(C_) = CMap(code, C_, 1);
    code_in_.bottomRows(S_) = CMap(style, S_, 1);
    if (h_prev == nullptr) {
      const LinearWeights& init = model_->decoder_init();
      kernels::linear_forward<float>(init.w, init.b, code_in_, h0_);
      h0_ = h0_.array().tanh().matrix();
      h_prev = h0_.data();
    }
    kernels::gru_forward<float>(model_->decoder_gru().params(), code_in_, gru_shape(), h_prev,
                                gru_y_.middleCols(k * L_, L_), gru_ws_);
  }

  // decoded() columns [from, to) = the de-normalised output layer of gru_y_'s.
  void project(Index from, Index to) noexcept {
    if (from >= to) return;
    decoder_output(*model_, CMap(gru_y_.col(from).data(), H_, to - from),
                   decoded_.middleCols(from, to - from));
  }

  kernels::SeqShape lstm_shape() const noexcept { return {D_, H_, 1, T_, false}; }
  kernels::SeqShape gru_shape() const noexcept { return {C_ + S_, H_, 1, L_, true}; }

  const Model* model_ = nullptr;
  Index D_ = 0, T_ = 0, H_ = 0, C_ = 0, S_ = 0, n_ = 1, L_ = 0;
  Mat lstm_y_;  // H x T: the encoder's hidden states
  Mat lstm_c_;  // H x 1: its last cell state (unused, the kernel writes it)
  kernels::LstmWorkspace<float> lstm_ws_;
  Mat segment_h_;  // H x n: hidden state at each segment's last frame
  Mat codes_;      // C x n: mu of each segment
  Mat code_in_;    // (C+S) x 1: [z_c(k); z_s]
  Mat h0_;         // H x 1
  Mat gru_y_;      // H x T: the decoder's hidden states
  kernels::GruWorkspace<float> gru_ws_;
  Mat decoded_;  // D x T: raw output features
};

// G_M on M window segments at once, M <= the capacity init() sizes for: the
// segments a stream batch decodes on one frame across its characters, so each
// decoder step's gate products are one GEMM over the M segments instead of a
// GEMV each (a single stream runs it at M = 1: GEMVs, as before). Segment b of
// a pass is segment k of some window: its code z_c = mu(h_k), h_k the content
// encoder's hidden state at the segment's last frame; the window's style code
// z_s; and the decoder state at the end of the window's segment k - 1, or for
// k = 0 h0 = tanh(init([z_c; z_s])). Its L steps read [z_c; z_s] (a constant
// input), projected as W_ih[:, :C] z_c + W_ih[:, C:] z_s: the style half is
// constant for a window (a stream's style is fixed when its first segment
// decodes), so the caller computes it once per style code (project_style) and
// hands it in with the code, and a segment projects only its content half
// (384 x 128 multiply-adds instead of 384 x 256 for the shipped model). Every
// product goes through kernels::SimdProduct (simd_product.hpp: the AVX-512 or
// AVX2 micro-kernel when the program is compiled for one, else Eigen's tiled
// product): no pass allocates.
class SegmentDecoder {
 public:
  // Sizes the buffers for up to `capacity` segments a pass (the only allocation).
  void init(const Model& m, Index capacity) {
    model_ = &m;
    const ModelConfig& c = m.config();
    D_ = c.features, H_ = c.hidden, C_ = c.content_dim, S_ = c.style_dim;
    L_ = c.segment_frames(), capacity_ = capacity;
    encoder_h_.resize(H_, capacity_);
    code_in_.resize(C_ + S_, capacity_);
    style_gx_.resize(3 * H_, capacity_);
    state_.resize(H_, capacity_);
    // The forward buffers of the GRU's workspace only (gru_forward_recurrence
    // touches no other): a stream batch sizes a decoder for every window in flight.
    gru_ws_.act.resize(3 * H_, L_ * capacity_);
    gru_ws_.hn.resize(H_, L_ * capacity_);
    gru_ws_.gh.resize(3 * H_, capacity_);
    gru_ws_.gx.resize(3 * H_, capacity_);
    gru_y_.resize(H_, L_ * capacity_);
    decoded_.resize(D_, L_ * capacity_);
  }

  // The inputs of segment b, set before run(): the encoder's state h_k (H),
  // the style code (S) and its projection (3H, project_style of the same
  // code), and for a segment past a window's first its decoder state in (H;
  // after run(), the state at the segment's end).
  float* encoder_h(Index b) noexcept { return encoder_h_.col(b).data(); }
  float* style(Index b) noexcept { return code_in_.col(b).data() + C_; }
  float* style_projection(Index b) noexcept { return style_gx_.col(b).data(); }

  // out (3H) = W_ih[:, C:] code: the style half of the GRU's input projection
  // for the style code `code` (S), without the biases.
  void project_style(const float* code, float* out) const noexcept {
    const kernels::GruParams<float> gru = model_->decoder_gru().params();
    kernels::SimdProduct{}(MMap(out, 3 * H_, 1), gru.w_ih.rightCols(S_), CMap(code, S_, 1), false);
  }
  float* state(Index b) noexcept { return state_.col(b).data(); }

  // Decodes segments [0, M); those in [0, fresh) are their window's first
  // (their state is h0 from the code), the others continue from state(b).
  // Step j of segment b then sits in frame(b, j): D raw features.
  void run(Index M, Index fresh) noexcept {
    M_ = M;
    if (M == 0) return;
    const kernels::SimdProduct mul;
    const LinearWeights& mu = model_->content_mu();
    kernels::linear_forward<float>(mu.w, mu.b, encoder_h_.leftCols(M),
                                   code_in_.topRows(C_).leftCols(M), mul);
    if (fresh > 0) {
      const LinearWeights& init = model_->decoder_init();
      kernels::linear_forward<float>(init.w, init.b, code_in_.leftCols(fresh),
                                     state_.leftCols(fresh), mul);
      state_.leftCols(fresh) = state_.leftCols(fresh).array().tanh().matrix();
    }
    // The constant input's projection: the content half here, the style half given.
    const kernels::GruParams<float> gru = model_->decoder_gru().params();
    mul(gru_ws_.gx.leftCols(M), gru.w_ih.leftCols(C_), code_in_.topRows(C_).leftCols(M), false);
    gru_ws_.gx.leftCols(M) += style_gx_.leftCols(M);
    // Steps in column blocks of M: step j of segment b in column j M + b.
    kernels::gru_forward_recurrence<float>(gru, shape(M), state_.data(), gru_y_.leftCols(L_ * M),
                                           gru_ws_, mul);
    state_.leftCols(M) = gru_y_.middleCols((L_ - 1) * M, M);
    decoder_output(*model_, gru_y_.leftCols(L_ * M), decoded_.leftCols(L_ * M), mul);
  }

  const float* frame(Index b, Index j) const noexcept { return decoded_.col(j * M_ + b).data(); }

  std::size_t bytes() const noexcept {
    return bytes_of({&encoder_h_, &code_in_, &style_gx_, &state_, &gru_y_, &decoded_}) +
           bytes_of(gru_ws_);
  }

 private:
  kernels::SeqShape shape(Index M) const noexcept { return {C_ + S_, H_, M, L_, true}; }

  const Model* model_ = nullptr;
  Index D_ = 0, H_ = 0, C_ = 0, S_ = 0, L_ = 0, capacity_ = 0, M_ = 0;
  Mat encoder_h_;  // H x capacity: h_k of each segment
  Mat code_in_;    // (C+S) x capacity: [z_c; z_s] of each segment
  Mat style_gx_;   // 3H x capacity: W_ih[:, C:] z_s of each segment
  Mat state_;      // H x capacity: decoder state in (and out)
  kernels::GruWorkspace<float> gru_ws_;
  Mat gru_y_;    // H x (L capacity): decoder states, step j of segment b in column j M + b
  Mat decoded_;  // D x (L capacity): their raw features, the same columns
};

}  // namespace nmd::infer::detail

namespace nmd::infer::detail {

// Up to `capacity` windows of one clip through the model at once, as the
// columns of one batch: whole-clip transfer's forward pass. Window b of a pass
// reads the z-scored frames [starts[b], starts[b] + T) of a span of prepared
// frames. The windows of a clip overlap (a frame is in about T / hop of them),
// so the LSTM's input projection W_ih z is computed once per frame of the span
// (4H x D times D x span) and its columns gathered into the gate buffer in the
// kernel's batch layout (step t of window b in column t B + b); each step's
// recurrent product W_hh h is then one GEMM over the B windows. The decoder
// runs segment k of every window as one SegmentDecoder pass (GRU steps as
// GEMMs over the B windows, the output layer one GEMM over their L B frames),
// the segments in order since segment k starts from segment k - 1's last
// state. The result differs from WindowRunner's matrix-vector products by
// float summation order only. Every product goes through
// kernels::SimdProduct: no pass allocates.
class WindowBatch {
 public:
  // Sizes the buffers for up to `capacity` windows of hop `hop` a pass (the
  // only allocation): a pass's span is at most (capacity - 1) hop + T frames.
  void init(const Model& m, Index capacity, Index hop) {
    model_ = &m;
    const ModelConfig& c = m.config();
    D_ = c.features, T_ = c.frames, H_ = c.hidden, S_ = c.style_dim, n_ = c.content_segments;
    L_ = c.segment_frames(), capacity_ = capacity;
    projection_.resize(4 * H_, max_span(hop));
    lstm_y_.resize(H_, T_ * capacity_);
    lstm_c_.resize(H_, capacity_);
    lstm_ws_.size(shape(capacity_));
    decoder_.init(m, capacity_);
    decoded_.resize(D_, T_ * capacity_);
  }

  Index capacity() const noexcept { return capacity_; }
  // Frames a pass's span may hold: windows b = 0 .. capacity - 1 starting at
  // most hop apart (the last window of a clip starts less than hop after the
  // one before it).
  Index max_span(Index hop) const noexcept { return (capacity_ - 1) * hop + T_; }

  // Windows [0, B) of the span z (D x span, z-scored frames), window b
  // starting at column starts[b], all with the style code `style` (S):
  // frame(b, k), k < T, becomes window b's k-th decoded frame (raw features).
  void run(const float* z, Index span, const Index* starts, Index B, const float* style) noexcept {
    if (B == 0) return;
    const kernels::SimdProduct mul;
    const LstmWeights& lstm = model_->content_lstm();
    mul(projection_.leftCols(span), lstm.w_ih, CMap(z, D_, span), false);
    for (Index t = 0; t < T_; ++t)
      for (Index b = 0; b < B; ++b) lstm_ws_.gates.col(t * B + b) = projection_.col(starts[b] + t);
    kernels::lstm_forward_recurrence<float>(lstm.params(), shape(B), nullptr, nullptr,
                                            lstm_y_.leftCols(T_ * B), lstm_c_.leftCols(B), lstm_ws_,
                                            mul);
    decoder_.project_style(style, decoder_.style_projection(0));
    for (Index b = 0; b < B; ++b) {
      MMap(decoder_.style(b), S_, 1) = CMap(style, S_, 1);
      if (b > 0)
        MMap(decoder_.style_projection(b), 3 * H_, 1) =
            CMap(decoder_.style_projection(0), 3 * H_, 1);
    }
    for (Index k = 0; k < n_; ++k) {
      // Segment k's code reads the encoder's state at its last frame (k + 1) L - 1.
      const Index t = (k + 1) * L_ - 1;
      for (Index b = 0; b < B; ++b) MMap(decoder_.encoder_h(b), H_, 1) = lstm_y_.col(t * B + b);
      decoder_.run(B, k == 0 ? B : 0);
      for (Index b = 0; b < B; ++b)
        for (Index j = 0; j < L_; ++j)
          decoded_.col(b * T_ + k * L_ + j) = CMap(decoder_.frame(b, j), D_, 1);
    }
  }

  const float* frame(Index b, Index k) const noexcept { return decoded_.col(b * T_ + k).data(); }

  std::size_t bytes() const noexcept {
    return bytes_of({&projection_, &lstm_y_, &lstm_c_, &decoded_}) + bytes_of(lstm_ws_) +
           decoder_.bytes();
  }

 private:
  kernels::SeqShape shape(Index B) const noexcept { return {D_, H_, B, T_, false}; }

  const Model* model_ = nullptr;
  Index D_ = 0, T_ = 0, H_ = 0, S_ = 0, n_ = 1, L_ = 0, capacity_ = 0;
  Mat projection_;  // 4H x span: W_ih z of every frame of the span
  Mat lstm_y_;      // H x (T capacity): the encoder's states, step t of window b in column t B + b
  Mat lstm_c_;      // H x capacity: its last cell states (unused, the kernel writes them)
  kernels::LstmWorkspace<float> lstm_ws_;
  SegmentDecoder decoder_;
  Mat decoded_;  // D x (T capacity): window b's frame k in column b T + k
};

}  // namespace nmd::infer::detail
