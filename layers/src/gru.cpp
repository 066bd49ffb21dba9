// The GRU layer: the kernel adapter for the shared fused op.
#include "nmd/layers/gru.hpp"

#include "nmd/core/kernels/gru.hpp"
#include "recurrent_op.hpp"

namespace nmd::layers {
namespace detail {

struct GruCell {
  static constexpr const char* kParamsName = "gru.params";
  static constexpr const char* kLastName = "gru.h_last";
  static constexpr const char* kCellName = "";
  static constexpr bool kHasCell = false;
  using Workspace = kernels::GruWorkspace<Scalar>;
  using Grads = kernels::GruGrads<Scalar>;
  using Params = kernels::GruParams<Scalar>;

  static Params params(const Matrix& w_ih, const Matrix& w_hh, const Matrix& b_ih,
                       const Matrix& b_hh) {
    return {w_ih, w_hh, b_ih, b_hh};
  }
  static Index param_rows(const kernels::SeqShape& s, int) { return 3 * s.H; }
  static Index param_cols(const kernels::SeqShape& s, int j) {
    return j == 0 ? s.I : j == 1 ? s.H : 1;
  }
  // A GRU has no cell state: c0, c_last and their gradients are never used.
  static void forward(const Params& p, const Matrix& x, const kernels::SeqShape& s,
                      const Scalar* h0, const Scalar*, Matrix& y, Matrix&, Workspace& ws) {
    kernels::gru_forward<Scalar>(p, x, s, h0, y, ws);
  }
  static void backward(const Params& p, const Matrix& x, const kernels::SeqShape& s,
                       const Scalar* h0, const Scalar*, const Matrix& y, const Matrix& dy,
                       const Scalar*, Grads& g, Scalar* dx, Scalar* dh0, Scalar*, Workspace& ws) {
    kernels::gru_backward<Scalar>(p, x, s, h0, y, dy, g, dx, dh0, ws);
  }
};

}  // namespace detail

GRU::GRU(const std::string& prefix, Index input_size, Index hidden_size, Rng& rng)
    : RecurrentBase("GRU", prefix, 3, input_size, hidden_size, rng) {}
GRU::~GRU() = default;
GRU::GRU(GRU&&) noexcept = default;
GRU& GRU::operator=(GRU&&) noexcept = default;

GruResult GRU::forward(ag::Var x, Index batch, ag::Var h0) {
  return run(x, check(x, batch, 0, false, h0, {}), h0);
}

GruResult GRU::forward_constant(ag::Var x, Index steps, ag::Var h0) {
  return run(x, check(x, 0, steps, true, h0, {}), h0);
}

GruResult GRU::run(ag::Var x, const kernels::SeqShape& s, ag::Var h0) {
  auto& op = detail::acquire(pool_, *x.tape, "gru");
  const detail::RecurrentVars out = op.apply(*this, x, s, h0, {});
  return {out.y, out.h};
}

}  // namespace nmd::layers
