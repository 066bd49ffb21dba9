// nn.GRU (one layer, batch_first=False semantics) as one fused autograd node
// over the whole sequence. Dimensions: I input, H hidden, B batch, T steps.
#pragma once

#include "nmd/layers/recurrent.hpp"

namespace nmd::layers {

struct GruResult {
  ag::Var y;  // H x (T*B): h_t of every step
  ag::Var h;  // H x B: the final hidden state (the last B columns of y)
};

// Owns a small pool of op objects like LSTM (see lstm.hpp).
class GRU : public RecurrentBase {
 public:
  GRU(const std::string& prefix, Index input_size, Index hidden_size, Rng& rng);
  ~GRU();
  GRU(GRU&&) noexcept;
  GRU& operator=(GRU&&) noexcept;

  // x: I x (T*B) with T = x.cols() / batch; h0: H x B or empty (zeros).
  GruResult forward(ag::Var x, Index batch, ag::Var h0 = {});
  // x: I x B, the same input at each of `steps` steps (projected once): NMD's decoders.
  GruResult forward_constant(ag::Var x, Index steps, ag::Var h0 = {});

 private:
  GruResult run(ag::Var x, const kernels::SeqShape& s, ag::Var h0);
  std::vector<std::unique_ptr<detail::RecurrentOp<detail::GruCell>>> pool_;
};

}  // namespace nmd::layers
