// Style codes are unit vectors (S floats); a caller mixes styles by blending
// codes: normalize((1 - a) x + a y), as nmd::blend_style does on the training side.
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

}  // namespace nmd::infer
