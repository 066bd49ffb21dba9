// What a trained model needs besides its weights to read and write motion: the
// feature layout (skeleton, rotating joints, constant channels), the z-score
// statistics and the label vocabularies; and how they travel in a checkpoint
// (core/checkpoint_schema.hpp). Shared by the training checkpoints
// (nmd/train) and whole-clip transfer (nmd/transfer).
// Dimensions: D features.
#pragma once

#include <string>
#include <vector>

#include "nmd/core/types.hpp"
#include "nmd/io/features.hpp"
#include "nmd/io/safetensors.hpp"

namespace nmd::io {

struct ModelData {
  FeatureLayout layout;             // skeleton, rotating joints, constant channels
  Vector mean, stddev;              // D each: the training split's z-score statistics
  std::vector<std::string> styles;  // label vocabularies of the training set
  std::vector<std::string> contents;
  std::string data_set;  // e.g. "bandai2"
  double std_floor = 0;  // the floor of stddev (metadata data.std_floor); 0: not recorded
};

// What a checkpoint's features were built with, for a run that resumes it:
// canonical conventions when it has sign references, grounded channels when
// it has them, and its std floor
// (1e-4, the old default, when it does not say).
struct FeatureOptions {
  bool canonical = false;
  bool grounded = false;  // the grounded channels (layout.root_channels, layout.contact_joints)
  double std_floor = 1e-4;
};
FeatureOptions read_feature_options(const Checkpoint& c);

// Adds the statistics, layout, skeleton and labels to a checkpoint being
// written. Throws ShapeError when the statistics or layout do not have
// `features` channels, ValueError for a label with a comma.
void write_model_data(SafetensorsWriter& w, const ModelData& data, Index features);

// Reads them back from a checkpoint of a model with `features` channels and
// checks them against each other (indices in range, statistics finite and
// std > 0). Throws IoError("checkpoint <path>: <what>").
ModelData read_model_data(const Checkpoint& c, Index features);

}  // namespace nmd::io
