// Style codes are unit vectors (S floats); a caller mixes styles by blending
// codes: normalize((1 - a) x + a y), as nmd::blend_style does on the training side.
// Or by blending outputs: two transfers of the same content clip (so the same
// timing) with the two codes, mixed joint by joint (blend_motions). A blended
// code lies between codes the decoder was trained on, where it was never
// trained (measured in docs/evaluation.md, "Strength"); a blended output does not.
#pragma once

#include <cmath>

#include "nmd/infer/status.hpp"

namespace nmd::infer {

// out = normalize((1 - a) x + a y), S entries; out may alias x or y.
inline Status blend_styles(const float* x, const float* y, float a, long long S,
                           float* out) noexcept {
  if (x == nullptr || y == nullptr || out == nullptr || S < 1)
    return Status::failure(Code::kInvalidArgument, "blend_styles: null code or empty size");
  double norm2 = 0;
  for (long long i = 0; i < S; ++i) {
    const float v = (1.0f - a) * x[i] + a * y[i];
    norm2 += static_cast<double>(v) * v;
  }
  const float n = static_cast<float>(std::sqrt(norm2));
  if (!(n > 1e-12f) || !std::isfinite(n))
    return Status::failure(Code::kNumericError,
                           "blend_styles: the blend is zero or non-finite (opposite codes?)");
  for (long long i = 0; i < S; ++i) out[i] = ((1.0f - a) * x[i] + a * y[i]) / n;
  return Status::success();
}

// out = per frame and joint, normalize((1 - a) p + a s q) with s = +-1 the sign
// that puts q in p's hemisphere (q and -q are one rotation; without it the mix
// of nearly opposite quaternions passes near zero), over `count` unit
// quaternions (w, x, y, z) stored back to back: a clip of F frames of J joints
// is count = F J. The normalised linear mix (nlerp) follows the arc from p to
// q; a = 0 gives p, a = 1 gives q (up to its sign). out may alias p or q.
inline Status blend_motions(const float* p, const float* q, float a, long long count,
                            float* out) noexcept {
  if (p == nullptr || q == nullptr || out == nullptr || count < 1)
    return Status::failure(Code::kInvalidArgument, "blend_motions: null clip or empty size");
  if (!(a >= 0.0f && a <= 1.0f))
    return Status::failure(Code::kInvalidArgument, "blend_motions: a outside [0, 1]");
  for (long long k = 0; k < count; ++k) {
    const float* pk = p + 4 * k;
    const float* qk = q + 4 * k;
    const float dot = pk[0] * qk[0] + pk[1] * qk[1] + pk[2] * qk[2] + pk[3] * qk[3];
    const float b = dot < 0.0f ? -a : a;
    float v[4];
    double norm2 = 0;
    for (int i = 0; i < 4; ++i) {
      v[i] = (1.0f - a) * pk[i] + b * qk[i];
      norm2 += static_cast<double>(v[i]) * v[i];
    }
    // Aligned unit quaternions: |v|^2 >= (1 - a)^2 + a^2 >= 1/2.
    const float n = static_cast<float>(std::sqrt(norm2));
    if (!(n > 1e-6f) || !std::isfinite(n))
      return Status::failure(Code::kNumericError,
                             "blend_motions: a zero or non-finite quaternion (not unit inputs?)");
    for (int i = 0; i < 4; ++i) out[4 * k + i] = v[i] / n;
  }
  return Status::success();
}

}  // namespace nmd::infer
