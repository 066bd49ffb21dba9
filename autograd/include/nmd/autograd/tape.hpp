// The reverse-mode tape: a flat, reusable array of nodes over Eigen matrices.
// Ops run eagerly (the value is computed when the op is called) and record how
// to send gradients back to their inputs. clear() forgets the nodes but keeps
// their storage, so a training step that builds the same graph every time
// allocates nothing after the first step.
//
// The rule every op follows (after DyNet): dE/dx ACCUMULATES. A backward adds
// (+=) into the gradient of each input that needs one; it never overwrites,
// because an input may feed several nodes.
#pragma once

#ifdef NMD_INFERENCE_ONLY
#error "autograd is not part of the inference-only build"
#endif

#include <initializer_list>
#include <string>
#include <vector>

#include "nmd/core/error.hpp"
#include "nmd/core/types.hpp"

// The float/double guard: a binary may hold the float build of the tape
// (nmd::autograd) or its double twin (nmd::autograd_f64, NMD_SCALAR_DOUBLE),
// never both, since the two define the same symbols with another Scalar. Every
// translation unit that includes this header references the flavour it was
// compiled for, and tape.cpp defines it, so a binary mixing the flavours pulls
// both tape objects and fails to link (multiple definition of nmd::ag::Tape's
// members) instead of running float code on double data.
#ifdef NMD_SCALAR_DOUBLE
extern "C" const int nmd_autograd_scalar_is_double;
[[gnu::used]] static const int* const nmd_autograd_flavour = &nmd_autograd_scalar_is_double;
#else
extern "C" const int nmd_autograd_scalar_is_float;
[[gnu::used]] static const int* const nmd_autograd_flavour = &nmd_autograd_scalar_is_float;
#endif

namespace nmd::ag {

class Tape;
struct Node;

// A trainable tensor that outlives tapes: it owns its value and its gradient.
// Gradients accumulate across backward() calls until zero_grad().
class Param {
 public:
  Param() = default;
  Param(std::string param_name, Index rows, Index cols)
      : name(std::move(param_name)),
        value(Matrix::Zero(rows, cols)),
        grad(Matrix::Zero(rows, cols)) {}

  void zero_grad() { grad.setZero(); }
  Index rows() const { return value.rows(); }
  Index cols() const { return value.cols(); }
  Index size() const { return value.size(); }

  std::string name;           // PyTorch-style, e.g. "content_encoder.lstm.weight_ih_l0"
  Matrix value;               // rows x cols
  Matrix grad;                // rows x cols, same shape as value
  bool requires_grad = true;  // false freezes it (no gradient flows into it)
};

// A cheap handle to a node on a tape: (tape, index). Copy freely.
struct Var {
  Tape* tape = nullptr;
  int id = -1;

  bool valid() const { return tape != nullptr && id >= 0; }
  const Matrix& value() const;
  Index rows() const { return value().rows(); }
  Index cols() const { return value().cols(); }
  // The value of a 1x1 node.
  Scalar item() const;
};

// The backward of a node: reads the node's gradient (tape.grad(self)) and adds
// into the gradients of its inputs.
using BackwardFn = void (*)(Tape& tape, const Node& self);

// Custom (fused) ops with state of their own, e.g. a whole-sequence LSTM, derive
// from this. The object is owned by the caller (usually a layer) and must stay
// alive until backward() has run.
class CustomOp {
 public:
  virtual ~CustomOp() = default;
  virtual void backward(Tape& tape, const Node& self) = 0;
};

struct Node {
  static constexpr int kMaxInputs = 4;

