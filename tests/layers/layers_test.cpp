// The layers (Linear, LSTM, GRU) on the tape: PyTorch fixtures (outputs and
// every gradient, tests/reference/gen_rnn.py), 1 vs 2 threads, the op pool,
// parameter names, initialisation and shape errors.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>
#include <vector>

#include "common/fixture.hpp"
#include "layers/weighted_sum.hpp"
#include "nmd/layers/gru.hpp"
#include "nmd/layers/linear.hpp"
#include "nmd/layers/lstm.hpp"

using nmd::Index;
using nmd::Matrix;
using nmd::Scalar;
using nmd::ag::Param;
using nmd::ag::Tape;
using nmd::ag::Var;
using nmd::test::Fixture;
using nmd::test::fixture_path;
using nmd::test::max_rel_error;
using nmd::test::WeightedSum;

namespace {

Param leaf(const std::string& name, const Matrix& v) {
  Param p(name, v.rows(), v.cols());
  p.value = v;
  return p;
}

// In double (test_layers_f64) the layers match PyTorch's float64 reference to
// 1e-10. In float they match to 1e-4: float32 rounding alone exceeds 1e-5 with
// this metric (floor 1e-3) on these fixtures; PyTorch's own float32 GRU output
// differs from the float64 fixture by 3.0e-5 on gru_I3_H5_B2_T32 and its LSTM/GRU
// gradients by up to 2.3e-5 on small shapes (near-floor entries are sums of
// cancelling terms).
// Runs that differ only in summation order (threads, pooled applications) are
// compared with a floor of 1e-2: a float weight gradient sums T*B products, so its
// near-zero entries carry absolute rounding errors near 1e-7.
constexpr double kThreadFloor = 1e-2;
#ifdef NMD_SCALAR_DOUBLE
constexpr double kTol = 1e-10, kGradTol = 1e-10, kThreadTol = 1e-11;
#else
constexpr double kTol = 1e-4, kGradTol = 1e-4, kThreadTol = 1e-4;
#endif

template <class Layer>
void load_params(Layer& layer, const Fixture& f) {
  layer.weight_ih_l0.value = f.getf("weight_ih_l0");
  layer.weight_hh_l0.value = f.getf("weight_hh_l0");
  layer.bias_ih_l0.value = f.getf("bias_ih_l0");
  layer.bias_hh_l0.value = f.getf("bias_hh_l0");
}

template <class Layer>
void check_param_grads(Layer& layer, const Fixture& f) {
  for (Param* p : layer.params()) {
    const std::string n = p->name.substr(p->name.rfind('.') + 1);
    INFO(p->name);
    CHECK(max_rel_error(p->grad, f.get("grad_" + n)) < kGradTol);
  }
}

const char* kRnnCases[] = {"I5_H7_B3_T4_state", "I5_H7_B1_T4_state", "I4_H6_B2_T1_state",
                           "I3_H5_B2_T32",      "I6_H8_B4_T5",       "I5_H7_B3_T6_const_state"};

}  // namespace

TEST_CASE("LSTM matches PyTorch: outputs, final states and every gradient", "[layers][lstm]") {
  const std::string name = GENERATE(from_range(std::begin(kRnnCases), std::end(kRnnCases)));
  const int threads = GENERATE(1, 2);
  INFO("lstm_" << name << " threads=" << threads);
  const Fixture f(fixture_path("rnn/lstm_" + name + ".txt"));
  const auto shape = f.get("shape");
  const Index I = Index(shape(0, 0)), H = Index(shape(0, 1)), B = Index(shape(0, 2)),
              T = Index(shape(0, 3));
  const bool state = shape(0, 4) != 0, constant = shape(0, 5) != 0;
  nmd::Rng rng(1);
  nmd::layers::LSTM lstm("enc.lstm", I, H, rng);
  lstm.set_num_threads(threads);
  load_params(lstm, f);
  Param x = leaf("x", f.getf("x"));
  Param h0 = state ? leaf("h0", f.getf("h0")) : Param();
  Param c0 = state ? leaf("c0", f.getf("c0")) : Param();
  Tape tape;
  const Var xv = tape.param(x);
  const Var hv = state ? tape.param(h0) : Var{}, cv = state ? tape.param(c0) : Var{};
  const auto out = constant ? lstm.forward_constant(xv, T, hv, cv) : lstm.forward(xv, B, hv, cv);
  CHECK(max_rel_error(out.y.value(), f.get("y")) < kTol);
  CHECK(max_rel_error(out.h.value(), f.get("h_n")) < kTol);
  CHECK(max_rel_error(out.c.value(), f.get("c_n")) < kTol);
  WeightedSum wsum({f.getf("wy"), f.getf("wh"), f.getf("wc")});
  tape.backward(wsum.apply(tape, {out.y, out.h, out.c}));
  check_param_grads(lstm, f);
  CHECK(max_rel_error(x.grad, f.get("grad_x")) < kGradTol);
  if (state) {
    CHECK(max_rel_error(h0.grad, f.get("grad_h0")) < kGradTol);
    CHECK(max_rel_error(c0.grad, f.get("grad_c0")) < kGradTol);
  }
}

