// The two-phase NMD training iteration on one batch (docs/model.md):
//  1. neutral phase: L_neutral = MSE(G_N(z_c), M) with E_C's sample a constant;
//     clip G_N's gradients, Adam step on G_N alone (lr_neutral);
//  2. coupled phase, G_N frozen after its update:
//     L = MSE(G_M(z_c, z_s), M)  (with rec_style_partner, z_s[p(a)] for
//         window a: the style code of another window of its style,
//         style_partners in sampler.hpp; every term on the decode follows) + w_kl KL - lambda_adv
//         min(L_neutral', tau)
//         + beta (L_sty + L_cont) [+ w_vel L_vel] [+ w_swap L_swap]
//         [+ w_foot L_foot] [+ w_contact L_contact];
//     (config.hpp's levers: L_cont may be the supervised contrastive loss, the
//     KL weighed per window); L_swap, with b(a) a's partner of another style
//     (swap_partners) and y = G_M(z_c, z_s[b]) the swapped decode, mean over
//     windows a of
//       swap_keep (1 - cos(mu'_a, mu_a)) + (1 - cos(s'_a, z_s[b(a)]))
//     plus MSE(G_M(mu', z_s), M), where mu' = E_C(y).mu and s' = E_S(y) (the
//     content codes compared as one vector per window; with
//     swap_fixed_encoders, E_C and E_S in mu' and s' are constants: L_swap's
//     gradient reaches y and through it G_M and the first encoding, not the
//     weights of the encoders that judge y);
//     L_foot, the foot-speed term (foot_kinematics.hpp, foot_velocity_loss):
//     with v(p) the per-frame velocity of a foot joint's root-frame position
//     p = FK(features), the mean over the pairs of frames on which the TARGET
//     window's joint is planted of |v(FK(G_M(z_c, z_s))) - v(FK(M))|^2;
//     L_contact = the MSE of G_M(z_c, z_s) against M over the last
//     contact_channels rows alone (the foot contacts, config.hpp);
//     clip the encoders' and G_M's gradients, Adam step on them (lr).
// With w_style_adv > 0 a style phase runs between the two: the style
// classifier D (model.hpp, classify_style) reads the flattened content means
// f = flatten_segments(mu) of E_C (constants of the phase) and is trained
// alone on L_clf = CE(D(f), the windows' style labels) (clip, Adam step at
// lr_neutral, its own group; style_adv_steps such steps on the same f, the
// last one's L_clf and norm reported); the coupled phase, D frozen, then adds
//     w_style_adv L_conf,  L_conf = -mean_b 1/K sum_k log softmax(D(f))_k,
// the cross-entropy of D's prediction against the uniform distribution over
// the K styles, lowest when D cannot tell the style from the content code.
// One tape, cleared and reused by every phase of every iteration. In a
// data-parallel run a GradientReducer averages each phase's gradients over the
// processes between backward and clipping (gradient_reducer.hpp).
// Dimensions: D features, T frames, B batch, C content code.
#pragma once

#include <vector>

#include "nmd/autograd/optim.hpp"
#include "nmd/autograd/tape.hpp"
#include "nmd/model/foot_kinematics.hpp"
#include "nmd/model/gradient_reducer.hpp"
#include "nmd/model/model.hpp"
#include "nmd/model/sampler.hpp"

namespace nmd {

// Every loss term of one iteration and the gradient norms before clipping. Terms
// of a phase or loss that an ablation switches off stay 0.
struct IterationLosses {
  double neutral = 0;          // phase 1: L_neutral (before G_N's update)
  double rec = 0;              // phase 2: MSE(G_M(z_c, z_s), M)
  double kl = 0;               // KL(q(z_c | M) || N(0, I)), unweighted
  double neutral_coupled = 0;  // L_neutral' (after G_N's update)
  double adv = 0;              // -lambda_adv * min(L_neutral', tau), weighted
  double sty = 0;              // L_sty, unweighted
  double cont = 0;             // L_cont, unweighted
  double vel = 0;              // the velocity term, unweighted (0 when w_vel = 0)
  double swap = 0;             // the swapped-code term, unweighted (0 when w_swap = 0)
  double foot = 0;             // the foot-speed term, unweighted (0 when w_foot = 0)
  double style_clf = 0;        // style phase: D's cross-entropy (0 when w_style_adv = 0)
  double style_adv = 0;        // L_conf, unweighted (0 when w_style_adv = 0)
  double contact = 0;          // the contact rows' MSE, unweighted (0 when w_contact = 0)
  double total = 0;            // the coupled objective L
  double norm_neutral = 0;     // G_N's global gradient norm before clipping
  double norm_coupled = 0;     // E_C + E_S + G_M's, before clipping
  double norm_style = 0;       // D's, before clipping (0 when w_style_adv = 0)
};

class TrainStep {
 public:
  // One Adam with two parameter groups (G_N at lr_neutral, the rest at lr) and a
  // StepLR over both. The model is borrowed and must outlive the trainer.
  explicit TrainStep(Nmd& model);

