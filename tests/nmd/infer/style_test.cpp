// The two ways of mixing styles (infer/style.hpp): a blended code, and a blend
// of two outputs joint by joint.
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "nmd/infer/style.hpp"

namespace {

using nmd::infer::Code;

// The unit quaternion (w, x, y, z) of a rotation by `angle` about the unit axis (ax, ay, az).
std::vector<float> axis_angle(float angle, float ax, float ay, float az) {
  const float s = std::sin(angle / 2);
  return {std::cos(angle / 2), s * ax, s * ay, s * az};
}

float angle_between(const float* p, const float* q) {  // rotation angle from p to q
  const float d = std::abs(p[0] * q[0] + p[1] * q[1] + p[2] * q[2] + p[3] * q[3]);
  return 2 * std::acos(std::min(1.0f, d));
}

}  // namespace

TEST_CASE("blend_motions: the ends, the midpoint of one axis, the hemisphere", "[infer][style]") {
  // Two joints: p rotates 0 and 0.4 rad about z, q rotates 1.2 rad about z and
  // 0.4 rad about x, with q's second quaternion stored with the other sign.
  std::vector<float> p = axis_angle(0.0f, 0, 0, 1), q = axis_angle(1.2f, 0, 0, 1);
  const std::vector<float> p2 = axis_angle(0.4f, 0, 0, 1), q2 = axis_angle(0.4f, 1, 0, 0);
  p.insert(p.end(), p2.begin(), p2.end());
  for (const float v : q2) q.push_back(-v);
  std::vector<float> out(8);
  REQUIRE(nmd::infer::blend_motions(p.data(), q.data(), 0.0f, 2, out.data()).ok());
  for (int i = 0; i < 8; ++i) CHECK(out[i] == Approx(p[i]).margin(1e-6));
  REQUIRE(nmd::infer::blend_motions(p.data(), q.data(), 1.0f, 2, out.data()).ok());
  CHECK(angle_between(out.data(), q.data()) < 1e-3f);
  CHECK(angle_between(out.data() + 4, q.data() + 4) < 1e-3f);  // q's rotation, p's sign
  CHECK(out[4] > 0);
  // About one axis the normalised mix at a = 1/2 is the half-way rotation.
  REQUIRE(nmd::infer::blend_motions(p.data(), q.data(), 0.5f, 2, out.data()).ok());
  CHECK(angle_between(out.data(), p.data()) == Approx(0.6f).margin(1e-4));
  // The sign of q does not matter: the mix of p2 and -q2 stays between them,
  // a unit quaternion within the angle of the two.
  const float spread = angle_between(p.data() + 4, q.data() + 4);
  CHECK(angle_between(out.data() + 4, p.data() + 4) < spread);
  CHECK(angle_between(out.data() + 4, q.data() + 4) < spread);
  float norm2 = 0;
  for (int i = 4; i < 8; ++i) norm2 += out[i] * out[i];
  CHECK(norm2 == Approx(1.0f).margin(1e-6));
  // In place.
  std::vector<float> in_place = p;
  REQUIRE(nmd::infer::blend_motions(in_place.data(), q.data(), 0.5f, 2, in_place.data()).ok());
  for (int i = 0; i < 8; ++i) CHECK(in_place[i] == out[i]);
}

TEST_CASE("blend_motions refuses bad arguments", "[infer][style]") {
  std::vector<float> p = axis_angle(0.3f, 0, 1, 0), out(4);
  CHECK(nmd::infer::blend_motions(nullptr, p.data(), 0.5f, 1, out.data()).code ==
        Code::kInvalidArgument);
  CHECK(nmd::infer::blend_motions(p.data(), p.data(), 0.5f, 0, out.data()).code ==
        Code::kInvalidArgument);
  CHECK(nmd::infer::blend_motions(p.data(), p.data(), 1.5f, 1, out.data()).code ==
        Code::kInvalidArgument);
  CHECK(nmd::infer::blend_motions(p.data(), p.data(), std::nanf(""), 1, out.data()).code ==
        Code::kInvalidArgument);
  const std::vector<float> zero(4, 0.0f);
  CHECK(nmd::infer::blend_motions(zero.data(), zero.data(), 0.5f, 1, out.data()).code ==
        Code::kNumericError);
}
