// The foot lock's rig (infer/foot_lock.hpp) of a model's rotating joints on a
// BVH skeleton, and the root translations and contacts-related pieces that
// come from a clip. Dimensions: J rotating joints, F frames.
#pragma once

#include "nmd/core/types.hpp"
#include "nmd/infer/foot_lock.hpp"
#include "nmd/io/features.hpp"
#include "nmd/io/motion.hpp"

namespace nmd {

using RigD = infer::RigT<double>;

// The rig of layout.rotating on `skeleton` (the layout's joints, hierarchy and
// channels; its own offsets), with the channels that do not rotate a rotating
// joint (constant positions, static joints' rotations, the static ancestors of
// the root) read from `row` (one frame of the skeleton's channels). The legs
// are found by name: Bandai-Namco's UpperLeg_L, LowerLeg_L, Foot_L, Toes_L
// (and _R), CMU's LeftUpLeg, LeftLeg, LeftFoot, LeftToeBase (and Right...).
// Up is Y. Position channels of joints other than the root are taken from
// `row` as constants: set 2's differ between performers (so they are not in
// the layout's constant columns) but are constant within a clip. Throws
// ValueError when no leg is found or a leg joint does not rotate.
RigD make_rig(const io::FeatureLayout& layout, const io::Skeleton& skeleton, const double* row);
// The same at rest on the layout's own skeleton (io::derive_rig(layout): the
// OFFSETs, the constant channel values): the rig a checkpoint stores.
RigD make_rig(const io::FeatureLayout& layout);

// 3 x F (frame f in column f, i.e. at 3 f: FootLock's layout): the local translation of the rig's
// root (layout.rotating[0]) per frame of `motion`, io::local_translation.
MatrixD root_translations(const io::FeatureLayout& layout, const io::Motion& motion);

}  // namespace nmd
