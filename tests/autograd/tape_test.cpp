// The tape's rules: broadcasting and its errors, accumulation into shared inputs,
// no-grad mode, frozen Params, loss checks, node reuse across clear(), and the
// errors every op raises on bad input.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "autograd/gradcheck.hpp"
#include "nmd/autograd/ops.hpp"

using Catch::Matchers::Contains;
using nmd::Index;
using nmd::Matrix;
using nmd::Rng;
using nmd::ag::Param;
using nmd::ag::Tape;
using nmd::ag::Var;
using nmd::test::randn;

namespace {

Param make_param(const std::string& name, Index rows, Index cols, Rng& rng) {
  Param p(name, rows, cols);
  p.value = randn(rows, cols, rng);
  return p;
}

}  // namespace

TEST_CASE("broadcasting: a column over columns and a row over rows", "[autograd][broadcast]") {
  Rng rng(40);
  Param a = make_param("a", 3, 4, rng), col = make_param("col", 3, 1, rng),
        row = make_param("row", 1, 4, rng);
  Tape tape;
  const Var av = tape.param(a), cv = tape.param(col), rv = tape.param(row);
  const Var y = nmd::ag::add(nmd::ag::mul(av, cv), rv);  // y_ij = a_ij c_i + r_j
  for (Index i = 0; i < 3; ++i)
    for (Index j = 0; j < 4; ++j)
      CHECK(y.value()(i, j) ==
            Approx(a.value(i, j) * col.value(i, 0) + row.value(0, j)).epsilon(1e-14).margin(1e-15));
  tape.backward(nmd::ag::sum_all(y));
  // d/dc_i = sum_j a_ij, d/dr_j = 3 (one per row), d/da_ij = c_i
  for (Index i = 0; i < 3; ++i)
    CHECK(col.grad(i, 0) == Approx(a.value.row(i).sum()).epsilon(1e-14));
  for (Index j = 0; j < 4; ++j) CHECK(row.grad(0, j) == 3.0);
  for (Index j = 0; j < 4; ++j) CHECK(a.grad.col(j) == col.value.col(0));
}

TEST_CASE("broadcasting: shape errors name the op and both shapes", "[autograd][broadcast]") {
  Tape tape;
  const Var a = tape.constant(Matrix::Zero(3, 4));
  CHECK_THROWS_AS(nmd::ag::add(a, tape.constant(Matrix::Zero(5, 1))), nmd::ShapeError);
  CHECK_THROWS_WITH(nmd::ag::add(a, tape.constant(Matrix::Zero(5, 1))),
                    Contains("add: 3x4 vs 5x1"));
  CHECK_THROWS_WITH(nmd::ag::sub(a, tape.constant(Matrix::Zero(1, 3))),
                    Contains("sub: 3x4 vs 1x3"));
  CHECK_THROWS_WITH(nmd::ag::mul(a, tape.constant(Matrix::Zero(4, 3))),
                    Contains("mul: 3x4 vs 4x3"));
  // Only b broadcasts: a 3x1 a with a 3x4 b is an error, not a silent transpose of roles.
  CHECK_THROWS_WITH(nmd::ag::add(tape.constant(Matrix::Zero(3, 1)), a),
                    Contains("add: 3x1 vs 3x4"));
  CHECK_THROWS_WITH(nmd::ag::matmul(a, a), Contains("matmul: 3x4 vs 3x4"));
  CHECK_THROWS_WITH(nmd::ag::dot(a, tape.constant(Matrix::Zero(4, 3))),
                    Contains("dot: 3x4 vs 4x3"));
  CHECK_THROWS_WITH(nmd::ag::mse(a, tape.constant(Matrix::Zero(3, 5))),
                    Contains("mse: 3x4 vs 3x5"));
  CHECK_THROWS_WITH(nmd::ag::concat_rows({a, tape.constant(Matrix::Zero(2, 5))}),
                    Contains("concat_rows: 3x4 vs 2x5"));
  CHECK_THROWS_WITH(nmd::ag::concat_cols({a, tape.constant(Matrix::Zero(2, 5))}),
                    Contains("concat_cols: 3x4 vs 2x5"));
  CHECK_THROWS_WITH(nmd::ag::cosine_similarity_cols(a, tape.constant(Matrix::Zero(3, 2))),
                    Contains("cosine_similarity_cols: 3x4 vs 3x2"));
  CHECK_THROWS_WITH(nmd::ag::kl_normal(a, tape.constant(Matrix::Zero(2, 4))),
                    Contains("kl_normal: 3x4 vs 2x4"));
  CHECK_THROWS_AS(nmd::ag::reparameterize(a, a, tape.constant(Matrix::Zero(3, 3))),
                  nmd::ShapeError);
  CHECK_THROWS_WITH(nmd::ag::slice_rows(a, 2, 2),
                    Contains("slice_rows: rows [2, 4) out of range for a 3x4"));
  CHECK_THROWS_WITH(nmd::ag::slice_cols(a, -1, 2), Contains("slice_cols"));
}

