// The whole-sequence GRU kernel (PyTorch nn.GRU semantics, gates r, z, n, the
// reset gate applied to W_hn h + b_hn) with its hand-written back-propagation
// through time, and a plain per-step reference version. See docs/kernels.md.
//
// Dimensions: I input, H hidden, B batch, T steps. Shapes:
//   w_ih 3H x I, w_hh 3H x H, b_ih 3H x 1, b_hh 3H x 1 (rows: r, z, n blocks of H)
//   x I x (T*B) (or I x B with SeqShape::constant_input), h0 H x B (optional)
//   y H x (T*B): h_t of every step (the final state is its last B columns)
// Equations, with a_* the gate pre-activations:
//   r = sigmoid(W_ir x + b_ir + W_hr h + b_hr),  z = sigmoid(W_iz x + b_iz + W_hz h + b_hz)
//   n = tanh(W_in x + b_in + r .* (W_hn h + b_hn)),  h' = (1 - z) .* n + z .* h
#pragma once

#include <cmath>
#include <vector>

#include "nmd/core/kernels/common.hpp"

namespace nmd::kernels {

template <typename S>
struct GruParams {
  ConstMatRef<S> w_ih, w_hh, b_ih, b_hh;
};

// Weight gradients: the backward ADDS into them.
template <typename S>
struct GruGrads {
  MatRef<S> w_ih, w_hh, b_ih, b_hh;
};

template <typename S>
struct GruWorkspace {
  MatrixT<S> act;    // 3H x (T*B): W_ih x_t first, then the activations r, z, n
  MatrixT<S> hn;     // H x (T*B): W_hn h_{t-1} + b_hn
  MatrixT<S> gh;     // 3H x B: W_hh h_{t-1} of the current step
  MatrixT<S> gx;     // 3H x B: W_ih x of a constant input
  MatrixT<S> dgx;    // 3H x (T*B): d(loss)/d(W_ih x_t + b_ih)
  MatrixT<S> dgh;    // 3H x (T*B): d(loss)/d(W_hh h_{t-1} + b_hh)
  MatrixT<S> dgsum;  // 3H x B: sum over steps of dgx (constant input)
  MatrixT<S> dh;     // H x B: d(loss)/d(h_t) carried back
  MatrixT<S> db;     // 3H x 1: column sums for the bias gradients

