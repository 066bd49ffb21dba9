// The fused whole-sequence node shared by LSTM and GRU: threads, gather and
// scatter of each thread's share of the batch, the weight-gradient reduction,
// the op pool and the nodes that expose the final states. A Cell (lstm.cpp,
// gru.cpp) adapts one kernel. Dimensions: I input, H hidden, G gates, B batch, T steps.
#pragma once

#include <memory>
#include <vector>

#include "nmd/layers/recurrent.hpp"
#include "threads.hpp"

namespace nmd::layers::detail {

// dst (D x steps*n) = the columns [b0, b0 + n) of each step of src (D x steps*B).
inline void gather_cols(const Matrix& src, Index B, Index steps, Index b0, Index n, Matrix& dst) {
  kernels::ensure_size(dst, src.rows(), steps * n);
  for (Index t = 0; t < steps; ++t) dst.middleCols(t * n, n) = src.middleCols(t * B + b0, n);
}
// The inverse of gather_cols: writes (or adds) part into its columns of dst.
inline void scatter_cols(const Matrix& part, Index B, Index steps, Index b0, Index n, Matrix& dst,
                         bool add) {
  for (Index t = 0; t < steps; ++t) {
    if (add)
      dst.middleCols(t * B + b0, n) += part.middleCols(t * n, n);
    else
      dst.middleCols(t * B + b0, n) = part.middleCols(t * n, n);
  }
}

// The backward of a node whose value is the last cols columns of its input.
void last_cols_backward(ag::Tape& tape, const ag::Node& self);

// The final cell state's node: its gradient is handed to the owning op.
struct StateGrad final : ag::CustomOp {
  Matrix* target = nullptr;  // H x B
  void backward(ag::Tape&, const ag::Node& self) override { *target += self.grad; }
};

// push_custom with 2 to 4 inputs known only at run time.
ag::Var push_custom_n(ag::Tape& tape, const char* op, Index rows, Index cols, const ag::Var* in,
                      int n, ag::CustomOp* custom);

// The handles one application returns: y, the final h and (LSTM) the final c.
struct RecurrentVars {
  ag::Var y, h, c;
};

template <class Cell>
class RecurrentOp final : public ag::CustomOp {
 public:
  struct Slot {
    typename Cell::Workspace ws;
    Matrix x, h0, c0, y, c_last, dy, dc_last, dx, dh0, dc0;  // this thread's columns
    Matrix g[4];  // this thread's gradients of w_ih, w_hh, b_ih, b_hh
  };

  // The op keeps no reference to its layer (layers are movable): apply() reads
  // the layer, backward() reads the parameters from the tape.
  explicit RecurrentOp(const char* name) : name_(name) { state_grad_.target = &dc_last_; }

  // Is this op's node on `tape` still waiting for its backward?
  bool pending_on(const ag::Tape& tape) const {
    return tape_ == &tape && node_ >= 0 && node_ < tape.size() && tape.node(node_).custom == this;
  }

  // Records the nodes and runs the forward. Returns {y, h_last, c_last (LSTM)}.
  RecurrentVars apply(RecurrentBase& layer, ag::Var x, const kernels::SeqShape& s, ag::Var h0,
                      ag::Var c0) {
    ag::Tape& tape = *x.tape;
    s_ = s;
    has_h0_ = h0.valid();
    has_c0_ = c0.valid();
    const ag::Var params =
        tape.push(Cell::kParamsName, 0, 0,
                  {tape.param(layer.weight_ih_l0), tape.param(layer.weight_hh_l0),
                   tape.param(layer.bias_ih_l0), tape.param(layer.bias_hh_l0)},
                  nullptr);
    ag::Var in[4] = {x, params, {}, {}};  // no heap: a step allocates nothing once sized
    int n_in = 2;
    if (has_h0_) in[n_in++] = h0;
    if (has_c0_) in[n_in++] = c0;
    const ag::Var y = push_custom_n(tape, name_, s.H, s.T * s.B, in, n_in, this);
    tape_ = &tape;
    node_ = y.id;
    kernels::ensure_size(c_last_, Cell::kHasCell ? s.H : 0, s.B);
    forward(layer, tape.value(x.id), has_h0_ ? &tape.value(h0.id) : nullptr,
            has_c0_ ? &tape.value(c0.id) : nullptr, tape.mutable_value(y));
    kernels::ensure_size(dc_last_, c_last_.rows(), c_last_.cols());
    dc_last_.setZero();

    RecurrentVars out{y, {}, {}};
    out.h = tape.push(Cell::kLastName, s.H, s.B, {y}, &last_cols_backward);
    tape.mutable_value(out.h) = tape.value(y.id).rightCols(s.B);
    if (Cell::kHasCell) {
      out.c = tape.push_custom(Cell::kCellName, s.H, s.B, {y}, &state_grad_);
      tape.mutable_value(out.c) = c_last_;
    }
    return out;
  }

