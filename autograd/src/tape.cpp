// The tape: node storage, leaves, and the reverse pass.
#include "nmd/autograd/tape.hpp"

#include <cmath>

// The flavour this object was built for (tape.hpp: the float/double guard).
#ifdef NMD_SCALAR_DOUBLE
extern "C" const int nmd_autograd_scalar_is_double = 1;
#else
extern "C" const int nmd_autograd_scalar_is_float = 1;
#endif

namespace nmd::ag {

const Matrix& Var::value() const {
  if (!valid()) throw ValueError("Var: use of an empty handle");
  tape->check(*this, "Var::value");  // a handle from before clear() must not read a reused node
  return tape->value(id);
}

Scalar Var::item() const {
  const Matrix& v = value();
  if (v.rows() != 1 || v.cols() != 1)
    throw ShapeError(cat("Var::item: expected a 1x1 value, got ", shape_str(v)));
  return v(0, 0);
}

const Matrix& Tape::value(int id) const {
  const Node& n = node(id);
  return n.param != nullptr ? n.param->value : n.value;
}

Matrix& Tape::grad(int id) {
  Node& n = nodes_[static_cast<std::size_t>(id)];
  return n.param != nullptr ? n.param->grad : n.grad;
}

Node& Tape::mutable_node(Var v) {
  check(v, "mutable_node");
  return nodes_[static_cast<std::size_t>(v.id)];
}

void Tape::check(Var v, const char* op) const {
  if (v.tape != this || v.id < 0 || v.id >= count_)
    throw ValueError(cat(op, ": input does not belong to this tape (or the tape was cleared)"));
}

Node& Tape::append(const char* op, Index rows, Index cols, const Var* inputs, std::size_t count) {
  for (std::size_t k = 0; k < count; ++k) check(inputs[k], op);
  if (static_cast<std::size_t>(count_) == nodes_.size()) nodes_.emplace_back();
  Node& n = nodes_[static_cast<std::size_t>(count_++)];
  n.value.resize(rows, cols);  // no allocation when the shape repeats
  n.param = nullptr;
  n.num_inputs = 0;
  n.more_inputs.clear();  // keeps its capacity
  n.backward = nullptr;
  n.custom = nullptr;
  n.extra = nullptr;
  n.attr[0] = n.attr[1] = 0;
  n.iattr[0] = n.iattr[1] = 0;
  n.op = op;
  n.needs_grad = false;
  for (std::size_t k = 0; k < count; ++k) {
    const int id = inputs[k].id;
    if (n.num_inputs < Node::kMaxInputs) {
      n.inputs[n.num_inputs] = id;
    } else {
      n.more_inputs.push_back(id);
    }
    ++n.num_inputs;
    n.needs_grad = n.needs_grad || node(id).needs_grad;
  }
  n.needs_grad = n.needs_grad && grad_enabled_;
  return n;
}

Var Tape::push(const char* op, Index rows, Index cols, std::initializer_list<Var> inputs,
               BackwardFn backward_fn) {
  // Fixed-arity ops keep their inputs in the node itself; push_many is for the others.
  if (inputs.size() > static_cast<std::size_t>(Node::kMaxInputs))
    throw ValueError(cat(op, ": too many inputs (", inputs.size(), "), use push_many"));
  Node& n = append(op, rows, cols, inputs.begin(), inputs.size());
  if (n.needs_grad) n.backward = backward_fn;
  return Var{this, count_ - 1};
}

Var Tape::push_many(const char* op, Index rows, Index cols, const std::vector<Var>& inputs,
                    BackwardFn backward_fn) {
  return push_many(op, rows, cols, inputs.data(), inputs.size(), backward_fn);
}

Var Tape::push_many(const char* op, Index rows, Index cols, const Var* inputs, std::size_t count,
                    BackwardFn backward_fn) {
  Node& n = append(op, rows, cols, inputs, count);
  if (n.needs_grad) n.backward = backward_fn;
  return Var{this, count_ - 1};
}

Var Tape::push_custom(const char* op, Index rows, Index cols, std::initializer_list<Var> inputs,
                      CustomOp* custom) {
  if (inputs.size() > static_cast<std::size_t>(Node::kMaxInputs))
    throw ValueError(cat(op, ": too many inputs (", inputs.size(), ")"));
  Node& n = append(op, rows, cols, inputs.begin(), inputs.size());
  if (n.needs_grad) n.custom = custom;
  return Var{this, count_ - 1};
}

Var Tape::constant(const Eigen::Ref<const Matrix>& value) {
  Node& n = append("constant", value.rows(), value.cols(), nullptr, 0);
  n.value = value;
  return Var{this, count_ - 1};
}

Var Tape::param(Param& p) {
  Node& n = append("param", 0, 0, nullptr, 0);
  n.param = &p;
  n.needs_grad = p.requires_grad && grad_enabled_;
  if (p.grad.rows() != p.value.rows() || p.grad.cols() != p.value.cols())
    p.grad = Matrix::Zero(p.value.rows(), p.value.cols());
  return Var{this, count_ - 1};
}

void Tape::backward(Var loss) {
  check(loss, "backward");
  const Matrix& lv = value(loss.id);
  if (lv.rows() != 1 || lv.cols() != 1)
    throw ShapeError(cat("backward: the loss must be a 1x1 scalar, got ", shape_str(lv),
                         " from op '", node(loss.id).op, "'"));
  if (!std::isfinite(lv(0, 0)))
    throw ValueError(cat("backward: the loss is ", lv(0, 0), " (op '", node(loss.id).op,
                         "'); refusing to propagate a non-finite value"));
  if (!node(loss.id).needs_grad) return;  // nothing trainable behind it

  // Zero the gradient buffers of the interior nodes (Param grads accumulate
  // across calls until zero_grad, like PyTorch's .grad).
  for (int i = 0; i <= loss.id; ++i) {
    Node& n = nodes_[static_cast<std::size_t>(i)];
    if (n.needs_grad && n.param == nullptr) n.grad.setZero(n.value.rows(), n.value.cols());
  }
  grad(loss.id)(0, 0) += Scalar(1);
  for (int i = loss.id; i >= 0; --i) {
    const Node& n = nodes_[static_cast<std::size_t>(i)];
    if (!n.needs_grad) continue;
    if (n.custom != nullptr) {
      n.custom->backward(*this, n);
    } else if (n.backward != nullptr) {
      n.backward(*this, n);
    }
  }
}

void Tape::clear() {
  count_ = 0;
}

}  // namespace nmd::ag
