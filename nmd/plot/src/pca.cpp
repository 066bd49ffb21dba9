// PCA by the eigen-decomposition of the D x D sample covariance, in double.
// Latent codes have D of a few dozen to a few hundred, so the covariance is
// small whatever N is; Eigen's self-adjoint solver returns ascending eigenvalues.
#include <Eigen/Eigenvalues>
#include <algorithm>

#include "nmd/core/error.hpp"
#include "nmd/plot/pca.hpp"

namespace nmd::plot {

Matrix pca(const Matrix& X, int k, Vector* explained) {
  const Index D = X.rows(), N = X.cols();
  if (k < 1 || k > D)
    throw ValueError(cat("pca: k = ", k, " outside [1, ", D, "] (X is ", shape_str(X), ")"));
  if (N < 2) throw ValueError(cat("pca: needs at least 2 samples, X is ", shape_str(X)));
  if (!X.allFinite()) throw ValueError(cat("pca: X (", shape_str(X), ") holds a NaN or infinity"));

  const MatrixD Xd = X.cast<double>();
  const MatrixD centred = Xd.colwise() - Xd.rowwise().mean();                      // D x N
  const MatrixD cov = centred * centred.transpose() / static_cast<double>(N - 1);  // D x D
  const Eigen::SelfAdjointEigenSolver<MatrixD> eig(cov);
  if (eig.info() != Eigen::Success)
    throw ValueError(cat("pca: eigen-decomposition of ", shape_str(cov), " failed"));

  MatrixD axes(D, k);  // D x k, largest variance first
  VectorT<double> variance(k);
  for (int a = 0; a < k; ++a) {
    axes.col(a) = eig.eigenvectors().col(D - 1 - a);
    variance(a) = std::max(eig.eigenvalues()(D - 1 - a), 0.0);
    // An eigenvector's sign is arbitrary; pin it so the same data plots the same way.
    Index largest = 0;
    axes.col(a).cwiseAbs().maxCoeff(&largest);
    if (axes(largest, a) < 0) axes.col(a) = -axes.col(a);
  }
  if (explained) {
    const double total = cov.trace();
    *explained = total > 0 ? (variance / total).cast<Scalar>().eval() : Vector::Zero(k);
  }
  return (axes.transpose() * centred).cast<Scalar>();  // k x N
}

}  // namespace nmd::plot