TEST_CASE("GRU matches PyTorch: outputs, final state and every gradient", "[layers][gru]") {
  const std::string name = GENERATE(from_range(std::begin(kRnnCases), std::end(kRnnCases)));
  const int threads = GENERATE(1, 2);
  INFO("gru_" << name << " threads=" << threads);
  const Fixture f(fixture_path("rnn/gru_" + name + ".txt"));
  const auto shape = f.get("shape");
  const Index I = Index(shape(0, 0)), H = Index(shape(0, 1)), B = Index(shape(0, 2)),
              T = Index(shape(0, 3));
  const bool state = shape(0, 4) != 0, constant = shape(0, 5) != 0;
  nmd::Rng rng(1);
  nmd::layers::GRU gru("dec.gru", I, H, rng);
  gru.set_num_threads(threads);
  load_params(gru, f);
  Param x = leaf("x", f.getf("x"));
  Param h0 = state ? leaf("h0", f.getf("h0")) : Param();
  Tape tape;
  const Var xv = tape.param(x);
  const Var hv = state ? tape.param(h0) : Var{};
  const auto out = constant ? gru.forward_constant(xv, T, hv) : gru.forward(xv, B, hv);
  CHECK(max_rel_error(out.y.value(), f.get("y")) < kTol);
  CHECK(max_rel_error(out.h.value(), f.get("h_n")) < kTol);
  WeightedSum wsum({f.getf("wy"), f.getf("wh")});
  tape.backward(wsum.apply(tape, {out.y, out.h}));
  check_param_grads(gru, f);
  CHECK(max_rel_error(x.grad, f.get("grad_x")) < kGradTol);
  if (state) CHECK(max_rel_error(h0.grad, f.get("grad_h0")) < kGradTol);
}

TEST_CASE("Linear matches PyTorch", "[layers][linear]") {
  const std::string name = GENERATE("linear_I5_O7_N3", "linear_I1_O4_N1", "linear_I16_O9_N10");
  INFO(name);
  const Fixture f(fixture_path("rnn/" + name + ".txt"));
  const auto shape = f.get("shape");
  nmd::Rng rng(1);
  nmd::layers::Linear lin("head", Index(shape(0, 0)), Index(shape(0, 1)), rng);
  lin.weight.value = f.getf("weight");
  lin.bias.value = f.getf("bias");
  Param x = leaf("x", f.getf("x"));
  Tape tape;
  const Var y = lin.forward(tape.param(x));
  CHECK(max_rel_error(y.value(), f.get("y")) < kTol);
  WeightedSum wsum({f.getf("wy")});
  tape.backward(wsum.apply(tape, {y}));
  CHECK(max_rel_error(lin.weight.grad, f.get("grad_weight")) < kGradTol);
  CHECK(max_rel_error(lin.bias.grad, f.get("grad_bias")) < kGradTol);
  CHECK(max_rel_error(x.grad, f.get("grad_x")) < kGradTol);
}

namespace {

// Everything an LSTM or GRU run produces: outputs then every gradient.
template <class Layer>
std::vector<Matrix> run_layer(int threads, bool constant, Index I, Index H, Index B, Index T) {
  nmd::Rng rng(3);
  Layer layer("l", I, H, rng);
  layer.set_num_threads(threads);
  Matrix xm(I, constant ? B : T * B), h0m(H, B), c0m(H, B), wy(H, T * B), wh(H, B), wc(H, B);
  for (Matrix* m : {&xm, &h0m, &c0m, &wy, &wh, &wc}) rng.fill_uniform(*m, -1, 1);
  Param x = leaf("x", xm), h0 = leaf("h0", h0m), c0 = leaf("c0", c0m);
  std::vector<Matrix> got;
  Tape tape;
  for (int step = 0; step < 2; ++step) {  // twice: the second reuses every buffer
    tape.clear();
    for (Param* p : layer.params()) p->zero_grad();
    for (Param* p : {&x, &h0, &c0}) p->zero_grad();
    std::vector<Var> outs;
    WeightedSum wsum({wy, wh, wc});
    if constexpr (std::is_same_v<Layer, nmd::layers::LSTM>) {
      const auto o = constant
                         ? layer.forward_constant(tape.param(x), T, tape.param(h0), tape.param(c0))
                         : layer.forward(tape.param(x), B, tape.param(h0), tape.param(c0));
      outs = {o.y, o.h, o.c};
      tape.backward(wsum.apply(tape, {o.y, o.h, o.c}));
    } else {
      const auto o = constant ? layer.forward_constant(tape.param(x), T, tape.param(h0))
                              : layer.forward(tape.param(x), B, tape.param(h0));
      outs = {o.y, o.h};
      tape.backward(wsum.apply(tape, {o.y, o.h}));
    }
    got.clear();
    for (const Var& v : outs) got.push_back(v.value());
    for (Param* p : layer.params()) got.push_back(p->grad);
    for (Param* p : {&x, &h0, &c0}) got.push_back(p->grad);
  }
  return got;
}

}  // namespace

