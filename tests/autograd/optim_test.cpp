// Adam, StepLR and clip_grad_norm against a PyTorch run (tests/reference/gen_optim.py),
// their state round trip, and their argument checks.
#include <catch2/catch.hpp>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

#include "common/fixture.hpp"
#include "nmd/autograd/ops.hpp"
#include "nmd/autograd/optim.hpp"

using Catch::Matchers::Contains;
using nmd::Matrix;
using nmd::ag::Adam;
using nmd::ag::Param;
using nmd::ag::ParamGroup;
using nmd::ag::StepLR;
using nmd::ag::Tape;
using nmd::ag::Var;

namespace {

const char* const kNames[4] = {"W1", "b1", "W2", "b2"};

// The fixture's problem: P = W2 tanh(W1 X + b1) + b2, loss = mse(P, Y), two groups.
struct Problem {
  nmd::test::Fixture fx{nmd::test::fixture_path("optim/adam_steplr.txt")};
  std::array<Param, 4> params;
  Matrix x = fx.get("X"), y = fx.get("Y");
  Matrix hyper = fx.get("hyper");  // lr0 lr1 wd0 wd1 beta1 beta2 eps step_size gamma max_norm steps
  Tape tape;

  Problem() {
    for (int k = 0; k < 4; ++k) {
      const Matrix& init = fx.get(std::string("init_") + kNames[k]);
      params[static_cast<std::size_t>(k)] = Param(kNames[k], init.rows(), init.cols());
      params[static_cast<std::size_t>(k)].value = init;
    }
  }
  double h(int i) const { return hyper(i, 0); }
  std::vector<Param*> all() { return {&params[0], &params[1], &params[2], &params[3]}; }
  Adam make_adam() {
    return Adam({ParamGroup{{&params[0], &params[1]}, h(0), h(2)},
                 ParamGroup{{&params[2], &params[3]}, h(1), h(3)}},
                nmd::ag::AdamOptions{h(4), h(5), h(6)});
  }
  // One training step as gen_optim.py does it; returns (loss, total gradient norm).
  std::pair<double, double> step(Adam& adam, StepLR& sched) {
    adam.zero_grad();
    tape.clear();
    const Var hidden = nmd::ag::tanh(nmd::ag::add(
        nmd::ag::matmul(tape.param(params[0]), tape.constant(x)), tape.param(params[1])));
    const Var pred =
        nmd::ag::add(nmd::ag::matmul(tape.param(params[2]), hidden), tape.param(params[3]));
    const Var loss = nmd::ag::mse(pred, tape.constant(y));
    tape.backward(loss);
    const double total = nmd::ag::clip_grad_norm(adam.params(), h(9));
    adam.step();
    sched.step();
    return {loss.item(), total};
  }
};

double max_abs(const Matrix& a, const Matrix& b) {
  return (a - b).cwiseAbs().maxCoeff();
}

}  // namespace

