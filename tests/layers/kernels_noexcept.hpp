// The forward kernels chained as an inference host would run them (LSTM, then
// a GRU fed the final cell state at every step from the final hidden state,
// then a Linear on every step), built in a translation unit without exceptions
// or RTTI. Dimensions: I input, H hidden, O output, B batch, T = x.cols() / B.
#pragma once

#include "nmd/core/kernels/gru.hpp"
#include "nmd/core/kernels/linear.hpp"
#include "nmd/core/kernels/lstm.hpp"

namespace nmd::test {

// out: O x (T*B).
void chain_forward_noexcept(const kernels::LstmParams<float>& lstm,
                            const kernels::GruParams<float>& gru, const MatrixT<float>& w,
                            const MatrixT<float>& b, const MatrixT<float>& x, Index B,
                            MatrixT<float>& out) noexcept;

}  // namespace nmd::test
