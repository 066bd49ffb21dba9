// The model's own tape ops (gather_cols, clustering_loss) by central differences in
// double, reduced to a scalar through random weights so symmetric bugs cannot hide.
#include <catch2/catch.hpp>

#include <functional>

#include "nmd/autograd/ops.hpp"
#include "nmd/core/error.hpp"
#include "nmd/core/random.hpp"
#include "nmd/model/losses.hpp"

namespace {

using nmd::Index;
using nmd::Matrix;

// Largest |analytic - numeric| / max(1, |numeric|) of d f / d x over the entries of x.
double grad_error(const Matrix& x0, const std::function<nmd::ag::Var(nmd::ag::Var)>& f) {
  nmd::ag::Tape tape;
  nmd::ag::Param x("x", x0.rows(), x0.cols());
  x.value = x0;
  tape.backward(f(tape.param(x)));
  const double h = 1e-6;
  double worst = 0;
  for (Index i = 0; i < x0.size(); ++i) {
    auto eval = [&](double d) {
      nmd::ag::Tape t;
      nmd::ag::Param xp("x", x0.rows(), x0.cols());
      xp.value = x0;
      xp.value(i) += d;
      return static_cast<double>(f(t.param(xp)).item());
    };
    const double numeric = (eval(h) - eval(-h)) / (2 * h);
    worst = std::max(worst, std::abs(x.grad(i) - numeric) / std::max(1.0, std::abs(numeric)));
  }
  return worst;
}

}  // namespace

TEST_CASE("gather_cols: values, repeated columns and gradients", "[nmd][losses]") {
  static_assert(std::is_same_v<nmd::Scalar, double>, "built in double (test_nmd_f64)");
  const Index rows = GENERATE(1, 3);
  nmd::Rng rng(3);
  Matrix a(rows, 5), w(rows, 7);
  rng.fill_normal(a);
  rng.fill_normal(w);
  const std::vector<int> index = {4, 0, 0, 2, 4, 4, 1};  // column 3 unused, 4 thrice
  nmd::ag::Tape tape;
  const auto out = nmd::gather_cols(tape.constant(a), index);
  REQUIRE(out.rows() == rows);
  REQUIRE(out.cols() == 7);
  for (Index j = 0; j < 7; ++j)
    REQUIRE(out.value().col(j) == a.col(index[static_cast<std::size_t>(j)]));
  const double err = grad_error(a, [&](nmd::ag::Var x) {
    return nmd::ag::dot(nmd::gather_cols(x, index), x.tape->constant(w));
  });
  REQUIRE(err < 1e-8);
  REQUIRE_THROWS_AS(nmd::gather_cols(tape.constant(a), std::vector<int>{5}), nmd::ValueError);
  REQUIRE_THROWS_AS(nmd::gather_cols(tape.constant(a), std::vector<int>{-1}), nmd::ValueError);
}

TEST_CASE("clustering_loss: value by hand and gradients", "[nmd][losses]") {
  nmd::Rng rng(8);
  const Index c = 4, b = 3;
  Matrix z(c, b);
  rng.fill_normal(z);
  const std::vector<int> pos = {1, 2, 0, 2, 0, 1}, neg = {2, 0, 1, 1, 2, 0};  // K = 2
  double want = 0;
  for (std::size_t j = 0; j < pos.size(); ++j) {
    const auto a = static_cast<Index>(j % b);
    auto cosine = [&](Index p) {
      return z.col(a).dot(z.col(p)) / z.col(a).norm() / z.col(p).norm();
    };
    want += -cosine(pos[j]) + cosine(neg[j]);
  }
  want /= static_cast<double>(pos.size());
  nmd::ag::Tape tape;
  REQUIRE(nmd::clustering_loss(tape.constant(z), pos, neg).item() == Approx(want).epsilon(1e-12));
  REQUIRE(grad_error(z, [&](nmd::ag::Var x) { return nmd::clustering_loss(x, pos, neg); }) < 1e-7);
  REQUIRE_THROWS_AS(nmd::clustering_loss(tape.constant(z), {1, 2}, {0, 1}), nmd::ShapeError);
}