TEST_CASE("Adam + StepLR + clip_grad_norm reproduce torch.optim", "[autograd][optim]") {
  Problem pb;
  Adam adam = pb.make_adam();
  StepLR sched(adam, static_cast<std::int64_t>(pb.h(7)), pb.h(8));
  const int steps = static_cast<int>(pb.h(10));
  const Matrix& losses = pb.fx.get("loss");
  const Matrix& norms = pb.fx.get("total_norm");
  const Matrix& lrs = pb.fx.get("lr");
  double param_err = 0, move_err = 0, curve_err = 0;
  int clipped = 0;
  for (int s = 1; s <= steps; ++s) {
    const auto [loss, total] = pb.step(adam, sched);
    curve_err = std::max({curve_err, std::abs(loss - losses(s - 1, 0)) / losses(s - 1, 0),
                          std::abs(total - norms(s - 1, 0)) / norms(s - 1, 0)});
    clipped += total > pb.h(9) ? 1 : 0;
    // The lrs are the same double operations as torch's, so they match exactly.
    CHECK(adam.lr(0) == lrs(s - 1, 0));
    CHECK(adam.lr(1) == lrs(s - 1, 1));
    if (s % 5 != 0) continue;
    for (int k = 0; k < 4; ++k) {
      const Param& p = pb.params[static_cast<std::size_t>(k)];
      const Matrix& want = pb.fx.get("step" + std::to_string(s) + "_" + kNames[k]);
      const Matrix& init = pb.fx.get(std::string("init_") + kNames[k]);
      param_err = std::max(param_err, max_abs(p.value, want));
      // The displacement from the start, relative to its size: the updates themselves.
      move_err = std::max(
          move_err, max_abs(p.value - init, want - init) / (want - init).cwiseAbs().maxCoeff());
    }
  }
  CHECK(clipped > 0);
  CHECK(clipped < steps);
  const nmd::ag::AdamState st = adam.state();
  double moment_err = 0;
  for (std::size_t k = 0; k < 4; ++k) {
    CHECK(st.steps[k] ==
          static_cast<std::int64_t>(pb.fx.scalar(std::string("adam_step_") + kNames[k])));
    const Matrix& m = pb.fx.get(std::string("exp_avg_") + kNames[k]);
    const Matrix& v = pb.fx.get(std::string("exp_avg_sq_") + kNames[k]);
    moment_err = std::max({moment_err, max_abs(st.m[k], m) / m.cwiseAbs().maxCoeff(),
                           max_abs(st.v[k], v) / v.cwiseAbs().maxCoeff()});
  }
  if (std::getenv("NMD_GRADCHECK_PRINT") != nullptr)
    std::printf(
        "optim vs torch: params abs %.3g, displacement rel %.3g, loss/norm rel %.3g, moments rel "
        "%.3g\n",
        param_err, move_err, curve_err, moment_err);
  CHECK(param_err < 1e-12);
  CHECK(move_err < 1e-8);
  CHECK(curve_err < 1e-12);
  CHECK(moment_err < 1e-10);
}

TEST_CASE("Adam and StepLR state round trip resumes a run exactly", "[autograd][optim]") {
  Problem straight, resumed;
  Adam adam_a = straight.make_adam();
  StepLR sched_a(adam_a, 3, 0.5);
  Adam adam_b = resumed.make_adam();
  StepLR sched_b(adam_b, 3, 0.5);
  for (int s = 0; s < 7; ++s) {
    straight.step(adam_a, sched_a);
    resumed.step(adam_b, sched_b);
  }
  // "Checkpoint" the second run, then continue it from fresh objects.
  const nmd::ag::AdamState saved = adam_b.state();
  const nmd::ag::StepLRState saved_sched = sched_b.state();
  Adam adam_c = resumed.make_adam();
  StepLR sched_c(adam_c, 3, 0.5);
  CHECK(adam_c.lr(0) == resumed.h(0));  // before set_state: the fresh lrs
  adam_c.set_state(saved);
  sched_c.set_state(saved_sched);
  CHECK(adam_c.lr(0) == adam_b.lr(0));
  for (int s = 0; s < 6; ++s) {
    straight.step(adam_a, sched_a);
    resumed.step(adam_c, sched_c);
  }
  for (std::size_t k = 0; k < 4; ++k) CHECK(resumed.params[k].value == straight.params[k].value);
  CHECK(adam_c.lr(1) == adam_a.lr(1));
  CHECK(sched_c.last_epoch() == 13);
  CHECK(adam_c.lr(0) == sched_c.closed_form_lr(0));  // gamma 0.5: chained and closed form agree
}

TEST_CASE("Adam rejects bad arguments and mismatched state", "[autograd][optim]") {
  Param a("a", 2, 3), b("b", 1, 4);
  using nmd::ag::AdamOptions;
  CHECK_THROWS_AS(Adam({ParamGroup{{&a}, -1e-3, 0}}), nmd::ValueError);
  CHECK_THROWS_AS(Adam({ParamGroup{{&a}, 1e-3, -0.1}}), nmd::ValueError);
  CHECK_THROWS_AS(Adam({ParamGroup{{&a}, 1e-3, 0}}, AdamOptions{1.0, 0.999, 1e-8}),
                  nmd::ValueError);
  CHECK_THROWS_AS(Adam({ParamGroup{{&a}, 1e-3, 0}}, AdamOptions{0.9, -0.1, 1e-8}), nmd::ValueError);
  CHECK_THROWS_AS(Adam({ParamGroup{{&a}, 1e-3, 0}}, AdamOptions{0.9, 0.999, -1}), nmd::ValueError);
  CHECK_THROWS_AS(Adam({ParamGroup{{nullptr}, 1e-3, 0}}), nmd::ValueError);
  CHECK_THROWS_WITH(Adam({ParamGroup{{&a}, 1e-3, 0}, ParamGroup{{&b, &a}, 1e-3, 0}}),
                    Contains("'a'") && Contains("more than one group"));
  Adam adam({ParamGroup{{&a}, 1e-3, 0}, ParamGroup{{&b}, 1e-2, 0}});
  nmd::ag::AdamState st = adam.state();
  st.m[1] = Matrix::Zero(4, 1);
  CHECK_THROWS_WITH(adam.set_state(st), Contains("'b'") && Contains("4x1"));
  st = adam.state();
  st.lrs.pop_back();
  CHECK_THROWS_AS(adam.set_state(st), nmd::ShapeError);
  CHECK_THROWS_AS(StepLR(adam, 0, 0.5), nmd::ValueError);
  CHECK_THROWS_AS(nmd::ag::clip_grad_norm({&a}, -1.0), nmd::ValueError);
}

