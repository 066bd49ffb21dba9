// The two-phase NMD training iteration (trainer.hpp).
// Dimensions: D features, T frames, B batch, C content code, S style code.
#include "nmd/model/train_step.hpp"

#include <limits>

#include "nmd/autograd/ops.hpp"
#include "nmd/core/error.hpp"
#include "nmd/model/losses.hpp"

namespace nmd {
namespace {

std::vector<ag::ParamGroup> groups(Nmd& m) {
  const NmdConfig& c = m.config();
  std::vector<ag::ParamGroup> g = {ag::ParamGroup{m.neutral_params(), c.lr_neutral, 0.0},
                                   ag::ParamGroup{m.coupled_params(), c.lr, 0.0}};
  // The style adversary D learns at G_N's rate, in a third group.
  if (!m.style_params().empty()) g.push_back(ag::ParamGroup{m.style_params(), c.lr_neutral, 0.0});
  return g;
}

template <typename... Lists>
std::vector<ag::Param*> joined(const Lists&... lists) {
  std::vector<ag::Param*> all;
  (all.insert(all.end(), lists.begin(), lists.end()), ...);
  return all;
}

ag::AdamOptions adam_options(const NmdConfig& c) {
  return {c.adam_beta1, c.adam_beta2, c.adam_eps};
}

// Freezes one group and trains the other for a phase; every parameter is
// trainable again when the phase ends, however it ends (checkpoints and
// inference expect unfrozen parameters).
class PhaseGroups {
 public:
  PhaseGroups(const std::vector<ag::Param*>& train, const std::vector<ag::Param*>& freeze)
      : train_(train), freeze_(freeze) {
    for (ag::Param* p : freeze_) p->requires_grad = false;
    for (ag::Param* p : train_) {
      p->requires_grad = true;
      p->zero_grad();
    }
  }
  ~PhaseGroups() {
    for (ag::Param* p : freeze_) p->requires_grad = true;
  }
  PhaseGroups(const PhaseGroups&) = delete;
  PhaseGroups& operator=(const PhaseGroups&) = delete;

 private:
  const std::vector<ag::Param*>& train_;
  const std::vector<ag::Param*>& freeze_;
};

// With `freeze`, freezes parameters for the nodes built in its scope: the tape
// decides at a param node's creation whether gradient flows into it
// (Tape::param), so the same weights can be trainable on one path of a tape
// and fixed on another. Without, it changes nothing.
class FrozenParams {
 public:
  FrozenParams(const std::vector<ag::Param*>& params, bool freeze) : params_(params) {
    if (!freeze) return;
    for (ag::Param* p : params_) {
      was_.push_back(p->requires_grad);
      p->requires_grad = false;
    }
  }
  ~FrozenParams() {
    for (std::size_t i = 0; i < was_.size(); ++i) params_[i]->requires_grad = was_[i];
  }
  FrozenParams(const FrozenParams&) = delete;
  FrozenParams& operator=(const FrozenParams&) = delete;

