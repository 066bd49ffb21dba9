// nmd_stream_batch_* through the C ABI (libnmd_c) against one nmd_stream per
// character: styles, delays and a reset of their own, frame by frame to float
// rounding (the batch's products are GEMMs, a stream's GEMVs; see the
// tolerance in parity_test.cpp); and the argument checks.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "nmd_c.h"

namespace {

const std::string kModel =
    std::string(NMD_FIXTURE_DIR) + "/../../docs/models/nmd-bandai2.safetensors";

// Character c's frame f: unit quaternions that wander at a speed of its own.
void frame_of(int c, int f, int joints, float* q) {
  for (int j = 0; j < joints; ++j) {
    const float a = (0.03f + 0.004f * static_cast<float>(c)) * static_cast<float>(f) +
                    0.3f * static_cast<float>(j);
    float* p = q + 4 * j;
    p[0] = std::cos(a) + 1.5f, p[1] = 0.5f * std::sin(a), p[2] = 0.4f * std::sin(0.7f * a),
    p[3] = 0.3f * std::cos(1.3f * a + static_cast<float>(c));
    const float n = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2] + p[3] * p[3]);
    for (int i = 0; i < 4; ++i) p[i] /= n;
  }
}

}  // namespace

TEST_CASE("nmd_stream_batch steps N characters as N nmd_streams do", "[capi][batch]") {
  nmd_model* m = nullptr;
  REQUIRE(nmd_model_create_from_file(kModel.c_str(), &m) == NMD_OK);
  nmd_model_info info;
  REQUIRE(nmd_model_get_info(m, &info) == NMD_OK);
  const int D = info.features, J = info.joints, S = info.style_dim, T = info.window_frames;
  const int N = 10, F = 120;
  // Style codes from each character's own motion (a clip of 40 frames).
  nmd_session* session = nullptr;
  REQUIRE(nmd_session_create(m, 0, &session) == NMD_OK);
  std::vector<float> codes(static_cast<std::size_t>(S * N)), clip(static_cast<std::size_t>(40 * D));
  for (int c = 0; c < N; ++c) {
    for (int f = 0; f < 40; ++f) frame_of(N - 1 - c, 3 * f, J, clip.data() + f * D);
    REQUIRE(nmd_encode_style(session, clip.data(), 40, codes.data() + c * S) == NMD_OK);
  }
  const int32_t delays[N] = {-1, 7, 31, 12, 20, -1, 7, 31, 12, 20};
  nmd_stream_batch* batch = nullptr;
  REQUIRE(nmd_stream_batch_create(m, N, 0, delays, &batch) == NMD_OK);
  std::vector<nmd_stream*> singles(N, nullptr);
  for (int c = 0; c < N; ++c) {
    REQUIRE(nmd_stream_create(m, 0, delays[c], &singles[static_cast<std::size_t>(c)]) == NMD_OK);
    REQUIRE(nmd_stream_batch_delay(batch, c) ==
            nmd_stream_delay(singles[static_cast<std::size_t>(c)]));
    REQUIRE(nmd_stream_set_style(singles[static_cast<std::size_t>(c)], codes.data() + c * S) ==
            NMD_OK);
    if (c + 1 < N) REQUIRE(nmd_stream_batch_set_style(batch, c, codes.data() + c * S) == NMD_OK);
  }
  std::vector<float> in(static_cast<std::size_t>(D * N)), got(in.size()), want(in.size());
  std::vector<int32_t> flags(N, -1);
  // Character N - 1 has no style yet: the push is refused.
  CHECK(nmd_stream_batch_push(batch, in.data(), got.data(), flags.data()) == NMD_ERROR_NOT_READY);
  REQUIRE(nmd_stream_batch_set_style(batch, N - 1, codes.data() + (N - 1) * S) == NMD_OK);

  float worst = 0;
  int stylised = 0;
  for (int t = 0; t < F; ++t) {
    if (t == 55) {  // a cut for character 4
      REQUIRE(nmd_stream_batch_reset(batch, 4) == NMD_OK);
      REQUIRE(nmd_stream_reset(singles[4]) == NMD_OK);
    }
    for (int c = 0; c < N; ++c) frame_of(c, t, J, in.data() + c * D);
    REQUIRE(nmd_stream_batch_push(batch, in.data(), got.data(), flags.data()) == NMD_OK);
    for (int c = 0; c < N; ++c) {
      int32_t flag = -1;
      REQUIRE(nmd_stream_push(singles[static_cast<std::size_t>(c)], in.data() + c * D,
                              want.data() + c * D, &flag) == NMD_OK);
      INFO("character " << c << ", frame " << t);
      REQUIRE(flags[static_cast<std::size_t>(c)] == flag);
      stylised += flag;
    }
    for (std::size_t i = 0; i < got.size(); ++i)
      worst = std::max(worst, std::abs(got[i] - want[i]));
  }
  INFO("worst " << worst);
  CHECK(worst < 1e-5f);
  CHECK(stylised > N * (F - 2 * T));

  // Argument checks: a bad index, null pointers, a NaN frame, a bad delay.
  CHECK(nmd_stream_batch_reset(batch, N) == NMD_ERROR_INVALID_ARGUMENT);
  CHECK(nmd_stream_batch_set_style(batch, -1, codes.data()) == NMD_ERROR_INVALID_ARGUMENT);
  CHECK(nmd_stream_batch_delay(batch, N) == -1);
  CHECK(nmd_stream_batch_push(batch, nullptr, got.data(), nullptr) == NMD_ERROR_INVALID_ARGUMENT);
  CHECK(nmd_stream_batch_push(nullptr, in.data(), got.data(), nullptr) ==
        NMD_ERROR_INVALID_ARGUMENT);
  in[static_cast<std::size_t>(3 * D + 1)] = std::numeric_limits<float>::quiet_NaN();
  CHECK(nmd_stream_batch_push(batch, in.data(), got.data(), nullptr) == NMD_ERROR_NUMERIC);
  nmd_stream_batch* bad = nullptr;
  const int32_t too_long[2] = {-1, T};
  CHECK(nmd_stream_batch_create(m, 2, 0, too_long, &bad) == NMD_ERROR_INVALID_ARGUMENT);
  CHECK(bad == nullptr);
  CHECK(std::string(nmd_last_error()).find("delay") != std::string::npos);
  CHECK(nmd_stream_batch_create(m, 0, 0, nullptr, &bad) == NMD_ERROR_INVALID_ARGUMENT);

  for (nmd_stream* s : singles) nmd_stream_destroy(s);
  nmd_stream_batch_destroy(batch);
  nmd_session_destroy(session);
  nmd_model_destroy(m);
}
