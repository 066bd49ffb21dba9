// The foot lock's rig from a BVH skeleton (rig.hpp): io::derive_rig, the one
// derivation (the checkpoint's rig comes from it too), converted to infer::RigT.
#include "nmd/transfer/rig.hpp"

#include "nmd/core/error.hpp"
#include "nmd/io/kinematics.hpp"
#include "nmd/io/rig.hpp"

namespace nmd {
namespace {

// io's rig (the one derivation) as the foot lock's.
RigD to_rig(const io::RigData& d) {
  RigD rig;
  rig.parents = d.parents;
  rig.offsets = d.offsets;
  rig.pre = d.pre;
  rig.above_rotation = d.above_rotation;
  rig.above_translation = d.above_translation;
  rig.up = d.up;
  rig.unit_scale = d.unit_scale;
  for (const auto& l : d.legs) rig.legs.push_back({l[0], l[1], l[2], l[3]});
  const Status s = rig.check();
  if (!s) throw ValueError(cat("make_rig: ", s.message));
  return rig;
}

}  // namespace

RigD make_rig(const io::FeatureLayout& layout, const io::Skeleton& skeleton, const double* row) {
  return to_rig(io::derive_rig(layout, skeleton, row));
}

RigD make_rig(const io::FeatureLayout& layout) {
  return to_rig(io::derive_rig(layout));
}

MatrixD root_translations(const io::FeatureLayout& layout, const io::Motion& motion) {
  if (layout.rotating.empty()) throw ValueError("root_translations: no rotating joints");
  const io::Joint& root = motion.skeleton.joint(layout.rotating[0]);
  MatrixD out(3, motion.num_frames());
  for (Index f = 0; f < motion.num_frames(); ++f) {
    const Eigen::Vector3d t = io::local_translation(root, motion.frame(f));
    for (int a = 0; a < 3; ++a)
      out(a, f) = t[a];  // (a column assignment trips gcc 12's -Warray-bounds)
  }
  return out;
}

}  // namespace nmd