TEST_CASE("a value used twice accumulates both gradients", "[autograd][accumulate]") {
  Rng rng(41);
  Param x = make_param("x", 3, 5, rng);
  const Matrix w = randn(3, 5, rng);
  SECTION("mul(x, x): d/dx = 2x") {
    Tape tape;
    const Var xv = tape.param(x);
    tape.backward(nmd::ag::dot(nmd::ag::mul(xv, xv), tape.constant(w)));
    CHECK((x.grad - 2 * w.cwiseProduct(x.value)).cwiseAbs().maxCoeff() < 1e-14);
  }
  SECTION("add(x, x) and an interior node feeding two ops") {
    Tape tape;
    const Var xv = tape.param(x);
    const Var s = nmd::ag::add(xv, xv);                                  // 2x
    const Var y = nmd::ag::add(nmd::ag::tanh(s), nmd::ag::scale(s, 3));  // tanh(2x) + 6x
    tape.backward(nmd::ag::dot(y, tape.constant(w)));
    const Matrix expected =
        (w.array() * (2 * (1 - (2 * x.value.array()).tanh().square()) + 6)).matrix();
    CHECK((x.grad - expected).cwiseAbs().maxCoeff() < 1e-13);
  }
  SECTION("Param gradients accumulate across backward calls until zero_grad") {
    Tape tape;
    for (int k = 0; k < 2; ++k) {
      tape.clear();
      tape.backward(nmd::ag::dot(tape.param(x), tape.constant(w)));
    }
    CHECK((x.grad - 2 * w).cwiseAbs().maxCoeff() < 1e-15);
    x.zero_grad();
    CHECK(x.grad.isZero(0));
  }
}

TEST_CASE("no-grad mode records no backward but computes values", "[autograd][no_grad]") {
  Rng rng(42);
  Param x = make_param("x", 4, 3, rng);
  Tape tape;
  Var y;
  {
    nmd::ag::NoGradGuard guard(tape);
    CHECK_FALSE(tape.grad_enabled());
    y = nmd::ag::sum_all(nmd::ag::square(tape.param(x)));
  }
  CHECK(tape.grad_enabled());
  CHECK(y.item() == Approx(x.value.squaredNorm()).epsilon(1e-14));
  for (int id = 0; id < tape.size(); ++id) {
    CHECK_FALSE(tape.needs_grad(id));
    CHECK(tape.node(id).backward == nullptr);
  }
  tape.backward(y);  // nothing to do, and nothing happens
  CHECK(x.grad.isZero(0));
}

TEST_CASE("a frozen Param gets no gradient", "[autograd][param]") {
  Rng rng(43);
  Param a = make_param("a", 2, 3, rng), b = make_param("b", 3, 4, rng);
  b.requires_grad = false;
  Tape tape;
  const Var bv = tape.param(b);
  CHECK_FALSE(tape.needs_grad(bv.id));
  tape.backward(nmd::ag::sum_all(nmd::ag::matmul(tape.param(a), bv)));
  CHECK(b.grad.isZero(0));
  CHECK_FALSE(a.grad.isZero(0));
  // With every input frozen the graph needs no gradient at all.
  a.requires_grad = false;
  tape.clear();
  const Var y = nmd::ag::sum_all(nmd::ag::matmul(tape.param(a), tape.param(b)));
  CHECK_FALSE(tape.needs_grad(y.id));
}

TEST_CASE("backward checks its loss", "[autograd][backward]") {
  Rng rng(44);
  Param x = make_param("x", 3, 2, rng);
  Tape tape;
  const Var xv = tape.param(x);
  SECTION("a non-scalar loss is a ShapeError naming its shape and op") {
    CHECK_THROWS_AS(tape.backward(nmd::ag::tanh(xv)), nmd::ShapeError);
    CHECK_THROWS_WITH(tape.backward(nmd::ag::tanh(xv)), Contains("3x2") && Contains("tanh"));
  }
  SECTION("a NaN or infinite loss is a ValueError") {
    const double bad =
        GENERATE(std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                 -std::numeric_limits<double>::infinity());
    const Var loss = nmd::ag::add_scalar(nmd::ag::sum_all(xv), bad);
    CHECK_THROWS_AS(tape.backward(loss), nmd::ValueError);
    CHECK(x.grad.isZero(0));  // nothing propagated
  }
}

