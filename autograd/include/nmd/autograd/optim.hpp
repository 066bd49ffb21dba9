// Optimisers over Params: Adam with parameter groups, the StepLR schedule and
// gradient-norm clipping, each reproducing PyTorch 1.13 (torch.optim.Adam,
// torch.optim.lr_scheduler.StepLR, torch.nn.utils.clip_grad_norm_) so a run can
// be checked step by step against a PyTorch dump. Learning rates and the bias
// corrections are kept in double, as Python floats are in PyTorch.
#pragma once

#ifdef NMD_INFERENCE_ONLY
#error "autograd is not part of the inference-only build"
#endif

#include <cstdint>
#include <vector>

#include "nmd/autograd/tape.hpp"

namespace nmd::ag {

// A set of parameters sharing a learning rate and a weight decay (PyTorch's
// param_groups). The Params are borrowed and must outlive the optimiser.
struct ParamGroup {
  std::vector<Param*> params;
  double lr = 1e-3;
  double weight_decay = 0;  // L2 form: the gradient becomes grad + weight_decay * param
};

struct AdamOptions {
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;
};

// Everything Adam needs to resume exactly: the group learning rates and, per
// parameter (groups in order, params in order), its step count and moments.
struct AdamState {
  std::vector<double> lrs;          // one per group
  std::vector<std::int64_t> steps;  // one per parameter: updates applied so far
  std::vector<Matrix> m;            // first moments (exp_avg), each shaped like its param
  std::vector<Matrix> v;            // second moments (exp_avg_sq)
};

class Adam {
 public:
  // Throws ValueError for a bad hyper-parameter, a null Param or a Param in two groups.
  explicit Adam(std::vector<ParamGroup> groups, AdamOptions options = {});

  // One update of every parameter with requires_grad (frozen ones are skipped, as
  // torch skips parameters whose .grad is None). Gradients are left as they are.
  void step();
  // Sets every parameter's gradient to zero (torch's zero_grad(set_to_none=False)).
  void zero_grad();

  int num_groups() const { return static_cast<int>(groups_.size()); }
  const ParamGroup& group(int g) const { return groups_.at(static_cast<std::size_t>(g)); }
  double lr(int g) const { return group(g).lr; }
  void set_lr(int g, double lr);
  const AdamOptions& options() const { return options_; }
  // All parameters, groups in order (e.g. for clip_grad_norm).
  const std::vector<Param*>& params() const { return all_; }

  AdamState state() const;
  // Throws ShapeError if the state does not match these groups and parameters.
  void set_state(const AdamState& state);

 private:
  std::vector<ParamGroup> groups_;
  AdamOptions options_;
  std::vector<Param*> all_;  // flattened groups
  std::vector<std::int64_t> steps_;
  std::vector<Matrix> m_, v_;
};

// torch.optim.lr_scheduler.StepLR: every step_size calls of step() the learning
// rate of every group is multiplied by gamma, so after e epochs it is
// base_lr * gamma^(e // step_size). As in torch the multiplication is applied to
// the current lr (the chained form), which keeps the lrs bit-identical to torch's.
struct StepLRState {
  std::int64_t last_epoch = 0;
  std::vector<double> base_lrs;
};

class StepLR {
 public:
  // Records the optimiser's current lrs as the base lrs (torch's initial_lr).
  StepLR(Adam& optimizer, std::int64_t step_size, double gamma = 0.1);

  // Call once per epoch, after the optimiser's steps of that epoch.
  void step();
  std::int64_t last_epoch() const { return state_.last_epoch; }
  // The closed form base_lr * gamma^(last_epoch // step_size) of group g.
  double closed_form_lr(int g) const;

  const StepLRState& state() const { return state_; }
  void set_state(const StepLRState& state);

 private:
  Adam& optimizer_;
  std::int64_t step_size_;
  double gamma_;
  StepLRState state_;
};

// torch.nn.utils.clip_grad_norm_(params, max_norm): the total 2-norm of all
// gradients (of parameters with requires_grad) is returned, and every gradient is
// multiplied by min(max_norm / (total + 1e-6), 1). With error_if_nonfinite a NaN or
// infinite total throws ValueError (torch's default is false: the grads become NaN).
double clip_grad_norm(const std::vector<Param*>& params, double max_norm,
                      bool error_if_nonfinite = false);

}  // namespace nmd::ag
