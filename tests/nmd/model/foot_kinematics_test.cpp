// Forward kinematics of the feet on the tape and the foot-speed term
// (nmd/model/foot_kinematics.hpp), in double: values against an independent
// Eigen::Quaterniond chain, and both backwards by central differences from
// junk gradients (tests/autograd/gradcheck.hpp). The values on a real take
// against io's kinematics are in tests/nmd/train/foot_contacts_test.cpp.
#include <catch2/catch.hpp>

#include <Eigen/Geometry>
#include <cmath>

#include "autograd/gradcheck.hpp"
#include "nmd/core/error.hpp"
#include "nmd/model/foot_kinematics.hpp"

namespace {

using nmd::FootSkeleton;
using nmd::Index;
using nmd::Matrix;

Eigen::Vector4d random_unit(nmd::Rng& rng) {
  Eigen::Vector4d q;
  for (int i = 0; i < 4; ++i) q[i] = rng.normal();
  return q.normalized();
}

// Two legs of three joints under a root, in an order that is not a plain
// depth-first walk: 4 rotating joints (D = 16), two fixed (the toes), every
// joint with a fixed pre-rotation, and statistics far from 0 / 1 so that the
// de-standardisation is exercised.
FootSkeleton tiny_skeleton(nmd::Rng& rng) {
  FootSkeleton s;
  auto joint = [&](int parent, int feature, bool pre) {
    FootSkeleton::Joint j;
    j.parent = parent;
    j.feature = feature;
    if (pre) j.pre = random_unit(rng);
    for (int a = 0; a < 3; ++a) j.offset[a] = parent < 0 ? 0.0 : rng.uniform(-0.6, 0.6);
    s.joints.push_back(j);
  };
  joint(-1, 2, true);   // 0 root
  joint(0, 0, true);    // 1 upper leg L
  joint(0, 3, false);   // 2 upper leg R
  joint(1, 1, true);    // 3 foot L
  joint(3, -1, true);   // 4 toe L (fixed)
  joint(2, -1, true);   // 5 foot R (fixed)
  joint(5, -1, false);  // 6 toe R (fixed)
  s.outputs = {3, 4, 5, 6};
  s.mean.resize(16);
  s.stddev.resize(16);
  for (int k = 0; k < 4; ++k) s.mean.segment<4>(4 * k) = random_unit(rng);
  for (int i = 0; i < 16; ++i) s.stddev[i] = rng.uniform(0.2, 0.5);
  s.velocity_scale = 1.7;
  s.validate(16);
  return s;
}

// The same chain with Eigen's quaternion product, joint by joint.
Matrix reference_positions(const FootSkeleton& s, const Matrix& x) {
  Matrix out(3 * s.foot_joints(), x.cols());
  for (Index n = 0; n < x.cols(); ++n) {
    std::vector<Eigen::Quaterniond> g(s.joints.size());
    std::vector<Eigen::Vector3d> p(s.joints.size());
    for (std::size_t j = 0; j < s.joints.size(); ++j) {
      const FootSkeleton::Joint& joint = s.joints[j];
      Eigen::Quaterniond local(joint.pre[0], joint.pre[1], joint.pre[2], joint.pre[3]);
      if (joint.feature >= 0) {
        const Index r = 4 * joint.feature;
        const Eigen::Vector4d u =
            x.col(n).segment<4>(r).cwiseProduct(s.stddev.segment<4>(r)) + s.mean.segment<4>(r);
        local = local * Eigen::Quaterniond(u[0], u[1], u[2], u[3]).normalized();
      }
      if (joint.parent < 0) {
        g[j] = local;
        p[j].setZero();
      } else {
        const auto q = static_cast<std::size_t>(joint.parent);
        g[j] = g[q] * local;
        p[j] = p[q] + g[q] * joint.offset;
      }
    }
    for (std::size_t f = 0; f < s.outputs.size(); ++f)
      out.block<3, 1>(3 * static_cast<Index>(f), n) = p[static_cast<std::size_t>(s.outputs[f])];
  }
  return out;
}

}  // namespace

