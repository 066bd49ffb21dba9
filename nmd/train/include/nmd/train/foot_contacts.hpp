// What the foot-speed term (NmdConfig::w_foot, train_step.hpp) needs from the
// data: the feet's kinematic chain with the data set's statistics, and which
// foot joints are planted on every frame of every training take, labelled
// with the one definition of a planted foot (core/foot_contacts.hpp).
// Dimensions: F = 4 foot joints (left ankle, left toe, right ankle, right toe),
// T frames, B batch.
#pragma once

#include <vector>

#include "nmd/core/types.hpp"
#include "nmd/io/rig.hpp"
#include "nmd/model/foot_kinematics.hpp"

namespace nmd::io {
class Dataset;
}

namespace nmd {

struct TrainingData;

// The chains from the rig's root to each leg's foot and toe joint (rig.legs:
// left, then right), with the rig's rest offsets and static rotations, the
// data set's mean and std, and velocity_scale = fps / (100 unit_scale): a
// velocity in metres per second of a Bandai-Namco-sized body. Throws
// ValueError for a rig without two legs or statistics of another size.
FootSkeleton foot_skeleton(const io::RigData& rig, const Vector& mean, const Vector& stddev,
                           double fps);

// F x frames per take of the data set (0 or 1; 1 where the joint is planted),
// computed once per take from its source BVH file: read, resampled to the data
// set's rate as the data set does, world positions by forward kinematics, then
// contacts::label per foot joint with the thresholds of core/foot_contacts.hpp
// scaled by the joint map's unit_scale and the floor of each joint its lowest
// height over the take. A mirrored take is its source's reflection (the same
// heights and speeds) with the legs swapped, so its rows are its source's,
// left and right exchanged. Throws IoError when a source cannot be read and
// ValueError when its frame count differs from the data set's take.
std::vector<MatrixT<float>> take_foot_contacts(const io::Dataset& dataset);

// Sets data.foot (foot_skeleton of the data set's layout at rest, io/rig.hpp)
// and data.train_contacts, which gives the F x (T B) contacts of a batch of
// training windows (column t B + b: frame t of window b), from
// take_foot_contacts. `dataset` is borrowed: it must outlive `data`.
void add_foot_contacts(TrainingData& data, const io::Dataset& dataset);

}  // namespace nmd
