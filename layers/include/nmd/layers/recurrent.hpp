// What the LSTM and GRU layers share: their four PyTorch-named parameters,
// PyTorch's default initialisation, the thread count and the shape checks.
// Dimensions: I input, H hidden, G gates (4 for LSTM, 3 for GRU), B batch, T steps.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "nmd/autograd/tape.hpp"
#include "nmd/core/kernels/common.hpp"
#include "nmd/core/random.hpp"

namespace nmd::layers {

namespace detail {
template <class Cell>
class RecurrentOp;
struct LstmCell;
struct GruCell;
}  // namespace detail

// "prefix.name", or "name" with an empty prefix.
std::string param_name(const std::string& prefix, const std::string& name);

class RecurrentBase {
 public:
  // All parameters, in PyTorch's order (weight_ih_l0, weight_hh_l0, bias_ih_l0, bias_hh_l0).
  std::vector<ag::Param*> params();
  // Threads of the forward and backward (default 2); each runs the whole
  // recurrence for its share of the batch. Throws ValueError below 1.
  void set_num_threads(int n);
  int num_threads() const { return threads_; }
  Index input_size() const { return input_size_; }
  Index hidden_size() const { return hidden_size_; }

  ag::Param weight_ih_l0;  // G*H x I
  ag::Param weight_hh_l0;  // G*H x H
  ag::Param bias_ih_l0;    // G*H x 1
  ag::Param bias_hh_l0;    // G*H x 1

 protected:
  // Every parameter U(-1/sqrt(H), 1/sqrt(H)) as PyTorch, drawn in the order above.
  RecurrentBase(const char* kind, const std::string& prefix, Index gates, Index input_size,
                Index hidden_size, Rng& rng);
  // Validates x (I x (T*B), or I x B when constant) and the states (H x B);
  // throws ShapeError naming the layer and the shapes.
  kernels::SeqShape check(ag::Var x, Index batch, Index steps, bool constant, ag::Var h0,
                          ag::Var c0) const;

  std::string kind_, prefix_;
  Index input_size_, hidden_size_;
  int threads_ = 2;
};

}  // namespace nmd::layers
