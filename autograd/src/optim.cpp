// Adam, StepLR and gradient clipping, following PyTorch 1.13's single-tensor
// Adam (torch/optim/adam.py, _single_tensor_adam) line by line.
#include "nmd/autograd/optim.hpp"

#include <cmath>
#include <set>

namespace nmd::ag {
namespace {

// Throws ValueError(cat(parts...)) unless ok; the message is only built on failure
// (set_lr runs every epoch and clip_grad_norm every step: they must not allocate).
template <typename... Parts>
void require(bool ok, const Parts&... parts) {
  if (!ok) throw ValueError(cat(parts...));
}

}  // namespace

Adam::Adam(std::vector<ParamGroup> groups, AdamOptions options)
    : groups_(std::move(groups)), options_(options) {
  require(options_.eps >= 0, "Adam: invalid eps ", options_.eps, " (must be >= 0)");
  require(options_.beta1 >= 0 && options_.beta1 < 1, "Adam: invalid beta1 ", options_.beta1,
          " (must be in [0, 1))");
  require(options_.beta2 >= 0 && options_.beta2 < 1, "Adam: invalid beta2 ", options_.beta2,
          " (must be in [0, 1))");
  std::set<const Param*> seen;
  for (std::size_t g = 0; g < groups_.size(); ++g) {
    const ParamGroup& group = groups_[g];
    require(group.lr >= 0, "Adam: group ", g, " has an invalid learning rate ", group.lr);
    require(group.weight_decay >= 0, "Adam: group ", g, " has an invalid weight_decay ",
            group.weight_decay);
    for (Param* p : group.params) {
      require(p != nullptr, "Adam: group ", g, " holds a null Param");
      require(seen.insert(p).second, "Adam: parameter '", p->name,
              "' appears in more than one group (or twice)");
      all_.push_back(p);
      m_.push_back(Matrix::Zero(p->rows(), p->cols()));
      v_.push_back(Matrix::Zero(p->rows(), p->cols()));
    }
  }
  steps_.assign(all_.size(), 0);
}

void Adam::set_lr(int g, double lr) {
  require(lr >= 0, "Adam::set_lr: invalid learning rate ", lr);
  groups_.at(static_cast<std::size_t>(g)).lr = lr;
}

void Adam::step() {
  const double beta1 = options_.beta1, beta2 = options_.beta2;
  const Scalar b1 = static_cast<Scalar>(beta1), b2 = static_cast<Scalar>(beta2);
  const Scalar eps = static_cast<Scalar>(options_.eps);
  std::size_t k = 0;
  for (const ParamGroup& group : groups_) {
    const Scalar wd = static_cast<Scalar>(group.weight_decay);
    for (Param* p : group.params) {
      const std::size_t i = k++;
      if (!p->requires_grad) continue;  // torch skips params without a .grad
      if (p->grad.rows() != p->rows() || p->grad.cols() != p->cols())
        throw ShapeError(cat("Adam: the gradient of '", p->name, "' is ", shape_str(p->grad),
                             " but the parameter is ", shape_str(p->value)));
      const std::int64_t step = ++steps_[i];
      // The bias corrections in double, as torch computes them from Python floats.
      const double bias_correction1 = 1 - std::pow(beta1, static_cast<double>(step));
      const double bias_correction2 = 1 - std::pow(beta2, static_cast<double>(step));
      const Scalar step_size = static_cast<Scalar>(group.lr / bias_correction1);
      const Scalar bc2_sqrt = static_cast<Scalar>(std::sqrt(bias_correction2));
      auto w = p->value.array();
      auto m = m_[i].array();
      auto v = v_[i].array();
      if (wd != 0) {
        const auto g = p->grad.array() + wd * w;  // L2 weight decay: g = grad + wd * param
        m = m * b1 + (1 - b1) * g;                // m = beta1 m + (1 - beta1) g
        v = v * b2 + (1 - b2) * g.square();       // v = beta2 v + (1 - beta2) g^2
      } else {
        const auto g = p->grad.array();
        m = m * b1 + (1 - b1) * g;
        v = v * b2 + (1 - b2) * g.square();
      }
      // w -= lr / bc1 * m / (sqrt(v) / sqrt(bc2) + eps)
      w -= step_size * (m / (v.sqrt() / bc2_sqrt + eps));
    }
  }
}

void Adam::zero_grad() {
  for (Param* p : all_) p->zero_grad();
}

AdamState Adam::state() const {
  AdamState s;
  for (const ParamGroup& g : groups_) s.lrs.push_back(g.lr);
  s.steps = steps_;
  s.m = m_;
  s.v = v_;
  return s;
}

void Adam::set_state(const AdamState& s) {
  if (s.lrs.size() != groups_.size())
    throw ShapeError(
        cat("Adam::set_state: ", s.lrs.size(), " group lrs for ", groups_.size(), " groups"));
  if (s.steps.size() != all_.size() || s.m.size() != all_.size() || s.v.size() != all_.size())
    throw ShapeError(cat("Adam::set_state: state for ", s.steps.size(), "/", s.m.size(), "/",
                         s.v.size(), " parameters (steps/m/v), the optimiser has ", all_.size()));
  for (std::size_t i = 0; i < all_.size(); ++i) {
    const Param& p = *all_[i];
    if (s.m[i].rows() != p.rows() || s.m[i].cols() != p.cols() || s.v[i].rows() != p.rows() ||
        s.v[i].cols() != p.cols())
      throw ShapeError(cat("Adam::set_state: moments of '", p.name, "' are ", shape_str(s.m[i]),
                           " and ", shape_str(s.v[i]), ", the parameter is ", shape_str(p.value)));
    if (s.steps[i] < 0)
      throw ValueError(
          cat("Adam::set_state: negative step count ", s.steps[i], " for '", p.name, "'"));
  }
  for (std::size_t g = 0; g < groups_.size(); ++g) set_lr(static_cast<int>(g), s.lrs[g]);
  steps_ = s.steps;
  m_ = s.m;
  v_ = s.v;
}

StepLR::StepLR(Adam& optimizer, std::int64_t step_size, double gamma)
    : optimizer_(optimizer), step_size_(step_size), gamma_(gamma) {
  require(step_size >= 1, "StepLR: step_size must be >= 1, got ", step_size);
  require(gamma >= 0, "StepLR: gamma must be >= 0, got ", gamma);
  for (int g = 0; g < optimizer_.num_groups(); ++g) state_.base_lrs.push_back(optimizer_.lr(g));
}

void StepLR::step() {
  // torch's get_lr(): lr *= gamma when last_epoch is a positive multiple of step_size.
  ++state_.last_epoch;
  if (state_.last_epoch % step_size_ != 0) return;
  for (int g = 0; g < optimizer_.num_groups(); ++g) optimizer_.set_lr(g, optimizer_.lr(g) * gamma_);
}

double StepLR::closed_form_lr(int g) const {
  return state_.base_lrs.at(static_cast<std::size_t>(g)) *
         std::pow(gamma_, static_cast<double>(state_.last_epoch / step_size_));
}

void StepLR::set_state(const StepLRState& s) {
  if (s.base_lrs.size() != static_cast<std::size_t>(optimizer_.num_groups()))
    throw ShapeError(cat("StepLR::set_state: ", s.base_lrs.size(), " base lrs for ",
                         optimizer_.num_groups(), " groups"));
  require(s.last_epoch >= 0, "StepLR::set_state: negative last_epoch ", s.last_epoch);
  state_ = s;
}

double clip_grad_norm(const std::vector<Param*>& params, double max_norm, bool error_if_nonfinite) {
  require(max_norm >= 0, "clip_grad_norm: max_norm must be >= 0, got ", max_norm);
  double sum_sq = 0;
  for (const Param* p : params) {
    require(p != nullptr, "clip_grad_norm: null Param");
    if (!p->requires_grad) continue;
    const double n = static_cast<double>(p->grad.norm());  // torch: the norm of each grad,
    sum_sq += n * n;                                       // then the norm of those norms
  }
  const double total = std::sqrt(sum_sq);
  if (error_if_nonfinite && !std::isfinite(total))
    throw ValueError(cat("clip_grad_norm: the total gradient norm is ", total));
  // torch multiplies even when the clamped coefficient is 1 (a no-op in value).
  const Scalar coef = static_cast<Scalar>(std::min(max_norm / (total + 1e-6), 1.0));
  for (Param* p : params)
    if (p->requires_grad) p->grad *= coef;
  return total;
}

}  // namespace nmd::ag
