// L = sum_k sum(v_k .* w_k): the tests' reduction to a scalar through fixed
// random weights, as a node of its own (independent of autograd/src/ops.cpp).
// The weights are set once, so applying it allocates nothing after the first step.
#pragma once

#include <initializer_list>
#include <vector>

#include "nmd/autograd/tape.hpp"

namespace nmd::test {

class WeightedSum final : public ag::CustomOp {
 public:
  explicit WeightedSum(std::vector<Matrix> weights) : w_(std::move(weights)) {}

  ag::Var apply(ag::Tape& tape, std::initializer_list<ag::Var> vs) {
    const ag::Var out = tape.push_custom("test.wsum", 1, 1, vs, this);
    double sum = 0;
    std::size_t k = 0;
    for (const ag::Var& v : vs) {
      const Matrix& w = w_.at(k++);
      for (Index j = 0; j < w.cols(); ++j)
        for (Index i = 0; i < w.rows(); ++i) sum += double(v.value()(i, j)) * double(w(i, j));
    }
    tape.mutable_value(out)(0, 0) = static_cast<Scalar>(sum);
    return out;
  }
  void backward(ag::Tape& tape, const ag::Node& self) override {
    for (int k = 0; k < self.num_inputs; ++k)  // dL/dv_k = g * w_k
      if (tape.needs_grad(self.inputs[k])) tape.grad(self.inputs[k]) += self.grad(0, 0) * w_[k];
  }

 private:
  std::vector<Matrix> w_;
};

}  // namespace nmd::test