  void backward(ag::Tape& tape, const ag::Node& self) override {
    const kernels::SeqShape s = s_;
    const Matrix& x = tape.value(self.inputs[0]);
    const Matrix* h0 = has_h0_ ? &tape.value(self.inputs[2]) : nullptr;
    const Matrix* c0 = has_c0_ ? &tape.value(self.inputs[has_h0_ ? 3 : 2]) : nullptr;
    const bool want_dx = tape.needs_grad(self.inputs[0]);
    const bool want_dh0 = has_h0_ && tape.needs_grad(self.inputs[2]);
    const bool want_dc0 = has_c0_ && tape.needs_grad(self.inputs[has_h0_ ? 3 : 2]);
    const ag::Node& pnode = tape.node(self.inputs[1]);
    Matrix* pgrad[4];
    for (int j = 0; j < 4; ++j)
      pgrad[j] = tape.needs_grad(pnode.inputs[j]) ? &tape.grad(pnode.inputs[j]) : nullptr;
    const auto params = Cell::params(tape.value(pnode.inputs[0]), tape.value(pnode.inputs[1]),
                                     tape.value(pnode.inputs[2]), tape.value(pnode.inputs[3]));
    const Index steps = s.constant_input ? 1 : s.T;

    if (threads_used_ == 1) {
      Slot& sl = slots_[0];
      for (int j = 0; j < 4; ++j) {
        if (pgrad[j] == nullptr) {  // a frozen parameter: a scratch target
          kernels::ensure_size(sl.g[j], Cell::param_rows(s, j), Cell::param_cols(s, j));
          sl.g[j].setZero();
        }
      }
      typename Cell::Grads g{*(pgrad[0] ? pgrad[0] : &sl.g[0]), *(pgrad[1] ? pgrad[1] : &sl.g[1]),
                             *(pgrad[2] ? pgrad[2] : &sl.g[2]), *(pgrad[3] ? pgrad[3] : &sl.g[3])};
      if (want_dx) kernels::ensure_size(sl.dx, s.I, s.x_cols());
      if (want_dh0) kernels::ensure_size(sl.dh0, s.H, s.B);
      if (want_dc0) kernels::ensure_size(sl.dc0, s.H, s.B);
      Cell::backward(params, x, s, h0 ? h0->data() : nullptr, c0 ? c0->data() : nullptr, self.value,
                     self.grad, Cell::kHasCell ? dc_last_.data() : nullptr, g,
                     want_dx ? sl.dx.data() : nullptr, want_dh0 ? sl.dh0.data() : nullptr,
                     want_dc0 ? sl.dc0.data() : nullptr, sl.ws);
      if (want_dx) tape.grad(self.inputs[0]) += sl.dx;
      if (want_dh0) tape.grad(self.inputs[2]) += sl.dh0;
      if (want_dc0) tape.grad(self.inputs[has_h0_ ? 3 : 2]) += sl.dc0;
      return;
    }
    // Each thread: the whole backward recurrence for its share of the batch,
    // its own weight-gradient buffers; input gradients go to disjoint columns.
    Matrix* dxg = want_dx ? &tape.grad(self.inputs[0]) : nullptr;
    Matrix* dh0g = want_dh0 ? &tape.grad(self.inputs[2]) : nullptr;
    Matrix* dc0g = want_dc0 ? &tape.grad(self.inputs[has_h0_ ? 3 : 2]) : nullptr;
    const int nt = threads_used_;
    auto recurrence = [&](int k) {
      Slot& sl = slots_[static_cast<std::size_t>(k)];
      const Range r = split(s.B, nt, k);
      kernels::SeqShape sk = s;
      sk.B = r.size;
      gather_cols(self.grad, s.B, s.T, r.begin, r.size, sl.dy);
      if (Cell::kHasCell) gather_cols(dc_last_, s.B, 1, r.begin, r.size, sl.dc_last);
      for (int j = 0; j < 4; ++j) {
        kernels::ensure_size(sl.g[j], Cell::param_rows(s, j), Cell::param_cols(s, j));
        sl.g[j].setZero();
      }
      typename Cell::Grads g{sl.g[0], sl.g[1], sl.g[2], sl.g[3]};
      if (want_dx) kernels::ensure_size(sl.dx, s.I, sk.x_cols());
      if (want_dh0) kernels::ensure_size(sl.dh0, s.H, sk.B);
      if (want_dc0) kernels::ensure_size(sl.dc0, s.H, sk.B);
      Cell::backward(params, sl.x, sk, h0 ? sl.h0.data() : nullptr, c0 ? sl.c0.data() : nullptr,
                     sl.y, sl.dy, Cell::kHasCell ? sl.dc_last.data() : nullptr, g,
                     want_dx ? sl.dx.data() : nullptr, want_dh0 ? sl.dh0.data() : nullptr,
                     want_dc0 ? sl.dc0.data() : nullptr, sl.ws);
      if (dxg) scatter_cols(sl.dx, s.B, steps, r.begin, r.size, *dxg, true);
      if (dh0g) scatter_cols(sl.dh0, s.B, 1, r.begin, r.size, *dh0g, true);
      if (dc0g) scatter_cols(sl.dc0, s.B, 1, r.begin, r.size, *dc0g, true);
    };
    // After the one meeting of the layer, thread k sums rows [r.begin, r.end) of
    // every parameter's per-thread gradients, so no two threads write one row.
    auto reduce = [&](int k) {
      for (int j = 0; j < 4; ++j) {
        if (pgrad[j] == nullptr) continue;
        const Range r = split(pgrad[j]->rows(), nt, k);
        for (int m = 0; m < nt; ++m)
          pgrad[j]->middleRows(r.begin, r.size) +=
              slots_[static_cast<std::size_t>(m)].g[j].middleRows(r.begin, r.size);
      }
    };
    run_threads_then(nt, recurrence, reduce);
  }