TEST_CASE("frozen Params are skipped by Adam and by clip_grad_norm", "[autograd][optim]") {
  Param a("a", 2, 2), frozen("frozen", 2, 2);
  a.grad.setConstant(3);       // |grad a| = 6
  frozen.grad.setConstant(4);  // ignored: as a torch param whose .grad is None
  frozen.requires_grad = false;
  const Matrix frozen_before = frozen.value;
  Adam adam({ParamGroup{{&a, &frozen}, 0.1, 0}});
  CHECK(nmd::ag::clip_grad_norm(adam.params(), 100.0) == Approx(6.0).epsilon(1e-15));
  adam.step();
  CHECK(frozen.value == frozen_before);
  CHECK(adam.state().steps[1] == 0);
  CHECK(adam.state().steps[0] == 1);
  // First Adam step: m/bc1 = g, sqrt(v/bc2) = |g|, so each entry moves by lr * g/(|g| + eps).
  CHECK(a.value(0, 0) == Approx(-0.1 * 3 / (3 + 1e-8)).epsilon(1e-14));
  adam.zero_grad();
  CHECK(a.grad.isZero(0));
  CHECK(frozen.grad.isZero(0));
}

TEST_CASE("clip_grad_norm scales by max_norm / (total + 1e-6), never up", "[autograd][optim]") {
  Param a("a", 1, 2), b("b", 2, 1);
  a.grad << 3, 0;
  b.grad << 0, 4;  // total 5
  SECTION("above max_norm: scaled") {
    CHECK(nmd::ag::clip_grad_norm({&a, &b}, 2.0) == Approx(5.0).epsilon(1e-15));
    const double coef = 2.0 / (5.0 + 1e-6);
    CHECK(a.grad(0, 0) == Approx(3 * coef).epsilon(1e-15));
    CHECK(b.grad(1, 0) == Approx(4 * coef).epsilon(1e-15));
  }
  SECTION("below max_norm: unchanged") {
    CHECK(nmd::ag::clip_grad_norm({&a, &b}, 10.0) == Approx(5.0).epsilon(1e-15));
    CHECK(a.grad(0, 0) == 3.0);
    CHECK(b.grad(1, 0) == 4.0);
  }
  SECTION("a non-finite norm: an error only when asked for") {
    a.grad(0, 1) = std::numeric_limits<double>::infinity();
    CHECK_THROWS_AS(nmd::ag::clip_grad_norm({&a, &b}, 1.0, true), nmd::ValueError);
    CHECK(std::isinf(nmd::ag::clip_grad_norm({&a, &b}, 1.0)));
  }
}

TEST_CASE("StepLR multiplies by gamma every step_size epochs", "[autograd][optim]") {
  Param a("a", 1, 1), b("b", 1, 1);
  Adam adam({ParamGroup{{&a}, 0.8, 0}, ParamGroup{{&b}, 0.2, 0}});
  StepLR sched(adam, 3, 0.5);
  const double want[] = {0.8, 0.8, 0.4, 0.4, 0.4, 0.2, 0.2, 0.2, 0.1};
  for (double w : want) {
    sched.step();
    CHECK(adam.lr(0) == w);
    CHECK(adam.lr(1) == w / 4);
    CHECK(sched.closed_form_lr(0) == w);
  }
}