  void size(const SeqShape& s) {
    ensure_size(act, 3 * s.H, s.T * s.B);
    ensure_size(hn, s.H, s.T * s.B);
    ensure_size(gh, 3 * s.H, s.B);
    ensure_size(gx, 3 * s.H, s.constant_input ? s.B : 0);
    ensure_size(dgx, 3 * s.H, s.T * s.B);
    ensure_size(dgh, 3 * s.H, s.T * s.B);
    ensure_size(dgsum, 3 * s.H, s.constant_input ? s.B : 0);
    ensure_size(dh, s.H, s.B);
    ensure_size(db, 3 * s.H, 1);
  }
};

// The recurrence of gru_forward_sized, once ws holds the input projection
// W_ih x: in ws.act's first T B columns, or with constant_input in ws.gx's
// first B. For callers that build the projection themselves: the inference
// decoder adds a style half W_ih[:, C:] z_s it computed once per style to the
// content half of each segment.
template <typename S, typename Mul = EigenProduct>
void gru_forward_recurrence(const GruParams<S>& p, const SeqShape& s, const S* h0, MatRef<S> y,
                            GruWorkspace<S>& ws, const Mul& mul = Mul{}) noexcept {
  const Index H = s.H, B = s.B, T = s.T;
  const S* bi = p.b_ih.data();
  const S* bh = p.b_hh.data();
  for (Index t = 0; t < T; ++t) {
    auto a = ws.act.middleCols(t * B, B);
    if (s.constant_input) a = ws.gx.leftCols(B);
    // The three gate products of the step as one GEMM.
    if (t > 0)
      mul(ws.gh.leftCols(B), p.w_hh, y.middleCols((t - 1) * B, B), false);
    else if (h0 != nullptr)
      mul(ws.gh.leftCols(B), p.w_hh, ConstMap<S>(h0, H, B), false);
    else
      ws.gh.leftCols(B).setZero();
    for (Index b = 0; b < B; ++b) {  // the element-wise gate math, one fused pass per column
      const Index col = t * B + b;
      S* ac = ws.act.col(col).data();
      const S* gc = ws.gh.col(b).data();
      ArrayMap<S> r(ac, H), z(ac + H, H), n(ac + 2 * H, H), hn(ws.hn.col(col).data(), H);
      r = sigmoid(r + ConstArrayMap<S>(bi, H) + ConstArrayMap<S>(gc, H) + ConstArrayMap<S>(bh, H));
      z = sigmoid(z + ConstArrayMap<S>(bi + H, H) + ConstArrayMap<S>(gc + H, H) +
                  ConstArrayMap<S>(bh + H, H));
      hn = ConstArrayMap<S>(gc + 2 * H, H) + ConstArrayMap<S>(bh + 2 * H, H);
      n = (n + ConstArrayMap<S>(bi + 2 * H, H) + r * hn).tanh();
      ArrayMap<S> h(y.col(col).data(), H);
      const S* hp = t > 0 ? y.col(col - B).data() : (h0 != nullptr ? h0 + b * H : nullptr);
      if (hp != nullptr)
        h = n + z * (ConstArrayMap<S>(hp, H) - n);  // h' = (1 - z) n + z h
      else
        h = n - z * n;
    }
  }
}

// gru_forward on a workspace already sized for at least s.B columns (sized
// for a larger batch than this pass runs: the inference stream batch decodes a
// varying number of segments per frame without re-sizing). mul: the product
// policy (common.hpp).
template <typename S, typename Mul = EigenProduct>
void gru_forward_sized(const GruParams<S>& p, const ConstMatRef<S>& x, const SeqShape& s,
                       const S* h0, MatRef<S> y, GruWorkspace<S>& ws,
                       const Mul& mul = Mul{}) noexcept {
  // The input projection of all steps as one GEMM (or once for a constant input).
  if (s.constant_input)
    mul(ws.gx.leftCols(s.B), p.w_ih, x, false);
  else
    mul(ws.act.leftCols(s.T * s.B), p.w_ih, x, false);
  gru_forward_recurrence(p, s, h0, y, ws, mul);
}

// Forward over the whole sequence; h0: H x B column-major, or null for zeros.
template <typename S>
void gru_forward(const GruParams<S>& p, const ConstMatRef<S>& x, const SeqShape& s, const S* h0,
                 MatRef<S> y, GruWorkspace<S>& ws) noexcept {
  ws.size(s);
  gru_forward_sized(p, x, s, h0, y, ws);
}

// Back-propagation through time. dy: H x (T*B) from outside (the final state's
// gradient added into its last B columns). Weight gradients accumulate into g;
// dx (I x x_cols) and dh0 (H x B) are written when non-null.
template <typename S>
void gru_backward(const GruParams<S>& p, const ConstMatRef<S>& x, const SeqShape& s, const S* h0,
                  const ConstMatRef<S>& y, const ConstMatRef<S>& dy, GruGrads<S>& g, S* dx, S* dh0,
                  GruWorkspace<S>& ws) noexcept {
  const Index H = s.H, B = s.B, T = s.T;
  ws.dh.setZero();
  for (Index t = T - 1; t >= 0; --t) {
    for (Index b = 0; b < B; ++b) {
      const Index col = t * B + b;
      const S* ac = ws.act.col(col).data();
      ConstArrayMap<S> r(ac, H), z(ac + H, H), n(ac + 2 * H, H), hn(ws.hn.col(col).data(), H);
      ArrayMap<S> dh(ws.dh.col(b).data(), H);
      dh += ConstArrayMap<S>(dy.col(col).data(), H);  // dh_t = dy_t + (carried from t+1)
      S* dxc = ws.dgx.col(col).data();
      S* dhc = ws.dgh.col(col).data();
      ArrayMap<S> dar(dxc, H), daz(dxc + H, H), dan(dxc + 2 * H, H);
      const S* hp = t > 0 ? y.col(col - B).data() : (h0 != nullptr ? h0 + b * H : nullptr);
      dan = dh * (S(1) - z) * (S(1) - n.square());  // d a_n = dh .* (1 - z) .* (1 - n^2)
      if (hp != nullptr)
        daz =
            dh * (ConstArrayMap<S>(hp, H) - n) * z * (S(1) - z);  // d a_z = dh .* (h - n) .* z(1-z)
      else
        daz = -dh * n * z * (S(1) - z);
      dar = dan * hn * r * (S(1) - r);  // d a_r = d a_n .* (W_hn h + b_hn) .* r(1-r)
      ArrayMap<S>(dhc, 2 * H) = ArrayMap<S>(dxc, 2 * H);  // r, z: the same pre-activation
      ArrayMap<S>(dhc + 2 * H, H) = dan * r;              // d(W_hn h + b_hn) = d a_n .* r
      dh *= z;                                            // direct path: dh_{t-1} = dh_t .* z + ...
    }
    const auto dght = ws.dgh.middleCols(t * B, B);
    if (t > 0)
      ws.dh.noalias() += p.w_hh.transpose() * dght;  // ... + W_hh^T d(W_hh h_{t-1})
    else if (dh0 != nullptr) {
      Eigen::Map<MatrixT<S>> d0(dh0, H, B);
      d0 = ws.dh;
      d0.noalias() += p.w_hh.transpose() * dght;
    }
  }
  // Parameter gradients over all steps at once.
  sum_columns(ws.dgh, ws.db);  // db_hh = sum of d(W_hh h + b_hh)
  g.b_hh += ws.db;
  sum_columns(ws.dgx, ws.db);  // db_ih = sum of d(W_ih x + b_ih)
  g.b_ih += ws.db;
  if (T > 1)  // dW_hh += sum_t d(W_hh h_{t-1}) h_{t-1}^T
    g.w_hh.noalias() += ws.dgh.rightCols((T - 1) * B) * y.leftCols((T - 1) * B).transpose();
  if (h0 != nullptr) g.w_hh.noalias() += ws.dgh.leftCols(B) * ConstMap<S>(h0, H, B).transpose();
  if (s.constant_input) {
    ws.dgsum = ws.dgx.leftCols(B);
    for (Index t = 1; t < T; ++t) ws.dgsum += ws.dgx.middleCols(t * B, B);
    g.w_ih.noalias() += ws.dgsum * x.transpose();  // dW_ih += (sum_t d a_t) x^T
    if (dx != nullptr) Eigen::Map<MatrixT<S>>(dx, s.I, B).noalias() = p.w_ih.transpose() * ws.dgsum;
  } else {
    g.w_ih.noalias() += ws.dgx * x.transpose();  // dW_ih += sum_t d a_t x_t^T
    if (dx != nullptr)
      Eigen::Map<MatrixT<S>>(dx, s.I, T * B).noalias() = p.w_ih.transpose() * ws.dgx;
  }
}

// ---- the plain reference: per step, unfused, allocating ----
namespace reference {

template <typename S>
MatrixT<S> gru_input_at(const ConstMatRef<S>& x, const SeqShape& s, Index t) {
  return s.constant_input ? MatrixT<S>(x) : MatrixT<S>(x.middleCols(t * s.B, s.B));
}
template <typename S>
MatrixT<S> gru_sigm(const MatrixT<S>& a) {
  return a.unaryExpr([](S v) { return S(1) / (S(1) + std::exp(-v)); });
}
template <typename S>
MatrixT<S> gru_tanh(const MatrixT<S>& a) {
  return a.unaryExpr([](S v) { return std::tanh(v); });
}

template <typename S>
struct GruStep {
  MatrixT<S> r, z, n, hn, h;
};

template <typename S>
GruStep<S> gru_step(const GruParams<S>& p, const MatrixT<S>& xt, const MatrixT<S>& h) {
  const Index H = h.rows();
  MatrixT<S> gi = p.w_ih * xt, gh = p.w_hh * h;
  gi.colwise() += p.b_ih.col(0);
  gh.colwise() += p.b_hh.col(0);
  GruStep<S> st;
  st.r = gru_sigm<S>(gi.middleRows(0, H) + gh.middleRows(0, H));
  st.z = gru_sigm<S>(gi.middleRows(H, H) + gh.middleRows(H, H));
  st.hn = gh.middleRows(2 * H, H);
  st.n = gru_tanh<S>(gi.middleRows(2 * H, H) + (st.r.array() * st.hn.array()).matrix());
  st.h = ((S(1) - st.z.array()) * st.n.array() + st.z.array() * h.array()).matrix();
  return st;
}

// Same contract as kernels::gru_forward; h0 empty (0 x 0) means zeros.
template <typename S>
void gru_forward(const GruParams<S>& p, const ConstMatRef<S>& x, const SeqShape& s,
                 const MatrixT<S>& h0, MatrixT<S>& y) {
  MatrixT<S> h = h0.size() ? h0 : MatrixT<S>::Zero(s.H, s.B);
  y.resize(s.H, s.T * s.B);
  for (Index t = 0; t < s.T; ++t) {
    h = gru_step(p, gru_input_at(x, s, t), h).h;
    y.middleCols(t * s.B, s.B) = h;
  }
}

// Same contract as kernels::gru_backward, recomputing the forward; writes dx, dh0.
template <typename S>
void gru_backward(const GruParams<S>& p, const ConstMatRef<S>& x, const SeqShape& s,
                  const MatrixT<S>& h0, const MatrixT<S>& dy, GruGrads<S>& gr, MatrixT<S>& dx,
                  MatrixT<S>& dh0) {
  const Index H = s.H, B = s.B, T = s.T;
  std::vector<MatrixT<S>> hs(T + 1);
  std::vector<GruStep<S>> st(T);
  hs[0] = h0.size() ? h0 : MatrixT<S>::Zero(H, B);
  for (Index t = 0; t < T; ++t) {
    st[t] = gru_step(p, gru_input_at(x, s, t), hs[t]);
    hs[t + 1] = st[t].h;
  }
  dx = MatrixT<S>::Zero(s.I, s.x_cols());
  MatrixT<S> dh = MatrixT<S>::Zero(H, B);
  for (Index t = T - 1; t >= 0; --t) {
    dh += dy.middleCols(t * B, B);
    const auto r = st[t].r.array(), z = st[t].z.array(), n = st[t].n.array();
    const MatrixT<S> dn = (dh.array() * (S(1) - z)).matrix();
    const MatrixT<S> dz = (dh.array() * (hs[t].array() - n)).matrix();
    const MatrixT<S> dan = (dn.array() * (S(1) - n * n)).matrix();
    const MatrixT<S> dr = (dan.array() * st[t].hn.array()).matrix();
    MatrixT<S> dgi(3 * H, B), dgh(3 * H, B);
    dgi.middleRows(0, H) = (dr.array() * r * (S(1) - r)).matrix();
    dgi.middleRows(H, H) = (dz.array() * z * (S(1) - z)).matrix();
    dgi.middleRows(2 * H, H) = dan;
    dgh.middleRows(0, 2 * H) = dgi.middleRows(0, 2 * H);
    dgh.middleRows(2 * H, H) = (dan.array() * r).matrix();
    gr.w_ih += dgi * gru_input_at(x, s, t).transpose();
    gr.w_hh += dgh * hs[t].transpose();
    gr.b_ih += dgi.rowwise().sum();
    gr.b_hh += dgh.rowwise().sum();
    if (s.constant_input)
      dx += p.w_ih.transpose() * dgi;
    else
      dx.middleCols(t * B, B) = p.w_ih.transpose() * dgi;
    dh = (dh.array() * z).matrix() + p.w_hh.transpose() * dgh;
  }
  dh0 = dh;
}

}  // namespace reference
}  // namespace nmd::kernels
