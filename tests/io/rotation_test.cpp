// Tests of Euler <-> quaternion conversions and the quaternion helpers.
#include <catch2/catch.hpp>
#include <cmath>

#include "nmd/core/error.hpp"
#include "nmd/core/random.hpp"
#include "nmd/io/rotation.hpp"

using namespace nmd::io;

namespace {

// The angle between two rotations (degrees), insensitive to the sign of q.
double angle_between(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return 2.0 * std::acos(std::min(1.0, std::abs(a.dot(b)))) * 180.0 / 3.14159265358979323846;
}

Eigen::Matrix3d axis_matrix(int axis, double deg) {
  const Eigen::Vector3d unit = Eigen::Vector3d::Unit(axis);
  return Eigen::AngleAxisd(deg * 3.14159265358979323846 / 180.0, unit).toRotationMatrix();
}

}  // namespace

TEST_CASE("Euler orders parse and print", "[io][rotation]") {
  CHECK(EulerOrder::parse("ZXY").axes == std::array<int, 3>{2, 0, 1});
  CHECK(EulerOrder::parse("XYZ").name() == "XYZ");
  CHECK_THROWS_AS(EulerOrder::parse("ZZY"), nmd::ValueError);
  CHECK_THROWS_AS(EulerOrder::parse("ZX"), nmd::ValueError);
  CHECK_THROWS_AS(EulerOrder::parse("ZXW"), nmd::ValueError);
  CHECK(all_euler_orders().size() == 6);
}

TEST_CASE("euler_to_quat is R = R_a0 R_a1 R_a2 on column vectors", "[io][rotation]") {
  const Eigen::Vector3d deg(30.0, -50.0, 75.0);
  for (const EulerOrder& o : all_euler_orders()) {
    const Eigen::Matrix3d expected = axis_matrix(o.axes[0], deg[0]) *
                                     axis_matrix(o.axes[1], deg[1]) *
                                     axis_matrix(o.axes[2], deg[2]);
    INFO(o.name());
    CHECK((quat_to_matrix(euler_to_quat(deg, o)) - expected).norm() < 1e-12);
  }
  // BVH "Zrotation Xrotation Yrotation" = Rz * Rx * Ry: rotating e_y by Ry
  // first leaves it, then Rx(90) takes it to e_z, then Rz(90) leaves e_z.
  const Eigen::Vector3d v =
      euler_to_quat(Eigen::Vector3d(90.0, 90.0, 90.0), EulerOrder::parse("ZXY")) *
      Eigen::Vector3d::UnitY();
  CHECK((v - Eigen::Vector3d::UnitZ()).norm() < 1e-12);
}

TEST_CASE("Euler -> quaternion -> Euler round trips for all six orders", "[io][rotation]") {
  nmd::Rng rng(7);
  for (const EulerOrder& o : all_euler_orders()) {
    INFO(o.name());
    for (int n = 0; n < 500; ++n) {
      const Eigen::Vector3d deg(rng.uniform(-179.9, 179.9), rng.uniform(-89.9, 89.9),
                                rng.uniform(-179.9, 179.9));
      const Eigen::Quaterniond q = euler_to_quat(deg, o);
      CHECK(std::abs(q.norm() - 1.0) < 1e-12);
      const Eigen::Vector3d back = quat_to_euler(q, o);
      CHECK((back - deg).norm() < 1e-8);
    }
  }
}

TEST_CASE("Euler conversion near and at gimbal lock keeps the rotation", "[io][rotation]") {
  for (const EulerOrder& o : all_euler_orders()) {
    INFO(o.name());
    for (double b : {90.0, -90.0, 89.99999, -89.99999, 89.9, 90.00001}) {
      const Eigen::Vector3d deg(37.0, b, -21.0);
      const Eigen::Quaterniond q = euler_to_quat(deg, o);
      const Eigen::Vector3d back = quat_to_euler(q, o);
      CHECK(std::abs(back[1]) <= 90.0 + 1e-9);
      CHECK(angle_between(euler_to_quat(back, o), q) < 1e-5);
    }
  }
}

