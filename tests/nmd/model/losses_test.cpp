// The model's own tape ops (gather_cols, clustering_loss, supervised_contrastive_loss,
// velocity_mse) by central differences in double, reduced to a scalar through
// random weights so symmetric bugs cannot hide.
#include <catch2/catch.hpp>

#include <cmath>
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

TEST_CASE("supervised_contrastive_loss: value by hand and gradients", "[nmd][losses]") {
  nmd::Rng rng(12);
  const Index c = 5, b = 6;
  Matrix raw(c, b);
  rng.fill_normal(raw);
  const Matrix z = raw.colwise().normalized();
  // Labels 0 0 1 1 1 2: member 5 has no positive and is no anchor, only a negative.
  const std::vector<int> labels = {0, 0, 1, 1, 1, 2};
  const double t = 0.3;
  double want = 0;
  int anchors = 0;
  for (Index a = 0; a < b; ++a) {
    double denominator = 0;
    for (Index j = 0; j < b; ++j)
      if (j != a) denominator += std::exp(z.col(j).dot(z.col(a)) / t);
    double sum = 0;
    int positives = 0;
    for (Index p = 0; p < b; ++p)
      if (p != a && labels[static_cast<std::size_t>(p)] == labels[static_cast<std::size_t>(a)]) {
        sum += std::log(std::exp(z.col(p).dot(z.col(a)) / t) / denominator);
        ++positives;
      }
    if (positives == 0) continue;
    want += -sum / positives;
    ++anchors;
  }
  want /= anchors;
  nmd::ag::Tape tape;
  REQUIRE(nmd::supervised_contrastive_loss(tape.constant(z), labels, t).item() ==
          Approx(want).epsilon(1e-12));
  // Through the normalisation, as training uses it.
  REQUIRE(grad_error(raw, [&](nmd::ag::Var x) {
            return nmd::supervised_contrastive_loss(nmd::ag::l2_normalize_cols(x), labels, t);
          }) < 1e-7);
  REQUIRE_THROWS_AS(nmd::supervised_contrastive_loss(tape.constant(z), {0, 1, 2, 3, 4, 5}, t),
                    nmd::ValueError);  // no two members share a label
  REQUIRE_THROWS_AS(nmd::supervised_contrastive_loss(tape.constant(z), {0, 0}, t), nmd::ShapeError);
  REQUIRE_THROWS_AS(nmd::supervised_contrastive_loss(tape.constant(z), labels, 0.0),
                    nmd::ValueError);
}

TEST_CASE("supervised_contrastive_loss with groups: cross-group positives only, by hand",
          "[nmd][losses]") {
  nmd::Rng rng(15);
  const Index c = 5, b = 8;
  Matrix raw(c, b);
  rng.fill_normal(raw);
  const Matrix z = raw.colwise().normalized();
  // Two styles (groups) x two contents, two members per cell, in the sampler's order.
  const std::vector<int> labels = {0, 0, 1, 1, 0, 0, 1, 1};
  const std::vector<int> groups = {0, 0, 0, 0, 1, 1, 1, 1};
  const double t = 0.4;
  // By hand: a's positives are its label in the other group; its own cell's
  // other member is in neither the numerator nor the denominator.
  auto cell = [&](Index j, Index a) {
    return labels[static_cast<std::size_t>(j)] == labels[static_cast<std::size_t>(a)] &&
           groups[static_cast<std::size_t>(j)] == groups[static_cast<std::size_t>(a)];
  };
  double want = 0;
  for (Index a = 0; a < b; ++a) {
    double denominator = 0;
    for (Index j = 0; j < b; ++j)
      if (!cell(j, a)) denominator += std::exp(z.col(j).dot(z.col(a)) / t);
    double sum = 0;
    int positives = 0;
    for (Index p = 0; p < b; ++p)
      if (!cell(p, a) &&
          labels[static_cast<std::size_t>(p)] == labels[static_cast<std::size_t>(a)]) {
        sum += std::log(std::exp(z.col(p).dot(z.col(a)) / t) / denominator);
        ++positives;
      }
    REQUIRE(positives == 2);
    want += -sum / positives;
  }
  want /= static_cast<double>(b);
  nmd::ag::Tape tape;
  const double got =
      nmd::supervised_contrastive_loss(tape.constant(z), labels, t, 1, &groups).item();
  REQUIRE(got == Approx(want).epsilon(1e-12));
  // Not the ungrouped loss: the cell's members were positives there.
  REQUIRE(std::abs(got - nmd::supervised_contrastive_loss(tape.constant(z), labels, t).item()) >
          1e-3);
  REQUIRE(grad_error(raw, [&](nmd::ag::Var x) {
            return nmd::supervised_contrastive_loss(nmd::ag::l2_normalize_cols(x), labels, t, 1,
                                                    &groups);
          }) < 1e-7);
  // Every label in one group only: no anchor has a positive.
  const std::vector<int> one_group = {0, 0, 0, 0, 1, 1, 1, 1};
  REQUIRE_THROWS_AS(nmd::supervised_contrastive_loss(tape.constant(z), one_group, t, 1, &one_group),
                    nmd::ValueError);
  const std::vector<int> short_groups = {0, 1};
  REQUIRE_THROWS_AS(nmd::supervised_contrastive_loss(tape.constant(z), labels, t, 1, &short_groups),
                    nmd::ShapeError);
}

