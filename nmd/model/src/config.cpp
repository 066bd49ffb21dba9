// Range checks of NmdConfig: each failure names the field and its value.
#include "nmd/model/config.hpp"

#include <algorithm>
#include <cmath>

#include "nmd/core/checkpoint_schema.hpp"
#include "nmd/core/error.hpp"

namespace nmd {
namespace {

template <typename T>
void require(bool ok, const char* field, T value, const std::string& rule) {
  if (!ok) throw UsageError(cat("NmdConfig: ", field, " = ", value, " (", rule, ")"));
}

}  // namespace

int NmdConfig::step_epochs() const {
  return lr_step_epochs > 0 ? lr_step_epochs : std::max(1, epochs / 3);
}

void NmdConfig::validate() const {
  // Upper bounds from the checkpoint schema: a crafted file cannot size buffers.
  require(features >= 1 && features <= schema::kMaxFeatures, "features", features,
          cat("in [1, ", schema::kMaxFeatures, "]"));
  require(frames >= 1 && frames <= schema::kMaxFrames, "frames", frames,
          cat("in [1, ", schema::kMaxFrames, "]"));
  require(hidden >= 1 && hidden <= schema::kMaxHidden, "hidden", hidden,
          cat("in [1, ", schema::kMaxHidden, "]"));
  require(content_dim >= 1 && content_dim <= schema::kMaxCode, "content_dim", content_dim,
          cat("in [1, ", schema::kMaxCode, "]"));
  require(style_dim >= 1 && style_dim <= schema::kMaxCode, "style_dim", style_dim,
          cat("in [1, ", schema::kMaxCode, "]"));
  require(content_segments >= 1 && content_segments <= frames && frames % content_segments == 0,
          "content_segments", content_segments, "a divisor of frames");
  require(std::isfinite(w_kl) && w_kl >= 0, "w_kl", w_kl, "a finite weight >= 0");
  require(std::isfinite(lambda_adv) && lambda_adv >= 0, "lambda_adv", lambda_adv,
          "a finite weight >= 0");
  require(std::isfinite(tau) && tau > 0, "tau", tau, "a finite clamp > 0");
  require(std::isfinite(beta) && beta >= 0, "beta", beta, "a finite weight >= 0");
  require(triplets >= 1, "triplets", triplets, "needs at least 1");
  // Below 0.01 the logits of unit codes (up to 1 / t) leave float's exp range.
  require(content_temperature == 0 || (content_temperature >= 0.01 && content_temperature <= 10),
          "content_temperature", content_temperature,
          "0 (the cosine triplet loss) or in [0.01, 10]");
  require(!content_cross_style || content_temperature > 0, "content_cross_style",
          content_cross_style,
          "only with the supervised contrastive loss (content_temperature > 0)");
  require(std::isfinite(w_vel) && w_vel >= 0, "w_vel", w_vel, "a finite weight >= 0");
  require(std::isfinite(w_swap) && w_swap >= 0, "w_swap", w_swap, "a finite weight >= 0");
  require(std::isfinite(swap_keep) && swap_keep >= 0, "swap_keep", swap_keep,
          "a finite weight >= 0");
  require(!swap_fixed_encoders || w_swap > 0, "swap_fixed_encoders", swap_fixed_encoders,
          "only with the swapped-code term (w_swap > 0)");
  require(std::isfinite(w_style_adv) && w_style_adv >= 0, "w_style_adv", w_style_adv,
          "a finite weight >= 0");
  require(std::isfinite(w_foot) && w_foot >= 0, "w_foot", w_foot, "a finite weight >= 0");
  require(style_classes == 0 || (style_classes >= 2 && style_classes <= 4096), "style_classes",
          style_classes, "0 (no style classifier) or in [2, 4096]");
  require(style_adv_steps >= 1 && style_adv_steps <= 1000, "style_adv_steps", style_adv_steps,
          "in [1, 1000]");
  require(w_style_adv == 0 || style_classes >= 2, "w_style_adv", w_style_adv,
          "needs style_classes >= 2 (the styles the classifier tells apart)");
  require(contact_channels >= 0 && contact_channels <= features, "contact_channels",
          contact_channels, "in [0, features]");
  require(std::isfinite(w_contact) && w_contact >= 0, "w_contact", w_contact,
          "a finite weight >= 0");
  require(w_contact == 0 || contact_channels > 0, "w_contact", w_contact,
          "needs contact channels (nmd train --grounded-channels)");
  require(ema_decay >= 0 && ema_decay < 1, "ema_decay", ema_decay,
          "0 (no weight average) or in (0, 1)");
  require(std::isfinite(lr) && lr > 0, "lr", lr, "a finite rate > 0");
  require(std::isfinite(lr_neutral) && lr_neutral > 0, "lr_neutral", lr_neutral,
          "a finite rate > 0");
  require(adam_beta1 >= 0 && adam_beta1 < 1, "adam_beta1", adam_beta1, "in [0, 1)");
  require(adam_beta2 >= 0 && adam_beta2 < 1, "adam_beta2", adam_beta2, "in [0, 1)");
  require(adam_eps > 0, "adam_eps", adam_eps, "needs > 0");
  require(std::isfinite(clip_norm) && clip_norm > 0, "clip_norm", clip_norm, "a finite norm > 0");
  require(epochs >= 1, "epochs", epochs, "needs at least 1");
  require(lr_step_epochs >= 0, "lr_step_epochs", lr_step_epochs, "0 (a third of epochs) or more");
  require(lr_gamma > 0 && lr_gamma <= 1, "lr_gamma", lr_gamma, "in (0, 1]");
  require(grid_styles >= 2, "grid_styles", grid_styles, "at least 2, so partners exist");
  require(grid_contents >= 2, "grid_contents", grid_contents, "at least 2, so partners exist");
  require(batch >= 1 && batch % (grid_styles * grid_contents) == 0, "batch", batch,
          "a multiple of grid_styles * grid_contents");
  // At most 4,096 windows: an iteration then takes seconds, not minutes (a
  // stop request waits for it), and a process about 4 GB (measured on the
  // Bandai-Namco set, H = 128: 12 s and 4.2 GB RSS on one thread;
  // docs/reliability.md). 1,600,000,000 reached 18.8 GB before this bound.
  require(batch <= 4096, "batch", batch, "at most 4096 windows (a batch of T x B frames)");
}

}  // namespace nmd