TEST_CASE("1, 2 and 3 threads agree to float rounding", "[layers][threads]") {
  const bool constant = GENERATE(false, true);
  const Index B = GENERATE(2, 7, 33);
  INFO("B=" << B << " constant=" << constant);
  for (int which = 0; which < 2; ++which) {
    const auto one = which == 0 ? run_layer<nmd::layers::LSTM>(1, constant, 5, 9, B, 6)
                                : run_layer<nmd::layers::GRU>(1, constant, 5, 9, B, 6);
    for (int threads : {2, 3}) {
      const auto many = which == 0 ? run_layer<nmd::layers::LSTM>(threads, constant, 5, 9, B, 6)
                                   : run_layer<nmd::layers::GRU>(threads, constant, 5, 9, B, 6);
      REQUIRE(many.size() == one.size());
      for (std::size_t k = 0; k < one.size(); ++k) {
        INFO((which == 0 ? "lstm" : "gru") << " threads=" << threads << " result " << k);
        CHECK(max_rel_error(many[k], one[k], kThreadFloor) < kThreadTol);
      }
    }
  }
}

TEST_CASE("Linear on 1 and 2 threads agrees", "[layers][threads]") {
  const Index N = GENERATE(63, 64, 201);  // below, at and above the split threshold
  std::vector<Matrix> got[2];
  for (int threads = 1; threads <= 2; ++threads) {
    nmd::Rng rng(8);
    nmd::layers::Linear lin("head", 6, 5, rng);
    lin.set_num_threads(threads);
    Matrix xm(6, N), w(5, N);
    rng.fill_uniform(xm, -1, 1);
    rng.fill_uniform(w, -1, 1);
    Param x = leaf("x", xm);
    Tape tape;
    const Var y = lin.forward(tape.param(x));
    WeightedSum wsum({w});
    tape.backward(wsum.apply(tape, {y}));
    got[threads - 1] = {y.value(), lin.weight.grad, lin.bias.grad, x.grad};
  }
  for (std::size_t k = 0; k < got[0].size(); ++k)
    CHECK(max_rel_error(got[1][k], got[0][k], kThreadFloor) < kThreadTol);
}

TEST_CASE("A layer applied twice on one tape keeps both applications' state", "[layers][lstm]") {
  nmd::Rng rng(9);
  nmd::layers::LSTM lstm("enc", 3, 4, rng);
  Matrix a(3, 10), b(3, 10), w(4, 10);
  rng.fill_uniform(a, -1, 1);
  rng.fill_uniform(b, -1, 1);
  rng.fill_uniform(w, -1, 1);
  auto grads_of = [&](std::vector<const Matrix*> inputs) {
    for (Param* p : lstm.params()) p->zero_grad();
    Tape tape;
    WeightedSum wsum({w, w});
    const Var y0 = lstm.forward(tape.constant(*inputs[0]), 2).y;
    if (inputs.size() == 1) {
      tape.backward(wsum.apply(tape, {y0}));
    } else {
      const Var y1 = lstm.forward(tape.constant(*inputs[1]), 2).y;
      tape.backward(wsum.apply(tape, {y0, y1}));
    }
    std::vector<Matrix> g;
    for (Param* p : lstm.params()) g.push_back(p->grad);
    return g;
  };
  const auto ga = grads_of({&a}), gb = grads_of({&b}), both = grads_of({&a, &b});
  for (std::size_t k = 0; k < both.size(); ++k)
    CHECK(max_rel_error(both[k], ga[k] + gb[k], kThreadFloor) < kThreadTol);
}

