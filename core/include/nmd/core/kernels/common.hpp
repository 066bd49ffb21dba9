// Pieces shared by the recurrent and linear kernels: the shape of one pass over
// a sequence, raw-pointer maps, the sigmoid and a sizing helper that allocates
// only when a shape changes. Dimensions: I input, H hidden, B batch, T steps.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <type_traits>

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

// The matrix products of the forward kernels go through a product policy:
// dst = a b, or dst += a b with accumulate. The default is Eigen's product as
// written; inference that must never allocate passes StackProduct.
struct EigenProduct {
  template <typename Dst, typename A, typename B>
  void operator()(Dst&& dst, const A& a, const B& b, bool accumulate) const noexcept {
    if (accumulate)
      dst.noalias() += a * b;
    else
      dst.noalias() = a * b;
  }
};

// Eigen's product, tiled so it never takes memory from the heap. A GEMM packs
// a kc x mc block of `a` and a kc x nc block of `b` (kc <= k, mc <= m, nc <= n
// for a of m x k, b of k x n) into buffers it puts on the stack up to
// EIGEN_STACK_ALLOCATION_LIMIT bytes and on the heap beyond: with tiles of at
// most r = limit / (2 k sizeof(S)) rows of a and r columns of b, both blocks
// stay below limit / 2. The cost is a re-packing of each b tile per row tile
// (k n / r floats copied per row tile, against m k n multiply-adds). Fewer than
// min_cols columns go as one matrix-vector product each (no packing at all),
// which also makes a product of a few columns exactly Eigen's GEMV per column.
struct StackProduct {
  Index min_cols = 8;

  template <typename Dst, typename A, typename B>
  void operator()(Dst&& dst, const A& a, const B& b, bool accumulate) const noexcept {
    using S = typename std::decay_t<Dst>::Scalar;
    const Index m = a.rows(), k = a.cols(), n = b.cols();
    if (n < min_cols) {
      for (Index j = 0; j < n; ++j) EigenProduct{}(dst.col(j), a, b.col(j), accumulate);
      return;
    }
    const Index r =
        std::max<Index>(16, static_cast<Index>(EIGEN_STACK_ALLOCATION_LIMIT / (2 * sizeof(S))) /
                                std::max<Index>(k, 1) / 16 * 16);
    for (Index j = 0; j < n; j += r) {
      const Index nj = std::min(r, n - j);
      for (Index i = 0; i < m; i += r) {
        const Index mi = std::min(r, m - i);
        EigenProduct{}(dst.block(i, j, mi, nj), a.middleRows(i, mi), b.middleCols(j, nj),
                       accumulate);
      }
    }
  }
};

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
