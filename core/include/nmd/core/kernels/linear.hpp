// The fused linear kernel y = W x + b and its backward, with a plain reference.
// Dimensions: I input, O output, N columns (samples, or T*B steps of a batch).
// Shapes: w O x I, b O x 1, x I x N, y O x N. The backward is split into the
// weight part and the input part so a caller can give each thread a row range
// of dW (no two threads write one buffer) and a column range of dx.
#pragma once

#include "nmd/core/kernels/common.hpp"

namespace nmd::kernels {

// y = W x + b (y written); mul: the product policy (common.hpp).
template <typename S, typename Mul = EigenProduct>
void linear_forward(const ConstMatRef<S>& w, const ConstMatRef<S>& b, const ConstMatRef<S>& x,
                    MatRef<S> y, const Mul& mul = Mul{}) noexcept {
  mul(y, w, x, false);
  y.colwise() += b.col(0);
}

// dW += dy x^T, db += sum over columns of dy. Pass row blocks of dW, db, dy to
// compute a part of the rows.
template <typename S>
void linear_backward_weights(const ConstMatRef<S>& x, const ConstMatRef<S>& dy, MatRef<S> dw,
                             MatRef<S> db) noexcept {
  dw.noalias() += dy * x.transpose();                     // dL/dW = dy x^T
  for (Index j = 0; j < dy.cols(); ++j) db += dy.col(j);  // dL/db = sum_j dy_j
}

// dx += W^T dy. It accumulates (unlike the recurrent kernels' input gradients)
// because the product can add straight into the caller's buffer without a temporary.
template <typename S>
void linear_backward_input(const ConstMatRef<S>& w, const ConstMatRef<S>& dy,
                           MatRef<S> dx) noexcept {
  dx.noalias() += w.transpose() * dy;  // dL/dx = W^T dy
}

namespace reference {

template <typename S>
MatrixT<S> linear_forward(const MatrixT<S>& w, const MatrixT<S>& b, const MatrixT<S>& x) {
  MatrixT<S> y(w.rows(), x.cols());
  for (Index j = 0; j < x.cols(); ++j)
    for (Index i = 0; i < w.rows(); ++i) {
      S acc = b(i, 0);
      for (Index k = 0; k < w.cols(); ++k) acc += w(i, k) * x(k, j);
      y(i, j) = acc;
    }
  return y;
}

}  // namespace reference
}  // namespace nmd::kernels
