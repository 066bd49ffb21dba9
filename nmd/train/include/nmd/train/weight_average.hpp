// Weight averaging: an exponential moving average of the parameters, kept
// beside the trained weights during a run and shipped instead of them (issue
// 13's lever; Polyak averaging as TensorFlow's ExponentialMovingAverage with
// num_updates does it). The average smooths out the last iterations' noise
// in the weights without changing the training.
#pragma once

#include <cstdint>
#include <vector>

#include "nmd/autograd/tape.hpp"
#include "nmd/core/types.hpp"

namespace nmd {

// The decay used at update t (1-based): min(decay, (1 + t) / (10 + t)). Early
// on the average forgets faster, so it is not dominated by the initialisation
// (at t = 1 it is 0.18, at t = 90 0.91, then decay).
double average_decay(double decay, std::int64_t t);

// One update after iteration t (1-based): average = d average + (1 - d) w for
// every parameter, d = average_decay(decay, t). An empty average starts as a
// copy of the weights. Throws ValueError when the average does not match the
// parameters' number or shapes.
void update_average(std::vector<Matrix>& average, const std::vector<ag::Param*>& params,
                    double decay, std::int64_t t);

// While alive, the parameters hold the average; the trained weights come back
// on destruction (validation of the average, export). Throws ValueError when
// the average does not match the parameters.
class AveragedWeights {
 public:
  AveragedWeights(const std::vector<ag::Param*>& params, const std::vector<Matrix>& average);
  ~AveragedWeights();
  AveragedWeights(const AveragedWeights&) = delete;
  AveragedWeights& operator=(const AveragedWeights&) = delete;

 private:
  std::vector<ag::Param*> params_;
  std::vector<Matrix> trained_;
};

}  // namespace nmd