  StateGrad state_grad_;

 private:
  void forward(const RecurrentBase& layer, const Matrix& x, const Matrix* h0, const Matrix* c0,
               Matrix& y) {
    const kernels::SeqShape s = s_;
    const auto params = Cell::params(layer.weight_ih_l0.value, layer.weight_hh_l0.value,
                                     layer.bias_ih_l0.value, layer.bias_hh_l0.value);
    const int nt = static_cast<int>(std::min<Index>(layer.num_threads(), s.B));
    threads_used_ = nt;
    if (slots_.size() < static_cast<std::size_t>(nt)) slots_.resize(static_cast<std::size_t>(nt));
    if (nt == 1) {
      Cell::forward(params, x, s, h0 ? h0->data() : nullptr, c0 ? c0->data() : nullptr, y, c_last_,
                    slots_[0].ws);
      return;
    }
    const Index steps = s.constant_input ? 1 : s.T;
    run_threads(nt, [&](int k) {
      Slot& sl = slots_[static_cast<std::size_t>(k)];
      const Range r = split(s.B, nt, k);
      kernels::SeqShape sk = s;
      sk.B = r.size;
      gather_cols(x, s.B, steps, r.begin, r.size, sl.x);
      if (h0) gather_cols(*h0, s.B, 1, r.begin, r.size, sl.h0);
      if (c0) gather_cols(*c0, s.B, 1, r.begin, r.size, sl.c0);
      kernels::ensure_size(sl.y, s.H, s.T * r.size);
      kernels::ensure_size(sl.c_last, c_last_.rows(), r.size);
      Cell::forward(params, sl.x, sk, h0 ? sl.h0.data() : nullptr, c0 ? sl.c0.data() : nullptr,
                    sl.y, sl.c_last, sl.ws);
      scatter_cols(sl.y, s.B, s.T, r.begin, r.size, y, false);
      if (Cell::kHasCell) scatter_cols(sl.c_last, s.B, 1, r.begin, r.size, c_last_, false);
    });
  }

  const char* name_;
  kernels::SeqShape s_;
  bool has_h0_ = false, has_c0_ = false;
  int threads_used_ = 1;
  std::vector<Slot> slots_;
  Matrix c_last_, dc_last_;  // H x B (LSTM; 0 x B for GRU)
  const ag::Tape* tape_ = nullptr;
  int node_ = -1;
};

// The op of the pool not pending a backward on tape (a new one if all are).
template <class Cell>
RecurrentOp<Cell>& acquire(std::vector<std::unique_ptr<RecurrentOp<Cell>>>& pool,
                           const ag::Tape& tape, const char* name) {
  for (auto& op : pool)
    if (!op->pending_on(tape)) return *op;
  pool.push_back(std::make_unique<RecurrentOp<Cell>>(name));
  return *pool.back();
}

}  // namespace nmd::layers::detail
