// The NMD-specific pieces of the coupled loss built from tape ops: the column
// gather that reads triplet partners out of the batch, and the clustering loss.
// Dimensions: C code size, B batch, K triplets per anchor.
#pragma once

#include <vector>

#include "nmd/autograd/tape.hpp"

namespace nmd {

// out[:, j] = a[:, index[j]] (C x B -> C x index.size()). The gradient of a
// column used several times is the sum of its uses. `index` is borrowed: it must
// outlive the tape's backward. Throws ValueError for an index outside [0, B).
ag::Var gather_cols(ag::Var a, const std::vector<int>& index);

// mean over anchors a and k of -cos(z_a, z_{pos[kB+a]}) + cos(z_a, z_{neg[kB+a]}).
// z: C x B; pos, neg: K*B batch indices, entry [k*B + a] the k-th partner of a
// (borrowed until backward). Returns 1 x 1.
ag::Var clustering_loss(ag::Var z, const std::vector<int>& pos, const std::vector<int>& neg);

// The supervised contrastive loss (Khosla et al. 2020, L_out) with a
// temperature: every batch member a with at least one other member of its
// label is an anchor A, its positives P(a) the other members of its label,
//   L = 1/|A| sum_{a in A} -1/|P(a)| sum_{p in P(a)}
//         log( exp(z_p . z_a / t) / sum_{j != a} exp(z_j . z_a / t) ).
// Unlike clustering_loss's K sampled partners, every other-label member of
// the batch is a negative, and a small t weighs the nearest (hardest) ones
// most. z: C x B, unit columns; labels: B. With parts > 1 the batch is that
// many equal contiguous parts, each its own batch, and the loss is the mean of
// their losses: what `parts` processes of a data-parallel run, one part each,
// average (sampler.hpp, Triplets::parts). With `groups` (B, e.g. the style
// labels), a member of the anchor's label AND group is neither a positive nor
// in the anchor's softmax: P(a) holds the same label in other groups only, so
// the code gains nothing from also carrying the group. Throws ValueError when
// no member has a positive within its part, or t <= 0. Returns 1 x 1.
ag::Var supervised_contrastive_loss(ag::Var z, const std::vector<int>& labels, double temperature,
                                    Index parts = 1, const std::vector<int>* groups = nullptr);

// MSE of the frame-to-frame differences of a decoded sequence and its target,
// mean over D x (T - 1) B entries: a pose-only MSE lets an oscillation (a
// wave's swing) shrink towards its mean pose at little cost, a velocity term
// does not. x, target: D x (T B), step t in columns [t B, (t + 1) B).
ag::Var velocity_mse(ag::Var x, ag::Var target, Index batch);

}  // namespace nmd