TEST_CASE("foot_positions matches a quaternion chain and its gradient central differences",
          "[model][foot]") {
  nmd::Rng rng(11);
  const FootSkeleton s = tiny_skeleton(rng);
  const Matrix x = nmd::test::randn(16, 5, rng);
  nmd::ag::Tape tape;
  const Matrix got = nmd::foot_positions(tape.constant(x), s).value();
  REQUIRE(got.rows() == 12);
  CHECK((got - reference_positions(s, x)).cwiseAbs().maxCoeff() < 1e-12);

  const nmd::test::GradCheckReport r = nmd::test::gradcheck(
      [&](nmd::ag::Tape&, const std::vector<nmd::ag::Var>& in) {
        return nmd::foot_positions(in[0], s);
      },
      {x});
  INFO(r.worst);
  CHECK(r.entries == 80);
  CHECK(r.max_error < 1e-6);
}

TEST_CASE("foot_velocity_loss: the mean over planted pairs, and its gradient", "[model][foot]") {
  nmd::Rng rng(12);
  const FootSkeleton s = tiny_skeleton(rng);
  const Index T = 4, B = 3;
  const Matrix dec = nmd::test::randn(16, T * B, rng), tgt = nmd::test::randn(16, T * B, rng);
  Matrix contacts(4, T * B);
  for (Index i = 0; i < contacts.size(); ++i) contacts(i) = rng.uniform(0, 1) < 0.6 ? 1 : 0;
  contacts(0, 0) = contacts(0, B) = 1;  // at least one planted pair

  // By hand: velocity_scale^2 |dv|^2 over (f, c) with both frames of the pair planted.
  const Matrix pd = reference_positions(s, dec), pt = reference_positions(s, tgt);
  double sum = 0, count = 0;
  for (Index f = 0; f < 4; ++f)
    for (Index c = 0; c + B < T * B; ++c)
      if (contacts(f, c) > 0 && contacts(f, c + B) > 0) {
        const Eigen::Vector3d e = (pd.block<3, 1>(3 * f, c + B) - pd.block<3, 1>(3 * f, c)) -
                                  (pt.block<3, 1>(3 * f, c + B) - pt.block<3, 1>(3 * f, c));
        sum += s.velocity_scale * s.velocity_scale * e.squaredNorm();
        ++count;
      }
  nmd::ag::Tape tape;
  const double got =
      nmd::foot_velocity_loss(tape.constant(dec), tape.constant(tgt), contacts, B, s).item();
  CHECK(std::abs(got - sum / count) < 1e-12 * std::max(1.0, sum / count));
  CHECK(nmd::planted_pairs(contacts, B) == count);
  // A data-parallel process divides by the processes' mean count instead.
  const double halved =
      nmd::foot_velocity_loss(tape.constant(dec), tape.constant(tgt), contacts, B, s, 2 * count)
          .item();
  CHECK(std::abs(halved - sum / (2 * count)) < 1e-12 * std::max(1.0, sum / count));

  const nmd::test::GradCheckReport r = nmd::test::gradcheck(
      [&](nmd::ag::Tape&, const std::vector<nmd::ag::Var>& in) {
        return nmd::foot_velocity_loss(in[0], in[1], contacts, B, s);
      },
      {dec, tgt});
  INFO(r.worst);
  CHECK(r.max_error < 1e-6);

  // The target's own pose has no velocity error; no planted pair gives 0.
  CHECK(nmd::foot_velocity_loss(tape.constant(tgt), tape.constant(tgt), contacts, B, s).item() ==
        0);
  CHECK(
      nmd::foot_velocity_loss(tape.constant(dec), tape.constant(tgt), Matrix::Zero(4, T * B), B, s)
          .item() == 0);
  CHECK_THROWS_AS(
      nmd::foot_velocity_loss(tape.constant(dec), tape.constant(tgt), Matrix::Zero(3, T * B), B, s),
      nmd::ShapeError);
  CHECK_THROWS_AS(nmd::foot_positions(tape.constant(Matrix::Zero(12, 2)), s), nmd::ShapeError);
}

TEST_CASE("FootSkeleton::validate names what is wrong", "[model][foot]") {
  nmd::Rng rng(13);
  FootSkeleton s = tiny_skeleton(rng);
  CHECK_THROWS_AS(s.validate(12), nmd::ValueError);  // a joint reads quaternion 3 of 3
  s.joints[3].parent = 5;                            // a parent after its child
  CHECK_THROWS_AS(s.validate(16), nmd::ValueError);
}
