// The LSTM layer: the kernel adapter for the shared fused op.
#include "nmd/layers/lstm.hpp"

#include "nmd/core/kernels/lstm.hpp"
#include "recurrent_op.hpp"

namespace nmd::layers {
namespace detail {

struct LstmCell {
  static constexpr const char* kParamsName = "lstm.params";
  static constexpr const char* kLastName = "lstm.h_last";
  static constexpr const char* kCellName = "lstm.c_last";
  static constexpr bool kHasCell = true;
  using Workspace = kernels::LstmWorkspace<Scalar>;
  using Grads = kernels::LstmGrads<Scalar>;
  using Params = kernels::LstmParams<Scalar>;

  static Params params(const Matrix& w_ih, const Matrix& w_hh, const Matrix& b_ih,
                       const Matrix& b_hh) {
    return {w_ih, w_hh, b_ih, b_hh};
  }
  static Index param_rows(const kernels::SeqShape& s, int) { return 4 * s.H; }
  static Index param_cols(const kernels::SeqShape& s, int j) {
    return j == 0 ? s.I : j == 1 ? s.H : 1;
  }
  static void forward(const Params& p, const Matrix& x, const kernels::SeqShape& s,
                      const Scalar* h0, const Scalar* c0, Matrix& y, Matrix& c_last,
                      Workspace& ws) {
    kernels::lstm_forward<Scalar>(p, x, s, h0, c0, y, c_last, ws);
  }
  static void backward(const Params& p, const Matrix& x, const kernels::SeqShape& s,
                       const Scalar* h0, const Scalar* c0, const Matrix& y, const Matrix& dy,
                       const Scalar* dc_last, Grads& g, Scalar* dx, Scalar* dh0, Scalar* dc0,
                       Workspace& ws) {
    kernels::lstm_backward<Scalar>(p, x, s, h0, c0, y, dy, dc_last, g, dx, dh0, dc0, ws);
  }
};

}  // namespace detail

LSTM::LSTM(const std::string& prefix, Index input_size, Index hidden_size, Rng& rng)
    : RecurrentBase("LSTM", prefix, 4, input_size, hidden_size, rng) {}
LSTM::~LSTM() = default;
LSTM::LSTM(LSTM&&) noexcept = default;
LSTM& LSTM::operator=(LSTM&&) noexcept = default;

LstmResult LSTM::forward(ag::Var x, Index batch, ag::Var h0, ag::Var c0) {
  return run(x, check(x, batch, 0, false, h0, c0), h0, c0);
}

LstmResult LSTM::forward_constant(ag::Var x, Index steps, ag::Var h0, ag::Var c0) {
  return run(x, check(x, 0, steps, true, h0, c0), h0, c0);
}

LstmResult LSTM::run(ag::Var x, const kernels::SeqShape& s, ag::Var h0, ag::Var c0) {
  auto& op = detail::acquire(pool_, *x.tape, "lstm");
  const detail::RecurrentVars out = op.apply(*this, x, s, h0, c0);
  return {out.y, out.h, out.c};
}

}  // namespace nmd::layers