  Matrix value;            // the forward result (unused for Param leaves)
  Matrix grad;             // dE/d(value), sized lazily by backward()
  Param* param = nullptr;  // set for leaves bound to a Param
  int inputs[kMaxInputs] = {-1, -1, -1, -1};
  int num_inputs = 0;
  // Inputs beyond the first kMaxInputs, for ops with any number of inputs
  // (concat_rows/cols of T steps); kept across clear() like the matrices.
  std::vector<int> more_inputs;
  BackwardFn backward = nullptr;  // null for leaves and no-grad nodes
  CustomOp* custom = nullptr;     // for fused ops; backward calls custom->backward
  const void* extra = nullptr;    // borrowed data an op needs in backward (e.g. labels)
  Scalar attr[2] = {0, 0};        // small op parameters (scale, clamp bounds, ...)
  Index iattr[2] = {0, 0};        // small integer op parameters (slice start, ...)
  const char* op = "";            // the op's name, for error messages
  bool needs_grad = false;        // a gradient must flow into this node

  // The id of input k, 0 <= k < num_inputs.
  int input(int k) const {
    return k < kMaxInputs ? inputs[k] : more_inputs[static_cast<std::size_t>(k - kMaxInputs)];
  }
};

class Tape {
 public:
  Tape() = default;
  Tape(const Tape&) = delete;
  Tape& operator=(const Tape&) = delete;

  // Leaves. constant() copies the value; param() binds the Param itself (no copy):
  // its gradient accumulates straight into param.grad.
  Var constant(const Eigen::Ref<const Matrix>& value);
  Var param(Param& p);

  // Reverse pass from a 1x1 node: sets d(loss)/d(loss) = 1 and runs every
  // recorded backward in reverse order. Throws ShapeError if loss is not a
  // scalar and ValueError if it is NaN or infinite.
  void backward(Var loss);

  // Forgets all nodes but keeps their storage for the next step.
  void clear();

  // While grad is disabled ops record no backward (inference, evaluation).
  bool grad_enabled() const { return grad_enabled_; }
  void set_grad_enabled(bool on) { grad_enabled_ = on; }

  int size() const { return count_; }
  const Node& node(int id) const { return nodes_[static_cast<std::size_t>(id)]; }
  const Matrix& value(int id) const;
  // The gradient buffer of a node (param.grad for Param leaves). Valid during backward().
  Matrix& grad(int id);
  bool needs_grad(int id) const { return node(id).needs_grad; }

  // For op implementations: appends a node with the given inputs, whose value
  // has shape rows x cols (contents unspecified: the op writes it). The node
  // needs a gradient if grad is enabled and any input needs one; only then is
  // the backward recorded. Returns the new node's handle.
  Var push(const char* op, Index rows, Index cols, std::initializer_list<Var> inputs,
           BackwardFn backward_fn);
  // The same for an op with any number of inputs (concat of many parts).
  Var push_many(const char* op, Index rows, Index cols, const std::vector<Var>& inputs,
                BackwardFn backward_fn);
  Var push_many(const char* op, Index rows, Index cols, const Var* inputs, std::size_t count,
                BackwardFn backward_fn);
  // The same for a fused op with state of its own.
  Var push_custom(const char* op, Index rows, Index cols, std::initializer_list<Var> inputs,
                  CustomOp* custom);
  Matrix& mutable_value(Var v) { return mutable_node(v).value; }
  Node& mutable_node(Var v);

  // Checks that v belongs to this tape (ops call it on every input).
  void check(Var v, const char* op) const;

 private:
  Node& append(const char* op, Index rows, Index cols, const Var* inputs, std::size_t count);

  std::vector<Node> nodes_;  // nodes_[0, count_) are live; the rest keep storage
  int count_ = 0;
  bool grad_enabled_ = true;
};

// RAII: disables gradient recording on a tape for a scope.
class NoGradGuard {
 public:
  explicit NoGradGuard(Tape& tape) : tape_(tape), was_(tape.grad_enabled()) {
    tape_.set_grad_enabled(false);
  }
  ~NoGradGuard() { tape_.set_grad_enabled(was_); }
  NoGradGuard(const NoGradGuard&) = delete;
  NoGradGuard& operator=(const NoGradGuard&) = delete;

 private:
  Tape& tape_;
  bool was_;
};

}  // namespace nmd::ag
