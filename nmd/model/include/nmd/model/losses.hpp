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

}  // namespace nmd
