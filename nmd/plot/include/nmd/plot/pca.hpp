// Principal component analysis for the latent-space plots.
// Dimensions: D (dims of a sample), N samples, k kept axes.
#pragma once

#include "nmd/core/types.hpp"

namespace nmd::plot {

// X: D x N (one sample per column). Returns k x N: the centred samples projected
// on the top-k principal axes (sign fixed so each axis's largest-magnitude
// loading is positive, for reproducible plots); explained (optional) gets the
// share of total variance of each axis (k x 1; zeros when X has no variance).
// Computed in double from the D x D covariance. Throws nmd::ValueError if
// k < 1, k > D or N < 2.
Matrix pca(const Matrix& X, int k, Vector* explained = nullptr);

}  // namespace nmd::plot
