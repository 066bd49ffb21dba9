// The shared part of the recurrent layers: parameters, initialisation, checks,
// and the small nodes around the fused op.
#include "nmd/layers/recurrent.hpp"

#include <cmath>

#include "nmd/core/checkpoint_schema.hpp"
#include "recurrent_op.hpp"

namespace nmd::layers {

RecurrentBase::RecurrentBase(const char* kind, const std::string& prefix, Index gates,
                             Index input_size, Index hidden_size, Rng& rng)
    : kind_(kind), prefix_(prefix), input_size_(input_size), hidden_size_(hidden_size) {
  if (input_size < 1 || hidden_size < 1)
    throw ValueError(cat(kind, " '", prefix, "': sizes must be positive, got input ", input_size,
                         ", hidden ", hidden_size));
  weight_ih_l0 =
      ag::Param(schema::param(prefix, schema::kWeightIh), gates * hidden_size, input_size);
  weight_hh_l0 =
      ag::Param(schema::param(prefix, schema::kWeightHh), gates * hidden_size, hidden_size);
  bias_ih_l0 = ag::Param(schema::param(prefix, schema::kBiasIh), gates * hidden_size, 1);
  bias_hh_l0 = ag::Param(schema::param(prefix, schema::kBiasHh), gates * hidden_size, 1);
  const double bound = 1.0 / std::sqrt(static_cast<double>(hidden_size));  // PyTorch's default
  for (ag::Param* p : params()) rng.fill_uniform(p->value, -bound, bound);
}

std::vector<ag::Param*> RecurrentBase::params() {
  return {&weight_ih_l0, &weight_hh_l0, &bias_ih_l0, &bias_hh_l0};
}

void RecurrentBase::set_num_threads(int n) {
  if (n < 1) throw ValueError(cat(kind_, " '", prefix_, "': thread count must be >= 1, got ", n));
  threads_ = n;
}

kernels::SeqShape RecurrentBase::check(ag::Var x, Index batch, Index steps, bool constant,
                                       ag::Var h0, ag::Var c0) const {
  const std::string who = cat(kind_, " '", prefix_, "'");
  if (!x.valid()) throw ValueError(who + ": empty input handle");
  const Index cols = x.cols();
  if (x.rows() != input_size_)
    throw ShapeError(cat(who, ": input has ", x.rows(), " rows (", shape_str(x.rows(), cols),
                         "), expected input_size ", input_size_));
  kernels::SeqShape s;
  s.I = input_size_;
  s.H = hidden_size_;
  s.constant_input = constant;
  if (constant) {
    if (steps < 1) throw ValueError(cat(who, ": steps must be >= 1, got ", steps));
    if (cols < 1)
      throw ShapeError(cat(who, ": constant input ", shape_str(x.rows(), cols), " has no columns"));
    s.B = cols;
    s.T = steps;
  } else {
    if (batch < 1) throw ValueError(cat(who, ": batch must be >= 1, got ", batch));
    if (cols < batch || cols % batch != 0)
      throw ShapeError(
          cat(who, ": input ", shape_str(x.rows(), cols), " is not T*B columns for batch ", batch));
    s.B = batch;
    s.T = cols / batch;
  }
  for (const auto& [v, label] : {std::pair<ag::Var, const char*>{h0, "h0"}, {c0, "c0"}}) {
    if (!v.valid()) continue;
    if (v.tape != x.tape)
      throw ValueError(cat(who, ": ", label, " is on another tape than the input"));
    if (v.rows() != s.H || v.cols() != s.B)
      throw ShapeError(cat(who, ": ", label, " is ", shape_str(v.rows(), v.cols()), ", expected ",
                           shape_str(s.H, s.B)));
  }
  return s;
}

namespace detail {

void last_cols_backward(ag::Tape& tape, const ag::Node& self) {
  // h_last = y[:, (T-1)B:], so its gradient adds into those columns of dy.
  tape.grad(self.inputs[0]).rightCols(self.grad.cols()) += self.grad;
}

ag::Var push_custom_n(ag::Tape& tape, const char* op, Index rows, Index cols, const ag::Var* in,
                      int n, ag::CustomOp* custom) {
  switch (n) {
    case 2:
      return tape.push_custom(op, rows, cols, {in[0], in[1]}, custom);
    case 3:
      return tape.push_custom(op, rows, cols, {in[0], in[1], in[2]}, custom);
    case 4:
      return tape.push_custom(op, rows, cols, {in[0], in[1], in[2], in[3]}, custom);
    default:
      throw ValueError(cat(op, ": unsupported number of inputs ", n));
  }
}

}  // namespace detail
}  // namespace nmd::layers