TEST_CASE("supervised_contrastive_loss in parts is the mean of the parts' losses",
          "[nmd][losses]") {
  nmd::Rng rng(14);
  const Index c = 4, part = 4;
  Matrix raw(c, 2 * part);
  rng.fill_normal(raw);
  const Matrix z = raw.colwise().normalized();
  const std::vector<int> labels = {0, 0, 1, 1, 1, 2, 2, 1};
  const double t = 0.5;
  nmd::ag::Tape tape;
  const double whole = nmd::supervised_contrastive_loss(tape.constant(z), labels, t, 2).item();
  const double first =
      nmd::supervised_contrastive_loss(tape.constant(z.leftCols(part)), {0, 0, 1, 1}, t).item();
  const double second =
      nmd::supervised_contrastive_loss(tape.constant(z.rightCols(part)), {1, 2, 2, 1}, t).item();
  REQUIRE(whole == Approx((first + second) / 2).epsilon(1e-12));
  // Not the loss of the whole batch as one part: the parts' negatives are their own.
  REQUIRE(std::abs(whole - nmd::supervised_contrastive_loss(tape.constant(z), labels, t).item()) >
          1e-3);
  REQUIRE(grad_error(raw, [&](nmd::ag::Var x) {
            return nmd::supervised_contrastive_loss(nmd::ag::l2_normalize_cols(x), labels, t, 2);
          }) < 1e-7);
  REQUIRE_THROWS_AS(nmd::supervised_contrastive_loss(tape.constant(z), labels, t, 3),
                    nmd::ShapeError);
}

TEST_CASE("velocity_mse: value by hand and gradients", "[nmd][losses]") {
  nmd::Rng rng(13);
  const Index d = 3, frames = 4, b = 2;
  Matrix x(d, frames * b), target(d, frames * b);
  rng.fill_normal(x);
  rng.fill_normal(target);
  double want = 0;
  for (Index t = 1; t < frames; ++t)
    for (Index k = 0; k < b; ++k)
      for (Index i = 0; i < d; ++i) {
        const double e = (x(i, t * b + k) - x(i, (t - 1) * b + k)) -
                         (target(i, t * b + k) - target(i, (t - 1) * b + k));
        want += e * e;
      }
  want /= static_cast<double>(d * (frames - 1) * b);
  nmd::ag::Tape tape;
  REQUIRE(nmd::velocity_mse(tape.constant(x), tape.constant(target), b).item() ==
          Approx(want).epsilon(1e-12));
  REQUIRE(grad_error(x, [&](nmd::ag::Var v) {
            return nmd::velocity_mse(v, v.tape->constant(target), b);
          }) < 1e-7);
  REQUIRE_THROWS_AS(nmd::velocity_mse(tape.constant(x), tape.constant(target), 3), nmd::ShapeError);
}
