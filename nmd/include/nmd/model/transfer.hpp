// Style transfer of whole clips with a trained model (spec "Inference"):
// z_c = mu(E_C(content window)), z_s = E_S(style clip) averaged over its windows
// and re-normalised, out = G_M(z_c, z_s); windows of T frames every `hop`
// frames, blended with triangular weights (quaternions hemisphere-aligned,
// summed, re-normalised); clips shorter than T padded by reflection and cropped
// back; root trajectory and frame rate from the content clip.
// Dimensions: D features, T window frames, F clip frames, S style code.
#pragma once

#include <string>

#include "nmd/autograd/tape.hpp"
#include "nmd/io/motion.hpp"
#include "nmd/model/checkpoint.hpp"

namespace nmd {

struct TransferOptions {
  Index hop = 8;          // window hop in frames (at 30 fps)
  double strength = 1.0;  // 0: the content clip's own style code, 1: the style clip's
};

class Stylizer {
 public:
  // The model and data are borrowed and must outlive the stylizer.
  Stylizer(Nmd& model, const ModelData& data);

  // Throws ValueError naming the joints that differ when `motion`'s skeleton is
  // not the model's (names, hierarchy and channels). `what` names the clip.
  void check_skeleton(const io::Motion& motion, const std::string& what) const;

  // D x F z-scored features of a clip at 30 fps (resampled when needed).
  Matrix features(const io::Motion& motion) const;
  // The unit style code (S) of a clip: the mean of its windows' codes, re-normalised.
  Vector style_code(const io::Motion& motion, Index hop = 8);
  // The content code mu of every window of a clip, (n*C) x windows (its n segment
  // codes stacked, Nmd::flatten_segments), and the
  // window starts (frames at 30 fps).
  Matrix content_codes(const io::Motion& motion, Index hop, std::vector<Index>* starts = nullptr);

  // The content clip performed in the style `style` (a unit code; blended with
  // the content clip's own code by options.strength), on the content clip's
  // skeleton, with its root trajectory, frame rate and length.
  io::Motion transfer(const io::Motion& content, const Vector& style,
                      const TransferOptions& options);
  io::Motion transfer(const io::Motion& content, const io::Motion& style_clip,
                      const TransferOptions& options);

  // The normalised D x F output features of a transfer at 30 fps, before they
  // become a motion (for tests and the inference-parity check).
  Matrix transfer_features(const Matrix& content_features, const Vector& style,
                           const TransferOptions& options);

 private:
  // Windows of T frames starting every hop frames, the last one ending at the
  // clip's end; a clip shorter than T is reflection-padded to T first.
  Matrix windows(const Matrix& features, Index hop, std::vector<Index>& starts) const;

  Nmd& model_;
  const ModelData& data_;
  ag::Tape tape_;
};

// The blend of two unit style codes: normalize((1 - a) x + a y).
Vector blend_style(const Vector& x, const Vector& y, double a);

}  // namespace nmd
