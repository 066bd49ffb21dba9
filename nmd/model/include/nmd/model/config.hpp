// Every size and choice of the NMD model, its iteration and its batches, with the
// spec's defaults (docs/model.md says why each is what it is). A plain struct: the
// command line fills it, the checkpoint stores it, validate() checks it.
// Dimensions: D features (4 J), T frames, H hidden, C content code, S style code,
// B batch, K triplets per anchor, n content segments per window.
#pragma once

#include <cstdint>

#include "nmd/core/types.hpp"

namespace nmd {

struct NmdConfig {
  // ---- sizes --------------------------------------------------------------------
  Index features = 84;      // D = 4 J, from the data (set 2: J = 21)
  Index frames = 32;        // T, frames per window
  Index hidden = 128;       // H of the two LSTM encoders and the two GRU decoders
  Index content_dim = 128;  // C, the variational content code
  Index style_dim = 128;    // S, the unit style code
  // n content codes per window (a divisor of T): code k is read from E_C's hidden
  // state at the last frame of segment k = frames [k T/n, (k+1) T/n) and feeds the
  // decoders on that segment's steps. 1 is the paper's single code per clip; more
  // lets the content code carry the action's timing (docs/model.md).
  Index content_segments = 1;

  // ---- losses of the coupled phase ------------------------------------------------
  double w_kl = 1e-3;       // weight of KL(q(z_c | M) || N(0, I))
  double lambda_adv = 1.0;  // weight of the adversarial -min(L_neutral, tau)
  double tau = 1.0;         // clamp of L_neutral in the adversarial term
  double beta = 1.0;        // weight of L_sty + L_cont
  Index triplets = 4;       // K partner pairs per anchor and clustering loss

  // ---- training levers (issue 13; each off by default, docs/training.md) -----------
  // L_cont as the supervised contrastive loss at this temperature, every
  // other-content window of the batch a negative (losses.hpp); 0: the
  // paper's cosine triplet loss on K sampled partners.
  double content_temperature = 0;
  // With the supervised contrastive L_cont: a window's positives are the
  // same-content windows of OTHER styles only, and the windows of its own cell
  // (same content, same style) are left out of its softmax. Taking every
  // same-content window as a positive rewards a code that also carries the
  // style (its own cell's windows are the nearest positives); this does not.
  bool content_cross_style = false;
  // Weight of the velocity term MSE(diff_t G_M(z_c, z_s), diff_t M) in the
  // coupled objective (losses.hpp, velocity_mse); 0: pose-only reconstruction.
  double w_vel = 0;
  // The KL per window (the sum over its n segment codes) rather than per
  // code: w_kl then weighs a window's whole bottleneck, not 1/n of it.
  bool kl_per_window = false;
  // Weight of the swapped-code term (train_step.hpp): G_M decodes each
  // window's content code with the style code of a window of another style
  // (swap_partners, sampler.hpp), and the re-encoded result must keep the
  // content, take the style, and decode back to the window with its own style
  // code. 0: G_M sees matched codes only.
  double w_swap = 0;
  // Weight, inside the swapped-code term, of its first part: the re-encoded
  // result keeping the window's own content code (1 - cos(mu', mu)). That
  // code carries the window's style too, so keeping it pulls the result back
  // to the old style; 0 leaves the content to the cycle back to the window.
  double swap_keep = 1;
  // In the swapped-code term, the encoders that re-encode the swapped decode
  // are fixed judges: their weights take no gradient from the term (the decode
  // and the first encoding still do). Otherwise E_S can meet "take the style"
  // by learning to read z_s[b] into a decode that kept the old style.
  bool swap_fixed_encoders = false;
  // The reconstruction (and every term on the decode) decodes window a with
  // the style code of p(a), a window of the same style and another content
  // (style_partners, sampler.hpp), not with a's own: a's style code is made
  // from a's motion and can carry it, which a transfer's style code (from
  // another clip) cannot.
  bool rec_style_partner = false;
  // Weight of the style adversary's confusion term (train_step.hpp): a linear
  // style classifier D reads each window's flattened content means, is
  // trained in its own phase to name the window's style, and the coupled
  // phase adds w_style_adv times the cross-entropy of D's softmax against the
  // uniform distribution over the styles, so that E_C drops what tells the
  // style apart (and only that). 0: no classifier.
  double w_style_adv = 0;
  // Adam steps of D per iteration in its phase, each on the same batch's
  // content means. One step (at lr_neutral) left D at chance all along: E_C
  // hides the style from the D of the moment faster than D learns to read it.
  Index style_adv_steps = 1;
  // Weight of the foot-speed term (train_step.hpp, foot_kinematics.hpp): on the
  // frames where the target window's foot joint is planted, the squared error of
  // the decoded foot's root-frame velocity against the target's, through
  // forward kinematics on the tape. Needs the data set's contact labels and
  // skeleton (nmd/train/foot_contacts.hpp). 0: no kinematics in training.
  double w_foot = 0;
  // Every batch's contents come in confusable pairs: each content the sampler
  // draws brings its nearest other content (BatchSampler::set_content_partners;
  // nearest by the distance between the contents' mean training windows), so
  // the contents the codes confuse (a wave and a raise of the same hand, a walk
  // and a turn) meet as negatives in every batch, not in about one batch of
  // eight. false: the grid's contents are drawn independently.
  bool confusable_contents = false;
  // K, the style labels D tells apart (the data set's style vocabulary, set by
  // the training run when w_style_adv > 0); 0: the model has no classifier.
  Index style_classes = 0;
  // The contact channels (docs/grounding.md): the last contact_channels of
  // the D features are 0/1 foot contacts, set by the training run from the
  // data set's layout (0: none). With w_contact > 0 the coupled objective adds
  // w_contact MSE(G_M(z_c, z_s), M) over those rows alone (they are in the
  // reconstruction MSE over all D rows too, like every channel); 0: nothing.
  Index contact_channels = 0;
  double w_contact = 0;
  // Decay of the exponential moving average of the weights (weight averaging,
  // nmd/train/weight_average.hpp): after every iteration the run keeps
  // avg = d avg + (1 - d) w beside the trained weights, in the checkpoint's
  // training state, and `nmd export` ships the average. It does not change
  // the training itself. 0: no average.
  double ema_decay = 0;

  // ---- optimisation ------------------------------------------------------------------
  double lr = 1e-3;          // Adam, encoders + main decoder
  double lr_neutral = 5e-3;  // Adam, neutral decoder
  double adam_beta1 = 0.9;
  double adam_beta2 = 0.999;
  double adam_eps = 1e-8;
  double clip_norm = 1.0;  // global gradient-norm clip, per phase and group
  int epochs = 1000;       // the paper's schedule
  int lr_step_epochs = 0;  // StepLR period; 0 = max(1, epochs / 3)
  double lr_gamma = 0.5;   // StepLR factor

  // ---- batches -------------------------------------------------------------------
  Index batch = 64;         // B windows per batch
  Index grid_styles = 4;    // S_b styles per batch
  Index grid_contents = 4;  // C_b contents per batch; B / (S_b C_b) windows per cell

  // ---- ablations (the paper's section 4.4) -----------------------------------------
  bool use_neutral_decoder = true;  // false: no phase 1, no -L_neutral term
  bool use_clustering = true;       // false: no L_sty, no L_cont

  // The StepLR period in epochs (lr_step_epochs, or a third of the schedule).
  int step_epochs() const;
  // Frames per content segment, T / n.
  Index segment_frames() const { return frames / content_segments; }
  // Throws nmd::UsageError naming the first field out of range.
  void validate() const;
};

}  // namespace nmd
