// nn.LSTM (one layer, batch_first=False semantics) as one fused autograd node
// over the whole sequence. Dimensions: I input, H hidden, B batch, T steps.
#pragma once

#include "nmd/layers/recurrent.hpp"

namespace nmd::layers {

struct LstmResult {
  ag::Var y;  // H x (T*B): h_t of every step
  ag::Var h;  // H x B: the final hidden state (the last B columns of y)
  ag::Var c;  // H x B: the final cell state
};

// The layer owns the op objects that hold each application's saved activations
// and workspace: a small pool, so it may be applied several times on one tape
// (each application takes an op not pending a backward on that tape). Applying
// it on two different tapes whose backward are both pending is not supported.
class LSTM : public RecurrentBase {
 public:
  // Parameters named "<prefix>.weight_ih_l0" etc.
  LSTM(const std::string& prefix, Index input_size, Index hidden_size, Rng& rng);
  ~LSTM();
  LSTM(LSTM&&) noexcept;
  LSTM& operator=(LSTM&&) noexcept;

  // x: I x (T*B) with T = x.cols() / batch; h0, c0: H x B or empty (zeros).
  LstmResult forward(ag::Var x, Index batch, ag::Var h0 = {}, ag::Var c0 = {});
  // x: I x B, the same input at each of `steps` steps (projected once).
  LstmResult forward_constant(ag::Var x, Index steps, ag::Var h0 = {}, ag::Var c0 = {});

 private:
  LstmResult run(ag::Var x, const kernels::SeqShape& s, ag::Var h0, ag::Var c0);
  std::vector<std::unique_ptr<detail::RecurrentOp<detail::LstmCell>>> pool_;
};

}  // namespace nmd::layers
