// Model checkpoints: everything needed to run a trained NMD model on new BVH
// files (weights with PyTorch names, the normalisation statistics, the
// configuration, the skeleton and feature layout, the label vocabularies), and
// optionally everything needed to resume its training exactly (Adam moments
// and steps, the StepLR epoch, the generators, the position in the schedule,
// the weight average).
// One safetensors file (docs/formats.md, the schema in core/checkpoint_schema.hpp);
// written atomically.
// Dimensions: D features.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "nmd/autograd/optim.hpp"
#include "nmd/core/random.hpp"
#include "nmd/io/model_data.hpp"
#include "nmd/model/config.hpp"
#include "nmd/model/model.hpp"

namespace nmd {

// The motion data of a model (layout, statistics, labels): io/model_data.hpp.
using ModelData = io::ModelData;

// Where a training run stands, for --resume.
struct TrainState {
  std::int64_t epoch = 0;       // completed epochs
  std::int64_t step = 0;        // batches done within the current epoch
  std::int64_t iterations = 0;  // batches done in total
  ag::AdamState adam;
  ag::StepLRState scheduler;
  Rng::State sampler_rng{};    // the batch sampler's generator
  Rng::State noise_rng{};      // the generator of the reparameterisation noise
  double elapsed_seconds = 0;  // training wall time so far
  std::uint64_t seed = 0;
  std::string command_line;
  std::int64_t ranks = 1;  // processes of the run that wrote it (metadata train.ranks)
  // The weight average (NmdConfig::ema_decay > 0; weight_average.hpp), one
  // tensor per Nmd::params() in that order; empty without one.
  std::vector<Matrix> average;
};

// Writes model weights, data and config (and the training state when given),
// atomically. Metadata records `note` entries too (e.g. the training command).
void save_checkpoint(const std::string& path, Nmd& model, const ModelData& data,
                     const TrainState* state = nullptr);

// A loaded model with its data; the training state when the file has one.
struct LoadedModel {
  std::unique_ptr<Nmd> model;
  ModelData data;
  std::optional<TrainState> state;
};

// Throws IoError naming the file and what is missing or mis-shaped.
LoadedModel load_checkpoint(const std::string& path);

// The configuration as metadata strings ("config.hidden" -> "128") and back;
// unknown keys are ignored, missing ones keep their defaults.
std::vector<std::pair<std::string, std::string>> config_to_metadata(const NmdConfig& config);
NmdConfig config_from_metadata(const std::vector<std::pair<std::string, std::string>>& metadata);

}  // namespace nmd