TEST_CASE("A layer moved after use still computes its own results", "[layers][lstm]") {
  Matrix xm(3, 8), w(4, 8);
  nmd::Rng data(10);
  data.fill_uniform(xm, -1, 1);
  data.fill_uniform(w, -1, 1);
  auto run = [&](nmd::layers::LSTM& lstm) {
    for (Param* p : lstm.params()) p->zero_grad();
    Tape tape;
    const Var y = lstm.forward(tape.constant(xm), 2).y;
    WeightedSum wsum({w});
    tape.backward(wsum.apply(tape, {y}));
    return std::vector<Matrix>{y.value(), lstm.weight_hh_l0.grad, lstm.bias_ih_l0.grad};
  };
  nmd::Rng r1(21), r2(21);
  nmd::layers::LSTM used("a", 3, 4, r1), fresh("a", 3, 4, r2);
  run(used);  // fills the op pool, whose ops must not point back at `used`
  nmd::layers::LSTM moved(std::move(used));
  const auto a = run(moved), b = run(fresh);
  for (std::size_t k = 0; k < a.size(); ++k)
    CHECK(max_rel_error(a[k], b[k], kThreadFloor) < kThreadTol);
}

TEST_CASE("Parameters are named and initialised as in PyTorch", "[layers][init]") {
  nmd::Rng rng(4);
  nmd::layers::LSTM lstm("content_encoder.lstm", 124, 128, rng);
  nmd::layers::GRU gru("", 256, 64, rng);
  nmd::layers::Linear lin("head.mu", 128, 16, rng);
  const auto lp = lstm.params();
  REQUIRE(lp.size() == 4);
  CHECK(lp[0]->name == "content_encoder.lstm.weight_ih_l0");
  CHECK(lp[1]->name == "content_encoder.lstm.weight_hh_l0");
  CHECK(lp[2]->name == "content_encoder.lstm.bias_ih_l0");
  CHECK(lp[3]->name == "content_encoder.lstm.bias_hh_l0");
  CHECK(lstm.weight_ih_l0.rows() == 512);
  CHECK(lstm.weight_ih_l0.cols() == 124);
  CHECK(lstm.weight_hh_l0.cols() == 128);
  CHECK(gru.params()[1]->name == "weight_hh_l0");
  CHECK(gru.weight_hh_l0.rows() == 192);
  CHECK(lin.weight.name == "head.mu.weight");
  CHECK(lin.bias.name == "head.mu.bias");
  auto check_uniform = [](const Matrix& m, double bound) {
    // Inside the bound, spread over it, and centred (not a constant fill).
    CHECK(m.cwiseAbs().maxCoeff() <= bound);
    CHECK(m.cwiseAbs().maxCoeff() > 0.95 * bound);
    CHECK(std::abs(m.mean()) < 0.1 * bound);
  };
  for (Param* p : lp) check_uniform(p->value, 1.0 / std::sqrt(128.0));
  for (Param* p : gru.params()) check_uniform(p->value, 1.0 / 8.0);
  check_uniform(lin.weight.value, 1.0 / std::sqrt(128.0));
  check_uniform(lin.bias.value, 1.0 / std::sqrt(128.0));
}

TEST_CASE("Bad shapes and settings give clear errors", "[layers][errors]") {
  nmd::Rng rng(2);
  nmd::layers::LSTM lstm("enc.lstm", 3, 4, rng);
  nmd::layers::GRU gru("dec.gru", 3, 4, rng);
  nmd::layers::Linear lin("head", 3, 2, rng);
  Tape tape;
  const Var x = tape.constant(Matrix::Zero(3, 6));
  CHECK_THROWS_AS(lstm.forward(tape.constant(Matrix::Zero(2, 6)), 2), nmd::ShapeError);
  CHECK_THROWS_WITH(lstm.forward(x, 4), Catch::Contains("enc.lstm") && Catch::Contains("3x6"));
  CHECK_THROWS_AS(gru.forward(x, 2, tape.constant(Matrix::Zero(4, 3))), nmd::ShapeError);
  CHECK_THROWS_AS(
      lstm.forward(x, 2, tape.constant(Matrix::Zero(4, 2)), tape.constant(Matrix::Zero(3, 2))),
      nmd::ShapeError);
  CHECK_THROWS_AS(lstm.forward(x, 0), nmd::ValueError);
  CHECK_THROWS_AS(gru.forward_constant(x, 0), nmd::ValueError);
  CHECK_THROWS_AS(lin.forward(tape.constant(Matrix::Zero(4, 1))), nmd::ShapeError);
  CHECK_THROWS_AS(lstm.set_num_threads(0), nmd::ValueError);
  CHECK_THROWS_AS(nmd::layers::GRU("g", 0, 4, rng), nmd::ValueError);
}
