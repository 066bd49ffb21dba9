// Eigen aliases used across the project. A tensor is a column-major matrix with
// features in rows and samples in columns: a batch of B vectors of size D is D x B,
// and a sequence of T steps is D x (T*B) with step t in columns [t*B, (t+1)*B).
#pragma once

#include <Eigen/Core>

namespace nmd {

using Index = Eigen::Index;

// float32 by default; kernels are templated on the scalar so tests can run in
// double. NMD_SCALAR_DOUBLE builds the tape and its ops in double: the autograd
// tests link such a build so every op's gradient is checked at tight tolerance.
#ifdef NMD_SCALAR_DOUBLE
using Scalar = double;
#else
using Scalar = float;
#endif

template <typename S>
using MatrixT = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor>;
template <typename S>
using VectorT = Eigen::Matrix<S, Eigen::Dynamic, 1>;
template <typename S>
using RowVectorT = Eigen::Matrix<S, 1, Eigen::Dynamic>;

using Matrix = MatrixT<Scalar>;
using Vector = VectorT<Scalar>;
using RowVector = RowVectorT<Scalar>;
using MatrixD = MatrixT<double>;

template <typename S>
using MatRef = Eigen::Ref<MatrixT<S>>;
template <typename S>
using ConstMatRef = Eigen::Ref<const MatrixT<S>>;

}  // namespace nmd
