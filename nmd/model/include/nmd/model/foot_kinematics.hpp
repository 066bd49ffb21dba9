// Forward kinematics of decoded features on the tape, for the foot-speed loss
// (issue 12, item 4; docs/training.md, "The foot-speed term"): z-scored
// quaternion features in, the positions of the foot joints (each leg's ankle
// and toe) out, root-centred, in the frame the root's quaternion feature is
// expressed in (canonical features: the root's facing frame, the frame a
// transfer puts on the content clip's path and heading; legacy features: the
// world's axes), through the skeleton's rest offsets.
//
// A FootSkeleton is plain data (no io types), so the model library keeps no
// dependency on the motion I/O: nmd/train/foot_contacts.hpp builds it from a
// data set's layout and statistics.
// Dimensions: D features (4 per rotating joint), N = T B columns, F foot joints.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "nmd/autograd/tape.hpp"
#include "nmd/core/types.hpp"

namespace nmd {

struct FootSkeleton {
  // The joints from the root to every foot joint, each after its parent.
  struct Joint {
    int parent = -1;   // index into joints, -1 for the root (joints[0])
    int feature = -1;  // k: its quaternion is rows [4k, 4k + 4) of the features; -1: none
    // (w, x, y, z), unit: a fixed rotation before the joint's own (the static
    // joints between it and its parent, io/rig.hpp's pre); local = R(pre) R(q).
    Eigen::Vector4d pre{1, 0, 0, 0};
    Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // translation in the parent's frame
  };
  std::vector<Joint> joints;
  std::vector<int> outputs;  // F indices into joints: left ankle, left toe, right ankle, right toe
  Eigen::VectorXd mean;    // D: the data set's per-channel mean (the features' de-standardisation)
  Eigen::VectorXd stddev;  // D: its std (floored)
  // Per-frame position difference -> the loss's velocity unit: fps / (100 unit_scale),
  // metres per second on a Bandai-Namco-sized body.
  double velocity_scale = 1.0;

  Index foot_joints() const { return static_cast<Index>(outputs.size()); }
  // Throws ValueError for a parent after its child, a feature index outside
  // D / 4, an output outside joints, or mean/std of another size than D.
  void validate(Index features) const;
};

// (3 F) x N: rows [3f, 3f + 3) are the xyz of foot joint outputs[f] in column
// n's pose. Per column, every rotating joint's quaternion is
//   u = x[4k..4k+3] .* std + mean,  q = u / |u|,
// and down the chain, with L_j = R(pre_j) R(q_j) (R(pre_j) alone without a feature),
// G_j = G_parent L_j, p_j = p_parent + G_parent t_j (G_root = L_root, p_root = 0). `skeleton` is
// borrowed until backward. Throws ShapeError when x does not have the skeleton's D rows.
ag::Var foot_positions(ag::Var x, const FootSkeleton& skeleton);

// The foot-speed term: with v = velocity_scale (p[:, t + 1] - p[:, t]) the
// velocity of every foot joint between frames t and t + 1 (columns t B + b,
// T B columns), the mean over the (joint, window, t) where the TARGET's joint
// is planted on both frames t and t + 1 of
//   |v(decoded) - v(target)|^2  (summed over xyz).
// contacts: F x (T B), 1 where the target's joint is planted, else 0. With no
// planted pair in the batch the term is 0 (a constant). decoded, target: D x (T B).
// pairs > 0 replaces the divisor, the batch's own planted_pairs: a data-parallel
// process divides its sum by the mean count over the processes, so that the
// average of the processes' terms is the mean over the global batch's pairs.
ag::Var foot_velocity_loss(ag::Var decoded, ag::Var target, const Matrix& contacts, Index batch,
                           const FootSkeleton& skeleton, double pairs = 0);

// The (joint, window, t) with contacts planted on both frames t and t + 1:
// the pairs foot_velocity_loss averages over. contacts: F x (T B).
double planted_pairs(const Matrix& contacts, Index batch);

}  // namespace nmd