  // batch: D x (T*B); eps: C x (n*B), the reparameterisation noise of both phases;
  // triplets: in-batch partners (ignored without the clustering losses), and
  // the labels the swapped-code term pairs windows by (w_swap > 0) and the
  // style adversary learns (w_style_adv > 0: labels in [0, style_classes)).
  // foot_contacts (w_foot > 0): F x (T*B), 1 where the batch's joint f
  // (FootSkeleton::outputs order) is planted (nmd/train/foot_contacts.hpp).
  // Throws ShapeError for mismatched shapes (or missing contacts or skeleton
  // with w_foot > 0), and ValueError when a phase's loss or
  // gradient norm is not finite: that phase then updates nothing (an earlier
  // phase of the same iteration has already stepped).
  IterationLosses train_iteration(const Matrix& batch, const Matrix& eps, const Triplets& triplets,
                                  const Matrix* foot_contacts = nullptr);
  // The same with eps ~ N(0, 1) drawn from rng.
  IterationLosses train_iteration(const Matrix& batch, const Triplets& triplets, Rng& rng,
                                  const Matrix* foot_contacts = nullptr);

  // The skeleton and statistics of the foot-speed term (w_foot > 0), borrowed:
  // it must outlive the trainer. Validated against the model's features.
  void set_foot_skeleton(const FootSkeleton* skeleton);

  // Data parallel: each phase's gradients go through `reducer` (borrowed; it
  // must outlive the trainer) after backward and before clipping, and the clamp
  // of the adversarial term is decided on the mean of L_neutral' over the
  // processes, so N processes on B/N clips each step as one process on B.
  // nullptr (the default): one process, nothing is exchanged.
  void set_reducer(GradientReducer* reducer) { reducer_ = reducer; }

  // Call after each epoch: StepLR (step_epochs(), lr_gamma).
  void end_epoch() { scheduler_.step(); }

  Nmd& model() { return model_; }
  ag::Adam& optimizer() { return adam_; }
  ag::StepLR& scheduler() { return scheduler_; }
  static constexpr int kNeutralGroup = 0;  // the Adam group of G_N
  static constexpr int kCoupledGroup = 1;  // the Adam group of E_C, E_S and G_M
  static constexpr int kStyleGroup = 2;    // the Adam group of D (style_classes > 0)

 private:
  void neutral_phase(const Matrix& batch, const Matrix& eps, IterationLosses& out);
  void coupled_phase(const Matrix& batch, const Matrix& eps, const Triplets& triplets,
                     const Matrix* foot_contacts, IterationLosses& out);
  void style_phase(const Matrix& batch, const Triplets& triplets, IterationLosses& out);
  ag::Var clamped_neutral(ag::Var l_neutral, double tau);
  ag::Var swap_loss(ag::Var x, ag::Var mu, ag::Var z_c, ag::Var z_s, const Triplets& triplets);

  Nmd& model_;
  std::vector<ag::Param*> neutral_, coupled_, style_;
  // What each phase freezes: every parameter outside its group.
  std::vector<ag::Param*> not_neutral_, not_coupled_, not_style_;
  std::vector<ag::Param*> encoders_;  // E_C + E_S: the swapped decode's fixed judges
  ag::Tape tape_;
  ag::Adam adam_;
  ag::StepLR scheduler_;
  Matrix eps_;                      // C x B, drawn by the rng overload
  std::vector<int> swap_;           // B swapped-code partners, borrowed by the tape until backward
  std::vector<int> style_partner_;  // B style partners (rec_style_partner), likewise
  Matrix flat_means_;               // (n C) x B, the neutral phase's means for the style phase
  GradientReducer* reducer_ = nullptr;
  const FootSkeleton* foot_ = nullptr;
};

}  // namespace nmd
