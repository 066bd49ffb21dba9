// nn.Linear as one fused autograd node y = W x + b over any number of columns
// (a batch, or every step of a sequence). Dimensions: I input, O output, N columns.
#pragma once

#include <string>
#include <vector>

#include "nmd/autograd/tape.hpp"
#include "nmd/core/random.hpp"

namespace nmd::layers {

class Linear {
 public:
  // weight O x I and bias O x 1, both U(-1/sqrt(I), 1/sqrt(I)) (PyTorch's default),
  // named "<prefix>.weight" and "<prefix>.bias".
  Linear(const std::string& prefix, Index in_features, Index out_features, Rng& rng);

  // x: I x N -> O x N. The node keeps no state of its own, so a Linear may be
  // applied any number of times per tape.
  ag::Var forward(ag::Var x);
  std::vector<ag::Param*> params() { return {&weight, &bias}; }
  // Threads for wide inputs (default 2): columns of y and dx, rows of dW split.
  void set_num_threads(int n);
  int num_threads() const { return threads_; }
  Index in_features() const { return weight.cols(); }
  Index out_features() const { return weight.rows(); }

  ag::Param weight;  // O x I
  ag::Param bias;    // O x 1

 private:
  int threads_ = 2;
};

}  // namespace nmd::layers