TEST_CASE("quat_to_euler_near picks the equivalent angles nearest the hint", "[io][rotation]") {
  const EulerOrder o = EulerOrder::parse("ZYX");
  const Eigen::Vector3d deg(350.0, 10.0, -200.0);  // outside the principal ranges
  const Eigen::Quaterniond q = euler_to_quat(deg, o);
  CHECK((quat_to_euler_near(q, o, deg) - deg).norm() < 1e-8);
  // The other branch (a + 180, 180 - b, c + 180) is found too.
  const Eigen::Vector3d other(deg[0] + 180.0, 180.0 - deg[1], deg[2] + 180.0);
  CHECK((quat_to_euler_near(q, o, other + Eigen::Vector3d(1.0, -2.0, 3.0)) - other).norm() < 1e-8);
  const Eigen::Vector3d principal = quat_to_euler(q, o);
  CHECK(principal[0] > -180.0);
  CHECK(principal[0] <= 180.0);
}

TEST_CASE("sign continuity flips hemispheres and starts with w >= 0", "[io][rotation]") {
  nmd::Rng rng(3);
  std::vector<Eigen::Quaterniond> seq, orig;
  Eigen::Quaterniond q = euler_to_quat(Eigen::Vector3d(170.0, 20.0, 0.0), EulerOrder::parse("XYZ"));
  for (int t = 0; t < 200; ++t) {
    q = q * euler_to_quat(Eigen::Vector3d(3.0, 2.0, 1.0), EulerOrder::parse("XYZ"));
    Eigen::Quaterniond s = q;
    if (rng.uniform(0.0, 1.0) < 0.5) s.coeffs() = -s.coeffs();
    seq.push_back(s);
    orig.push_back(s);
  }
  seq[0].coeffs() = -std::copysign(1.0, seq[0].w()) * seq[0].coeffs();  // start with w < 0
  orig[0] = seq[0];
  make_sign_continuous(seq);
  CHECK(seq[0].w() >= 0.0);
  for (std::size_t t = 0; t < seq.size(); ++t) {
    CHECK(std::abs(std::abs(seq[t].dot(orig[t])) - 1.0) < 1e-12);  // same rotation
    if (t > 0) CHECK(seq[t].dot(seq[t - 1]) >= 0.0);
  }
}

TEST_CASE("slerp and nlerp interpolate along the shorter arc", "[io][rotation]") {
  const Eigen::Quaterniond a = axis_rotation(2, 10.0);
  const Eigen::Quaterniond b = axis_rotation(2, 70.0);
  Eigen::Quaterniond nb = b;
  nb.coeffs() = -nb.coeffs();
  for (const Eigen::Quaterniond& target : {b, nb}) {
    CHECK(angle_between(slerp(a, target, 0.0), a) < 1e-9);
    CHECK(angle_between(slerp(a, target, 1.0), b) < 1e-9);
    CHECK(angle_between(slerp(a, target, 0.25), axis_rotation(2, 25.0)) < 1e-9);
    CHECK(std::abs(slerp(a, target, 0.3).norm() - 1.0) < 1e-12);
    const Eigen::Quaterniond n = nlerp(a, target, 0.5);
    CHECK(std::abs(n.norm() - 1.0) < 1e-12);
    CHECK(angle_between(n, axis_rotation(2, 40.0)) < 1e-9);  // symmetric midpoint is exact
  }
  CHECK(angle_between(slerp(a, a, 0.5), a) < 1e-9);
}

TEST_CASE("normalisation rejects zero and non-finite quaternions", "[io][rotation]") {
  const Eigen::Quaterniond q = normalized(Eigen::Quaterniond(2.0, 0.0, 0.0, 0.0));
  CHECK(q.w() == 1.0);
  CHECK_THROWS_AS(normalized(Eigen::Quaterniond(0.0, 0.0, 0.0, 0.0)), nmd::ValueError);
  CHECK_THROWS_AS(normalized(Eigen::Quaterniond(NAN, 0.0, 0.0, 0.0)), nmd::ValueError);
}
