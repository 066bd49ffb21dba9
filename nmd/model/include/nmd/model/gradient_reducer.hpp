// The hook of data-parallel training: TrainStep hands every phase's gradients
// to a GradientReducer after backward and before clipping and Adam, so every
// process of a run steps with the mean gradient of the global batch. A single
// process has none (TrainStep's default) and runs exactly as before.
#pragma once

#include <vector>

#include "nmd/autograd/tape.hpp"

namespace nmd {

class GradientReducer {
 public:
  virtual ~GradientReducer() = default;
  // Replaces each trainable parameter's gradient (those with requires_grad) by
  // its mean over the processes; every process calls it with the same list.
  virtual void average_gradients(const std::vector<ag::Param*>& params) = 0;
  // The mean of one value over the processes (a loss that a non-linear term
  // must see whole, such as the clamp of the adversarial term).
  virtual double average(double local) = 0;
};

}  // namespace nmd