TEST_CASE("clear() reuses the node storage of an identical step", "[autograd][tape]") {
  Rng rng(45);
  Param w = make_param("w", 6, 5, rng), b = make_param("b", 6, 1, rng);
  const Matrix x = randn(5, 7, rng), target = randn(6, 7, rng);
  Tape tape;
  auto step = [&]() {
    tape.clear();
    const Var h = nmd::ag::tanh(
        nmd::ag::add(nmd::ag::matmul(tape.param(w), tape.constant(x)), tape.param(b)));
    const Var loss = nmd::ag::add(nmd::ag::mse(h, tape.constant(target)),
                                  nmd::ag::cross_entropy(h, {0, 1, 2, 3, 4, 5, 0}));
    tape.backward(loss);
    std::vector<const double*> storage;
    for (int id = 0; id < tape.size(); ++id) {
      storage.push_back(tape.node(id).value.data());
      storage.push_back(tape.node(id).grad.data());
    }
    return std::make_pair(storage, loss.item());
  };
  const auto first = step();
  const auto second = step();
  CHECK(first.first.size() == second.first.size());
  CHECK(first.first == second.first);
  CHECK(std::count(first.first.begin(), first.first.end(), nullptr) <
        static_cast<long>(first.first.size() / 2));
  CHECK(first.second == second.second);
  // A handle from before clear() cannot read the reused node.
  const Var stale{&tape, tape.size() - 1};
  tape.clear();
  CHECK_THROWS_AS(stale.value(), nmd::ValueError);
}

TEST_CASE("ops reject bad values with clear errors", "[autograd][errors]") {
  Tape tape;
  Matrix m = Matrix::Constant(2, 3, 0.5);
  m(1, 2) = 0;
  CHECK_THROWS_AS(nmd::ag::log(tape.constant(m)), nmd::ValueError);
  CHECK_THROWS_WITH(nmd::ag::log(tape.constant(m)), Contains("(1, 2)") && Contains("positive"));
  m(1, 2) = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(nmd::ag::log(tape.constant(m)), nmd::ValueError);
  const Var logits = tape.constant(Matrix::Zero(4, 3));
  CHECK_THROWS_WITH(nmd::ag::cross_entropy(logits, {0, 4, 1}),
                    Contains("label 4 of column 1 is out of range [0, 4)"));
  CHECK_THROWS_AS(nmd::ag::cross_entropy(logits, {0, -1, 1}), nmd::ValueError);
  CHECK_THROWS_AS(nmd::ag::cross_entropy(logits, {0, 1}), nmd::ShapeError);
  CHECK_THROWS_AS(nmd::ag::clamp(logits, 1.0, -1.0), nmd::ValueError);
  CHECK_THROWS_AS(nmd::ag::mean_all(tape.constant(Matrix(0, 3))), nmd::ShapeError);
  CHECK_THROWS_AS(nmd::ag::concat_rows({}), nmd::ValueError);
  CHECK_THROWS_AS(nmd::ag::tanh(Var{}), nmd::ValueError);
  Tape other;
  CHECK_THROWS_AS(nmd::ag::add(logits, other.constant(Matrix::Zero(4, 3))), nmd::ValueError);
}

TEST_CASE("clamp passes the gradient at its bounds, as torch.clamp", "[autograd][clamp]") {
  // torch 1.13: clamp(x, 0, 1).sum().backward() at x = [-1, 0, 0.5, 1, 2] gives [0, 1, 1, 1, 0].
  Matrix x(1, 5);
  x << -1, 0, 0.5, 1, 2;
  Param p("x", 1, 5);
  p.value = x;
  Tape tape;
  const Var y = nmd::ag::clamp(tape.param(p), 0, 1);
  tape.backward(nmd::ag::sum_all(y));
  Matrix expected(1, 5);
  expected << 0, 1, 1, 1, 0;
  CHECK(p.grad == expected);
  Matrix clamped(1, 5);
  clamped << 0, 0, 0.5, 1, 1;
  CHECK(y.value() == clamped);
}

TEST_CASE("numerically stable softmax ops on large logits", "[autograd][log_softmax_cols]") {
  Matrix x(3, 2);
  x << 1000, -1000, 1001, -1001, 999, -999;
  Tape tape;
  const Matrix y = nmd::ag::log_softmax_cols(tape.constant(x)).value();
  CHECK(y.allFinite());
  CHECK(std::exp(y(1, 0)) + std::exp(y(0, 0)) + std::exp(y(2, 0)) == Approx(1.0));
  CHECK(nmd::ag::cross_entropy(tape.constant(x), {1, 2}).item() ==
        Approx(-(y(1, 0) + y(2, 1)) / 2));
}
