// Pieces shared by the recurrent and linear kernels: the shape of one pass over
// a sequence, raw-pointer maps, the sigmoid and a sizing helper that allocates
// only when a shape changes. Dimensions: I input, H hidden, B batch, T steps.
#pragma once

#include <Eigen/Core>

#include "nmd/core/types.hpp"

namespace nmd::kernels {

// One recurrent pass. The input is I x (T*B) (step t in columns [t*B, (t+1)*B)),
// or, with constant_input, I x B fed unchanged to every step (projected once).
struct SeqShape {
  Index I = 0, H = 0, B = 0, T = 0;
  bool constant_input = false;
  Index x_cols() const { return constant_input ? B : T * B; }
};

template <typename S>
using ConstMap = Eigen::Map<const MatrixT<S>>;
template <typename S>
using ArrayMap = Eigen::Map<Eigen::Array<S, Eigen::Dynamic, 1>>;
template <typename S>
using ConstArrayMap = Eigen::Map<const Eigen::Array<S, Eigen::Dynamic, 1>>;

// 1 / (1 + exp(-a)), element-wise; exp-based so tiny outputs keep their relative precision.
template <typename A>
auto sigmoid(const Eigen::ArrayBase<A>& a) {
  using S = typename A::Scalar;
  return (S(1) + (-a).exp()).inverse();
}

// Makes m rows x cols; Eigen reallocates only when the element count changes.
template <typename S>
void ensure_size(MatrixT<S>& m, Index rows, Index cols) {
  if (m.rows() != rows || m.cols() != cols) m.resize(rows, cols);
}

// out (R x 1) = the sum of the columns of m (R x C), column by column so it
// streams through memory (a row-wise reduction of a column-major matrix would not).
template <typename S, typename M>
void sum_columns(const M& m, MatrixT<S>& out) {
  out.setZero();
  for (Index j = 0; j < m.cols(); ++j) out += m.col(j);
}

}  // namespace nmd::kernels
