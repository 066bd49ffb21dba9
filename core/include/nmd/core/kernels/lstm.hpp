// The whole-sequence LSTM kernel (PyTorch nn.LSTM semantics, gates i, f, g, o)
// with its hand-written back-propagation through time, and a plain per-step
// reference version the tests compare it with. See docs/kernels.md.
//
// Dimensions: I input, H hidden, B batch, T steps. Shapes:
//   w_ih 4H x I, w_hh 4H x H, b_ih 4H x 1, b_hh 4H x 1 (rows: i, f, g, o blocks of H)
//   x I x (T*B) (or I x B with SeqShape::constant_input), h0, c0 H x B (optional)
//   y H x (T*B): h_t of every step; c_last H x B: c_{T-1}
// The tuned kernel never allocates once its workspace is sized, never throws,
// logs or starts threads (the layer in layers/ splits the batch between threads).
#pragma once

#include <cmath>
#include <vector>

#include "nmd/core/kernels/common.hpp"

namespace nmd::kernels {

template <typename S>
struct LstmParams {
  ConstMatRef<S> w_ih, w_hh, b_ih, b_hh;
};

// Weight gradients: the backward ADDS into them.
template <typename S>
struct LstmGrads {
  MatRef<S> w_ih, w_hh, b_ih, b_hh;
};

// Saved activations and scratch of one pass; sized by size(), then reused.
template <typename S>
struct LstmWorkspace {
  MatrixT<S> gates;   // 4H x (T*B): W_ih x_t first, then the activations i, f, g, o
  MatrixT<S> cell;    // H x (T*B): c_t
  MatrixT<S> tcell;   // H x (T*B): tanh(c_t)
  MatrixT<S> gx;      // 4H x B: W_ih x of a constant input
  MatrixT<S> dgates;  // 4H x (T*B): d(loss)/d(gate pre-activations)
  MatrixT<S> dgsum;   // 4H x B: sum over steps of dgates (constant input)
  MatrixT<S> dh;      // H x B: d(loss)/d(h_t) carried back from step t+1
  MatrixT<S> dc;      // H x B: d(loss)/d(c_t) carried back
  MatrixT<S> bias;    // 4H x 1: b_ih + b_hh
  MatrixT<S> dbias;   // 4H x 1: sum over all columns of dgates

