// Compiled with -fno-exceptions -fno-rtti (tests/layers/CMakeLists.txt), as the
// game-engine inference library will compile the forward kernels: this file
// proves the kernel headers build that way; kernels_test.cpp runs it.
#include "kernels_noexcept.hpp"

namespace nmd::test {

void chain_forward_noexcept(const kernels::LstmParams<float>& lstm,
                            const kernels::GruParams<float>& gru, const MatrixT<float>& w,
                            const MatrixT<float>& b, const MatrixT<float>& x, Index B,
                            MatrixT<float>& out) noexcept {
  const Index I = x.rows(), H = lstm.w_hh.cols(), T = x.cols() / B;
  kernels::LstmWorkspace<float> lws;
  kernels::GruWorkspace<float> gws;
  MatrixT<float> y(H, T * B), c(H, B), z(H, T * B);
  kernels::lstm_forward<float>(lstm, x, {I, H, B, T, false}, nullptr, nullptr, y, c, lws);
  const MatrixT<float> h = y.rightCols(B);
  kernels::gru_forward<float>(gru, c, {H, H, B, T, true}, h.data(), z, gws);
  out.resize(w.rows(), T * B);
  kernels::linear_forward<float>(w, b, z, out);
}

}  // namespace nmd::test
