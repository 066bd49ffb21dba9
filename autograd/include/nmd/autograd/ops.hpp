// The differentiable ops of the tape. Each runs its forward eagerly and records
// its backward (ops.cpp keeps each backward directly under its forward).
// Shapes: a Var is R x C, features in rows, samples in columns (core/types.hpp).
// Every op checks its shapes and throws nmd::ShapeError naming the op and both shapes.
#pragma once

#include <initializer_list>
#include <vector>

#include "nmd/autograd/tape.hpp"

namespace nmd::ag {

// ---- linear algebra ---------------------------------------------------------
Var matmul(Var a, Var b);     // (M x K) (K x N) -> M x N
Var matmul_tn(Var a, Var b);  // a^T b: (K x M) (K x N) -> M x N

// ---- element-wise with broadcasting ------------------------------------------
// b may have a's shape, be R x 1 (a column added to every column of a), or
// 1 x C (a row added to every row of a). The gradient of a broadcast operand
// is the sum over the broadcast axis.
Var add(Var a, Var b);
Var sub(Var a, Var b);
Var mul(Var a, Var b);            // Hadamard product
Var scale(Var a, Scalar s);       // s * a
Var add_scalar(Var a, Scalar s);  // a + s

Var sigmoid(Var a);
Var tanh(Var a);
Var exp(Var a);
Var log(Var a);  // throws ValueError on a non-positive entry
Var square(Var a);
// min(max(a, lo), hi); the gradient is 1 where lo <= a <= hi (bounds included)
// and 0 outside, as torch.clamp (checked with torch 1.13: clamp(x, 0, 1) at
// x = 0 and x = 1 passes the gradient). Throws ValueError unless lo <= hi.
Var clamp(Var a, Scalar lo, Scalar hi);

// ---- reductions -------------------------------------------------------------
Var sum_all(Var a);     // -> 1 x 1
Var mean_all(Var a);    // -> 1 x 1
Var sum_rows(Var a);    // sum over rows: R x C -> 1 x C
Var sum_cols(Var a);    // sum over columns: R x C -> R x 1
Var mean_rows(Var a);   // 1 x C
Var mean_cols(Var a);   // R x 1
Var dot(Var a, Var b);  // sum of a .* b over all entries -> 1 x 1

// ---- structure ----------------------------------------------------------------
Var concat_rows(const std::vector<Var>& parts);  // stack vertically (same cols)
Var concat_cols(const std::vector<Var>& parts);  // stack horizontally (same rows)
// The same from a braced list, concat_rows({a, b}), without building a std::vector
// (a training step must not allocate).
Var concat_rows(std::initializer_list<Var> parts);
Var concat_cols(std::initializer_list<Var> parts);
Var slice_rows(Var a, Index start, Index count);
Var slice_cols(Var a, Index start, Index count);

// ---- normalisation and similarity along columns --------------------------------
// Each column divided by max(||column||_2, eps), as torch.nn.functional.normalize(dim=0).
Var l2_normalize_cols(Var a, Scalar eps = 1e-12f);
// Cosine similarity of matching columns: (D x B, D x B) -> 1 x B, as
// torch.nn.functional.cosine_similarity(dim=0, eps=1e-8) (norms clamped below by eps).
// As in torch 1.13 the clamp is invisible to the gradient: below eps the backward
// uses the clamped norm in the usual formula (see ops.cpp).
Var cosine_similarity_cols(Var a, Var b, Scalar eps = 1e-8f);

// ---- losses ---------------------------------------------------------------------
Var mse(Var prediction, Var target);  // mean over all entries of (p - t)^2 -> 1 x 1
// KL(N(mu, exp(logvar)) || N(0, I)) for a batch of diagonal Gaussians (D x B each):
// -0.5 * sum over rows of (1 + logvar - mu^2 - exp(logvar)), averaged over the B columns.
Var kl_normal(Var mu, Var logvar);
// z = mu + eps .* exp(logvar / 2); eps is a constant of the same shape (drawn by the caller).
Var reparameterize(Var mu, Var logvar, Var eps);
// Log-softmax over the rows of each column (classes in rows, samples in columns).
Var log_softmax_cols(Var logits);
// Mean over the B columns of -log softmax(logits)[label_b, b]; labels in [0, rows).
Var cross_entropy(Var logits, const std::vector<int>& labels);

// ---- gradient control --------------------------------------------------------------
Var stop_gradient(Var a);                         // identity forward, no gradient back
Var gradient_reversal(Var a, Scalar lambda = 1);  // identity forward, -lambda * g back

}  // namespace nmd::ag