 private:
  const std::vector<ag::Param*>& params_;
  std::vector<bool> was_;
};

}  // namespace

TrainStep::TrainStep(Nmd& model)
    : model_(model),
      neutral_(model.neutral_params()),
      coupled_(model.coupled_params()),
      style_(model.style_params()),
      not_neutral_(joined(coupled_, style_)),
      not_coupled_(joined(neutral_, style_)),
      not_style_(joined(neutral_, coupled_)),
      encoders_(model.encoder_params()),
      adam_(groups(model), adam_options(model.config())),
      scheduler_(adam_, model.config().step_epochs(), model.config().lr_gamma) {}

void TrainStep::neutral_phase(const Matrix& batch, const Matrix& eps, IterationLosses& out) {
  const NmdConfig& c = model_.config();
  const PhaseGroups phase(neutral_, not_neutral_);
  tape_.clear();
  const ag::Var x = tape_.constant(batch);
  ag::Var z_c;
  {
    // E_C's sample is a constant of this phase.
    const ag::NoGradGuard no_grad(tape_);
    const ContentCode code = model_.encode_content(x, eps.cols() / c.content_segments);
    z_c = ag::reparameterize(code.mu, code.logvar, tape_.constant(eps));
    // The style phase reads the same means (E_C does not move in between).
    if (c.w_style_adv > 0) flat_means_ = model_.flatten_segments(code.mu).value();
  }
  const ag::Var loss = ag::mse(model_.decode_neutral(z_c), x);
  out.neutral = loss.item();
  tape_.backward(loss);
  if (reducer_ != nullptr) reducer_->average_gradients(neutral_);
  out.norm_neutral = ag::clip_grad_norm(neutral_, c.clip_norm, /*error_if_nonfinite=*/true);
  adam_.step();  // the rest is frozen: only G_N moves
}

// The style phase (train_step.hpp): D alone, on E_C's means as constants.
void TrainStep::style_phase(const Matrix& batch, const Triplets& triplets, IterationLosses& out) {
  const NmdConfig& c = model_.config();
  const Index b = batch.cols() / c.frames, k = c.style_classes;
  const PhaseGroups phase(style_, not_style_);
  if (!c.use_neutral_decoder) {  // otherwise the neutral phase has just computed them
    tape_.clear();
    const ag::NoGradGuard no_grad(tape_);
    const ag::Var x = tape_.constant(batch);
    flat_means_ = model_.flatten_segments(model_.encode_content(x, b).mu).value();
  }
  // CE = -1/B sum_b log p(y_b | b): log_softmax . W with W(y_b, b) = -1/B.
  Matrix target = Matrix::Zero(k, b);
  for (Index j = 0; j < b; ++j)
    target(triplets.styles[static_cast<std::size_t>(j)], j) =
        static_cast<Scalar>(-1.0 / static_cast<double>(b));
  // style_adv_steps steps on the same means; the last one's loss and norm are
  // reported, and its clipped gradient stays in D's parameters.
  for (Index step = 0; step < c.style_adv_steps; ++step) {
    if (step > 0)
      for (ag::Param* p : style_) p->zero_grad();
    tape_.clear();
    const ag::Var flat = tape_.constant(flat_means_);
    const ag::Var loss =
        ag::dot(ag::log_softmax_cols(model_.classify_style(flat)), tape_.constant(target));
    out.style_clf = loss.item();
    tape_.backward(loss);
    if (reducer_ != nullptr) reducer_->average_gradients(style_);
    out.norm_style = ag::clip_grad_norm(style_, c.clip_norm, /*error_if_nonfinite=*/true);
    adam_.step();  // the rest is frozen: only D moves
  }
}

// min(L_neutral', tau). Alone, the clamp of this process's loss. Data parallel,
// the clamp of the global batch's L_neutral' (the mean over the processes): the
// gradient passes on every process when that mean is <= tau and on none
// otherwise, as it would in one process on the whole batch.
ag::Var TrainStep::clamped_neutral(ag::Var l_neutral, double tau) {
  constexpr Scalar kLowest = std::numeric_limits<Scalar>::lowest();
  if (reducer_ == nullptr) return ag::clamp(l_neutral, kLowest, static_cast<Scalar>(tau));
  if (reducer_->average(static_cast<double>(l_neutral.item())) <= tau)
    return ag::clamp(l_neutral, kLowest, std::numeric_limits<Scalar>::max());  // passes through
  return tape_.constant(Matrix::Constant(1, 1, static_cast<Scalar>(tau)));
}

// L_swap (train_step.hpp): x D x (T B), mu and z_c C x (n B), z_s S x B.
ag::Var TrainStep::swap_loss(ag::Var x, ag::Var mu, ag::Var z_c, ag::Var z_s,
                             const Triplets& triplets) {
  const Index b = z_s.cols();
  swap_ = swap_partners(triplets.styles, triplets.contents, triplets.parts);
  const ag::Var z_s_taken = gather_cols(z_s, swap_);     // S x B, z_s[b(a)]
  const ag::Var y = model_.decode_main(z_c, z_s_taken);  // D x (T B), the swapped decode
  ag::Var mu_y, s_y;
  {
    // Fixed judges: the encoders' weights on these nodes take no gradient, so
    // the term cannot be met by teaching E_S to read z_s[b] into a decode that
    // keeps a's style; the decode itself must change.
    const FrozenParams judges(encoders_, model_.config().swap_fixed_encoders);
    mu_y = model_.encode_content(y, b).mu;  // C x (n B)
    s_y = model_.encode_style(y, b);        // S x B
  }
  const ag::Var taken = ag::cosine_similarity_cols(s_y, z_s_taken);  // 1 x B
  const ag::Var cycle = ag::mse(model_.decode_main(mu_y, z_s), x);   // back to a, a's own style
  // mean_a (1 - taken_a) + cycle
  ag::Var loss = ag::add(ag::add_scalar(ag::scale(ag::mean_all(taken), -1), 1), cycle);
  const double keep = model_.config().swap_keep;
  if (keep > 0) {
    const ag::Var kept = ag::cosine_similarity_cols(model_.flatten_segments(mu_y),
                                                    model_.flatten_segments(mu));  // 1 x B
    // + keep mean_a (1 - kept_a) = keep - keep mean_a kept_a
    const Scalar k = static_cast<Scalar>(keep);
    loss = ag::add(loss, ag::add_scalar(ag::scale(ag::mean_all(kept), -k), k));
  }
  return loss;
}

void TrainStep::coupled_phase(const Matrix& batch, const Matrix& eps, const Triplets& triplets,
                              const Matrix* foot_contacts, IterationLosses& out) {
  const NmdConfig& c = model_.config();
  const Index b = eps.cols() / c.content_segments;
  const PhaseGroups phase(coupled_, not_coupled_);
  tape_.clear();
  const ag::Var x = tape_.constant(batch);
  const ContentCode code = model_.encode_content(x, b);
  const ag::Var z_c = ag::reparameterize(code.mu, code.logvar, tape_.constant(eps));
  const ag::Var z_s = model_.encode_style(x, b);
  ag::Var z_s_decoded = z_s;
  if (c.rec_style_partner) {
    // Window a decoded with the style code of p(a), of its style and another
    // content: the decoder cannot take a's own motion from the style code.
    style_partner_ = style_partners(triplets.styles, triplets.contents, triplets.parts);
    z_s_decoded = gather_cols(z_s, style_partner_);
  }
  const ag::Var decoded = model_.decode_main(z_c, z_s_decoded);
  const ag::Var rec = ag::mse(decoded, x);
  const ag::Var kl = ag::kl_normal(code.mu, code.logvar);  // mean over the n B codes
  const double kl_weight =
      c.w_kl * (c.kl_per_window ? static_cast<double>(c.content_segments) : 1.0);
  ag::Var total = ag::add(rec, ag::scale(kl, static_cast<Scalar>(kl_weight)));
  if (c.w_vel > 0) {
    const ag::Var vel = velocity_mse(decoded, x, b);
    total = ag::add(total, ag::scale(vel, static_cast<Scalar>(c.w_vel)));
    out.vel = vel.item();
  }
  if (c.w_foot > 0) {
    // Data parallel: each process's sum over the mean count of the processes,
    // so that the averaged gradients are those of the global batch's mean.
    const double pairs =
        reducer_ == nullptr ? 0.0 : reducer_->average(planted_pairs(*foot_contacts, b));
    const ag::Var foot = foot_velocity_loss(decoded, x, *foot_contacts, b, *foot_, pairs);
    total = ag::add(total, ag::scale(foot, static_cast<Scalar>(c.w_foot)));
    out.foot = foot.item();
  }
  if (c.w_contact > 0) {
    // The contact rows on their own: mean over K (T B) entries of (y - m)^2.
    const Index k = c.contact_channels, first = c.features - k;
    const ag::Var contact = ag::mse(ag::slice_rows(decoded, first, k), ag::slice_rows(x, first, k));
    total = ag::add(total, ag::scale(contact, static_cast<Scalar>(c.w_contact)));
    out.contact = contact.item();
  }
  if (c.w_swap > 0) {
    const ag::Var swap = swap_loss(x, code.mu, z_c, z_s, triplets);
    total = ag::add(total, ag::scale(swap, static_cast<Scalar>(c.w_swap)));
    out.swap = swap.item();
  }
  if (c.w_style_adv > 0) {
    // The confusion term: D is frozen, its input gradient reaches E_C through
    // the means. -1/(K B) sum_{k,b} log p_k(b): the mean over windows of the
    // cross-entropy of D's softmax against the uniform distribution.
    const ag::Var log_p =
        ag::log_softmax_cols(model_.classify_style(model_.flatten_segments(code.mu)));
    const ag::Var conf = ag::scale(ag::mean_all(log_p), -1);
    total = ag::add(total, ag::scale(conf, static_cast<Scalar>(c.w_style_adv)));
    out.style_adv = conf.item();
  }
  if (c.use_neutral_decoder) {
    // The adversarial term: G_N is frozen, its input gradient reaches E_C.
    const ag::Var l_neutral = ag::mse(model_.decode_neutral(z_c), x);
    const ag::Var adv =
        ag::scale(clamped_neutral(l_neutral, c.tau), static_cast<Scalar>(-c.lambda_adv));
    total = ag::add(total, adv);
    out.neutral_coupled = l_neutral.item();
    out.adv = adv.item();
  }
  if (c.use_clustering) {
    const ag::Var sty = clustering_loss(z_s, triplets.sty_pos, triplets.sty_neg);
    // A clip's n segment codes compared as one vector.
    const ag::Var clip_codes = ag::l2_normalize_cols(model_.flatten_segments(code.mu));
    const ag::Var cont =
        c.content_temperature > 0
            ? supervised_contrastive_loss(clip_codes, triplets.contents, c.content_temperature,
                                          triplets.parts,
                                          c.content_cross_style ? &triplets.styles : nullptr)
            : clustering_loss(clip_codes, triplets.cont_pos, triplets.cont_neg);
    total = ag::add(total, ag::scale(ag::add(sty, cont), static_cast<Scalar>(c.beta)));
    out.sty = sty.item();
    out.cont = cont.item();
  }
  out.rec = rec.item();
  out.kl = kl.item();
  out.total = total.item();
  tape_.backward(total);
  if (reducer_ != nullptr) reducer_->average_gradients(coupled_);
  out.norm_coupled = ag::clip_grad_norm(coupled_, c.clip_norm, /*error_if_nonfinite=*/true);
  adam_.step();  // G_N is frozen: only the encoders and G_M move
}

void TrainStep::set_foot_skeleton(const FootSkeleton* skeleton) {
  if (skeleton != nullptr) skeleton->validate(model_.config().features);
  foot_ = skeleton;
}

IterationLosses TrainStep::train_iteration(const Matrix& batch, const Matrix& eps,
                                           const Triplets& triplets, const Matrix* foot_contacts) {
  const NmdConfig& c = model_.config();
  const Index n = c.content_segments;
  const Index b = eps.cols() / n;
  if (eps.rows() != c.content_dim || b < 1 || eps.cols() != n * b || batch.rows() != c.features ||
      batch.cols() != c.frames * b)
    throw ShapeError(cat("TrainStep: batch ", shape_str(batch), " and eps ", shape_str(eps),
                         ", expected ", c.features, " x (", c.frames, " * B) and ", c.content_dim,
                         " x (", n, " * B)"));
  if ((c.use_clustering || c.w_swap > 0 || c.rec_style_partner) && triplets.batch != b)
    throw ShapeError(cat("TrainStep: triplets for a batch of ", triplets.batch, ", the batch has ",
                         b, " clips"));
  if ((c.w_swap > 0 || c.rec_style_partner) && (static_cast<Index>(triplets.styles.size()) != b ||
                                                static_cast<Index>(triplets.contents.size()) != b))
    throw ShapeError(
        cat("TrainStep: ",
            c.w_swap > 0 ? "the swapped-code term" : "the style partner (rec_style_partner)",
            " needs a style and a content label per clip, the triplets have ",
            triplets.styles.size(), " and ", triplets.contents.size(), " for ", b, " clips"));
  if (c.w_style_adv > 0) {
    if (static_cast<Index>(triplets.styles.size()) != b)
      throw ShapeError(
          cat("TrainStep: the style adversary needs a style label per clip, the "
              "triplets have ",
              triplets.styles.size(), " for ", b, " clips"));
    for (int s : triplets.styles)
      if (s < 0 || s >= c.style_classes)
        throw ValueError(cat("TrainStep: style label ", s, " outside the ", c.style_classes,
                             " styles of the style classifier"));
  }
  if (c.w_foot > 0) {
    if (foot_ == nullptr || foot_contacts == nullptr)
      throw ShapeError(
          "TrainStep: the foot-speed term (w_foot > 0) needs a foot skeleton "
          "(set_foot_skeleton) and the batch's foot contacts");
    if (foot_contacts->rows() != foot_->foot_joints() || foot_contacts->cols() != batch.cols())
      throw ShapeError(cat("TrainStep: foot contacts ", shape_str(*foot_contacts), ", expected ",
                           foot_->foot_joints(), " x ", batch.cols()));
  }
  IterationLosses out;
  if (c.use_neutral_decoder) neutral_phase(batch, eps, out);
  if (c.w_style_adv > 0) style_phase(batch, triplets, out);
  coupled_phase(batch, eps, triplets, foot_contacts, out);
  return out;
}

IterationLosses TrainStep::train_iteration(const Matrix& batch, const Triplets& triplets, Rng& rng,
                                           const Matrix* foot_contacts) {
  const NmdConfig& c = model_.config();
  eps_.resize(c.content_dim, c.content_segments * (batch.cols() / c.frames));
  rng.fill_normal(eps_);
  return train_iteration(batch, eps_, triplets, foot_contacts);
}

}  // namespace nmd