  void size(const SeqShape& s) {
    ensure_size(gates, 4 * s.H, s.T * s.B);
    ensure_size(cell, s.H, s.T * s.B);
    ensure_size(tcell, s.H, s.T * s.B);
    ensure_size(gx, 4 * s.H, s.constant_input ? s.B : 0);
    ensure_size(dgates, 4 * s.H, s.T * s.B);
    ensure_size(dgsum, 4 * s.H, s.constant_input ? s.B : 0);
    ensure_size(dh, s.H, s.B);
    ensure_size(dc, s.H, s.B);
    ensure_size(bias, 4 * s.H, 1);
    ensure_size(dbias, 4 * s.H, 1);
  }
};

// The recurrence of lstm_forward, once ws (sized for s) holds the input
// projection W_ih x in ws.gates (ws.gx with constant_input). For callers that
// share one projection between sequences: the inference stream steps several
// windows on the same frame. h0, c0: H x B column-major, or null for zeros;
// mul: the product policy (common.hpp).
template <typename S, typename Mul = EigenProduct>
void lstm_forward_recurrence(const LstmParams<S>& p, const SeqShape& s, const S* h0, const S* c0,
                             MatRef<S> y, MatRef<S> c_last, LstmWorkspace<S>& ws,
                             const Mul& mul = Mul{}) noexcept {
  const Index H = s.H, B = s.B, T = s.T;
  ws.bias = p.b_ih + p.b_hh;
  const S* bias = ws.bias.data();
  for (Index t = 0; t < T; ++t) {
    auto g = ws.gates.middleCols(t * B, B);  // 4H x B, contiguous
    if (s.constant_input) g = ws.gx;
    // The four gate products of the step as one GEMM.
    if (t > 0)
      mul(g, p.w_hh, y.middleCols((t - 1) * B, B), true);
    else if (h0 != nullptr)
      mul(g, p.w_hh, ConstMap<S>(h0, H, B), true);
    for (Index b = 0; b < B; ++b) {  // the element-wise gate math, one fused pass per column
      const Index col = t * B + b;
      S* gc = ws.gates.col(col).data();
      ArrayMap<S> gi(gc, H), gf(gc + H, H), gg(gc + 2 * H, H), go(gc + 3 * H, H);
      gi = sigmoid(gi + ConstArrayMap<S>(bias, H));
      gf = sigmoid(gf + ConstArrayMap<S>(bias + H, H));
      gg = (gg + ConstArrayMap<S>(bias + 2 * H, H)).tanh();
      go = sigmoid(go + ConstArrayMap<S>(bias + 3 * H, H));
      ArrayMap<S> c(ws.cell.col(col).data(), H), tc(ws.tcell.col(col).data(), H);
      const S* cp = t > 0 ? ws.cell.col(col - B).data() : (c0 != nullptr ? c0 + b * H : nullptr);
      if (cp != nullptr)
        c = gf * ConstArrayMap<S>(cp, H) + gi * gg;  // c_t = f .* c_{t-1} + i .* g
      else
        c = gi * gg;
      tc = c.tanh();
      ArrayMap<S>(y.col(col).data(), H) = go * tc;  // h_t = o .* tanh(c_t)
    }
  }
  c_last = ws.cell.middleCols((T - 1) * B, B);
}

// Forward over the whole sequence. h0, c0: H x B column-major, or null for zeros.
template <typename S>
void lstm_forward(const LstmParams<S>& p, const ConstMatRef<S>& x, const SeqShape& s, const S* h0,
                  const S* c0, MatRef<S> y, MatRef<S> c_last, LstmWorkspace<S>& ws) noexcept {
  ws.size(s);
  // The input projection of all steps as one GEMM (or once for a constant input).
  if (s.constant_input)
    ws.gx.noalias() = p.w_ih * x;
  else
    ws.gates.noalias() = p.w_ih * x;
  lstm_forward_recurrence(p, s, h0, c0, y, c_last, ws);
}

// Back-propagation through time. dy: H x (T*B), d(loss)/d(h_t) from outside
// (the final h's gradient added into its last B columns); dc_last: H x B or null.
// Weight gradients accumulate into g; dx (I x x_cols), dh0, dc0 (H x B) are
// written when non-null. x, h0, c0, y and ws are those of the forward.
template <typename S>
void lstm_backward(const LstmParams<S>& p, const ConstMatRef<S>& x, const SeqShape& s, const S* h0,
                   const S* c0, const ConstMatRef<S>& y, const ConstMatRef<S>& dy, const S* dc_last,
                   LstmGrads<S>& g, S* dx, S* dh0, S* dc0, LstmWorkspace<S>& ws) noexcept {
  const Index H = s.H, B = s.B, T = s.T;
  ws.dh.setZero();
  if (dc_last != nullptr)
    ws.dc = ConstMap<S>(dc_last, H, B);
  else
    ws.dc.setZero();
  for (Index t = T - 1; t >= 0; --t) {
    for (Index b = 0; b < B; ++b) {
      const Index col = t * B + b;
      const S* a = ws.gates.col(col).data();
      ConstArrayMap<S> i(a, H), f(a + H, H), gg(a + 2 * H, H), o(a + 3 * H, H);
      ConstArrayMap<S> tc(ws.tcell.col(col).data(), H);
      ArrayMap<S> dh(ws.dh.col(b).data(), H), dc(ws.dc.col(b).data(), H);
      dh += ConstArrayMap<S>(dy.col(col).data(), H);  // dh_t = dy_t + W_hh^T dgates_{t+1}
      S* d = ws.dgates.col(col).data();
      ArrayMap<S> di(d, H), df(d + H, H), dg(d + 2 * H, H), dout(d + 3 * H, H);
      dc += dh * o * (S(1) - tc.square());  // dc_t += dh .* o .* (1 - tanh^2 c_t)
      dout = dh * tc * o * (S(1) - o);      // d(pre o) = dh .* tanh c .* o(1-o)
      di = dc * gg * i * (S(1) - i);        // d(pre i) = dc .* g .* i(1-i)
      dg = dc * i * (S(1) - gg.square());   // d(pre g) = dc .* i .* (1-g^2)
      const S* cp = t > 0 ? ws.cell.col(col - B).data() : (c0 != nullptr ? c0 + b * H : nullptr);
      if (cp != nullptr)
        df = dc * ConstArrayMap<S>(cp, H) * f * (S(1) - f);  // d(pre f) = dc .* c_{t-1} .* f(1-f)
      else
        df.setZero();
      dc *= f;  // dc_{t-1} = dc_t .* f
    }
    const auto dgt = ws.dgates.middleCols(t * B, B);
    if (t > 0)
      ws.dh.noalias() = p.w_hh.transpose() * dgt;  // dh_{t-1} = W_hh^T dgates_t
    else if (dh0 != nullptr)
      Eigen::Map<MatrixT<S>>(dh0, H, B).noalias() = p.w_hh.transpose() * dgt;
  }
  if (dc0 != nullptr) Eigen::Map<MatrixT<S>>(dc0, H, B) = ws.dc;
  // Parameter gradients over all steps at once.
  sum_columns(ws.dgates, ws.dbias);  // db = sum over steps and batch of dgates
  g.b_ih += ws.dbias;
  g.b_hh += ws.dbias;
  if (T > 1)  // dW_hh += sum_t dgates_t h_{t-1}^T
    g.w_hh.noalias() += ws.dgates.rightCols((T - 1) * B) * y.leftCols((T - 1) * B).transpose();
  if (h0 != nullptr) g.w_hh.noalias() += ws.dgates.leftCols(B) * ConstMap<S>(h0, H, B).transpose();
  if (s.constant_input) {
    ws.dgsum = ws.dgates.leftCols(B);
    for (Index t = 1; t < T; ++t) ws.dgsum += ws.dgates.middleCols(t * B, B);
    g.w_ih.noalias() += ws.dgsum * x.transpose();  // dW_ih += (sum_t dgates_t) x^T
    if (dx != nullptr) Eigen::Map<MatrixT<S>>(dx, s.I, B).noalias() = p.w_ih.transpose() * ws.dgsum;
  } else {
    g.w_ih.noalias() += ws.dgates * x.transpose();  // dW_ih += sum_t dgates_t x_t^T
    if (dx != nullptr)
      Eigen::Map<MatrixT<S>>(dx, s.I, T * B).noalias() = p.w_ih.transpose() * ws.dgates;
  }
}

// ---- the plain reference: per step, unfused, allocating, obviously PyTorch's equations ----
namespace reference {

template <typename S>
MatrixT<S> input_at(const ConstMatRef<S>& x, const SeqShape& s, Index t) {
  return s.constant_input ? MatrixT<S>(x) : MatrixT<S>(x.middleCols(t * s.B, s.B));
}
template <typename S>
MatrixT<S> sigm(const MatrixT<S>& a) {
  return a.unaryExpr([](S v) { return S(1) / (S(1) + std::exp(-v)); });
}
template <typename S>
MatrixT<S> tanhm(const MatrixT<S>& a) {
  return a.unaryExpr([](S v) { return std::tanh(v); });
}

// Same contract as kernels::lstm_forward; h0 / c0 empty (0 x 0) means zeros.
template <typename S>
void lstm_forward(const LstmParams<S>& p, const ConstMatRef<S>& x, const SeqShape& s,
                  const MatrixT<S>& h0, const MatrixT<S>& c0, MatrixT<S>& y, MatrixT<S>& c_last) {
  const Index H = s.H, B = s.B;
  MatrixT<S> h = h0.size() ? h0 : MatrixT<S>::Zero(H, B);
  MatrixT<S> c = c0.size() ? c0 : MatrixT<S>::Zero(H, B);
  y.resize(H, s.T * B);
  for (Index t = 0; t < s.T; ++t) {
    MatrixT<S> pre = p.w_ih * input_at(x, s, t) + p.w_hh * h;
    pre.colwise() += (p.b_ih + p.b_hh).col(0);
    const MatrixT<S> i = sigm<S>(pre.middleRows(0, H)), f = sigm<S>(pre.middleRows(H, H));
    const MatrixT<S> g = tanhm<S>(pre.middleRows(2 * H, H)), o = sigm<S>(pre.middleRows(3 * H, H));
    c = (f.array() * c.array() + i.array() * g.array()).matrix();
    h = (o.array() * tanhm<S>(c).array()).matrix();
    y.middleCols(t * B, B) = h;
  }
  c_last = c;
}

// Same contract as kernels::lstm_backward, recomputing the forward; writes dx, dh0, dc0.
template <typename S>
void lstm_backward(const LstmParams<S>& p, const ConstMatRef<S>& x, const SeqShape& s,
                   const MatrixT<S>& h0, const MatrixT<S>& c0, const MatrixT<S>& dy,
                   const MatrixT<S>& dc_last, LstmGrads<S>& gr, MatrixT<S>& dx, MatrixT<S>& dh0,
                   MatrixT<S>& dc0) {
  const Index H = s.H, B = s.B, T = s.T;
  std::vector<MatrixT<S>> hs(T + 1), cs(T + 1), is(T), fs(T), gs(T), os(T);
  hs[0] = h0.size() ? h0 : MatrixT<S>::Zero(H, B);
  cs[0] = c0.size() ? c0 : MatrixT<S>::Zero(H, B);
  for (Index t = 0; t < T; ++t) {
    MatrixT<S> pre = p.w_ih * input_at(x, s, t) + p.w_hh * hs[t];
    pre.colwise() += (p.b_ih + p.b_hh).col(0);
    is[t] = sigm<S>(pre.middleRows(0, H));
    fs[t] = sigm<S>(pre.middleRows(H, H));
    gs[t] = tanhm<S>(pre.middleRows(2 * H, H));
    os[t] = sigm<S>(pre.middleRows(3 * H, H));
    cs[t + 1] = (fs[t].array() * cs[t].array() + is[t].array() * gs[t].array()).matrix();
    hs[t + 1] = (os[t].array() * tanhm<S>(cs[t + 1]).array()).matrix();
  }
  dx = MatrixT<S>::Zero(s.I, s.x_cols());
  MatrixT<S> dh = MatrixT<S>::Zero(H, B);
  MatrixT<S> dc = dc_last.size() ? dc_last : MatrixT<S>::Zero(H, B);
  for (Index t = T - 1; t >= 0; --t) {
    dh += dy.middleCols(t * B, B);
    const MatrixT<S> tc = tanhm<S>(cs[t + 1]);
    const auto one = MatrixT<S>::Ones(H, B).array();
    dc.array() += dh.array() * os[t].array() * (one - tc.array().square());
    MatrixT<S> d(4 * H, B);
    d.middleRows(0, H) =
        (dc.array() * gs[t].array() * is[t].array() * (one - is[t].array())).matrix();
    d.middleRows(H, H) =
        (dc.array() * cs[t].array() * fs[t].array() * (one - fs[t].array())).matrix();
    d.middleRows(2 * H, H) = (dc.array() * is[t].array() * (one - gs[t].array().square())).matrix();
    d.middleRows(3 * H, H) =
        (dh.array() * tc.array() * os[t].array() * (one - os[t].array())).matrix();
    const MatrixT<S> xt = input_at(x, s, t);
    gr.w_ih += d * xt.transpose();
    gr.w_hh += d * hs[t].transpose();
    gr.b_ih += d.rowwise().sum();
    gr.b_hh += d.rowwise().sum();
    if (s.constant_input)
      dx += p.w_ih.transpose() * d;
    else
      dx.middleCols(t * B, B) = p.w_ih.transpose() * d;
    dh = p.w_hh.transpose() * d;
    dc = (dc.array() * fs[t].array()).matrix();
  }
  dh0 = dh;
  dc0 = dc;
}

}  // namespace reference
}  // namespace nmd::kernels
