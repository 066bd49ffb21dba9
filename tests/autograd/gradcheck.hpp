// A finite-difference gradient checker for tape ops (in double: link nmd_autograd_f64).
// The graph f(inputs) is reduced to a scalar through fixed random weights,
// loss = sum(W .* f), so a backward that mixes up entries (a transposed or
// symmetric mistake) cannot hide behind a symmetric reduction; every entry of
// every input is then compared with a central difference.
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <string>
#include <type_traits>
#include <vector>

#include "nmd/autograd/ops.hpp"
#include "nmd/core/random.hpp"

namespace nmd::test {

static_assert(std::is_same<Scalar, double>::value,
              "the gradient checks run in double: link nmd_autograd_f64");

using GraphFn = std::function<ag::Var(ag::Tape&, const std::vector<ag::Var>&)>;

struct GradCheckReport {
  double max_error = 0;  // max over entries of |analytic - numeric| / max(1, |analytic|, |numeric|)
  std::string worst;     // where it happened, for INFO()
  int entries = 0;       // how many entries were compared
};

// The value of sum(W .* f(inputs)) for inputs bound to params (no gradient recorded).
inline double weighted_output(const GraphFn& f, std::vector<ag::Param>& params, const Matrix& w) {
  ag::Tape tape;
  ag::NoGradGuard no_grad(tape);
  std::vector<ag::Var> vars;
  for (ag::Param& p : params) vars.push_back(tape.param(p));
  const ag::Var y = f(tape, vars);
  return (w.array() * y.value().array()).sum();
}

// Checks d(sum(W .* f))/d(input k) for every input. Each input is a Param whose
// gradient starts from non-zero junk, so an op that overwrites (=) a gradient
// instead of accumulating (+=) into it is caught too.
inline GradCheckReport gradcheck(const GraphFn& f, const std::vector<Matrix>& inputs,
                                 std::uint64_t seed = 7, double h = 1e-6) {
  Rng rng(seed);
  std::vector<ag::Param> params;
  std::vector<Matrix> junk;
  for (std::size_t k = 0; k < inputs.size(); ++k) {
    params.emplace_back("input" + std::to_string(k), inputs[k].rows(), inputs[k].cols());
    params.back().value = inputs[k];
    junk.emplace_back(inputs[k].rows(), inputs[k].cols());
    rng.fill_uniform(junk.back(), -1.0, 1.0);
    params.back().grad = junk.back();
  }

  ag::Tape tape;
  std::vector<ag::Var> vars;
  for (ag::Param& p : params) vars.push_back(tape.param(p));
  const ag::Var y = f(tape, vars);
  Matrix w(y.rows(), y.cols());
  rng.fill_normal(w);
  tape.backward(ag::dot(y, tape.constant(w)));

  GradCheckReport report;
  for (std::size_t k = 0; k < params.size(); ++k) {
    Matrix& x = params[k].value;
    for (Index j = 0; j < x.cols(); ++j)
      for (Index i = 0; i < x.rows(); ++i) {
        const double saved = x(i, j);
        x(i, j) = saved + h;
        const double plus = weighted_output(f, params, w);
        x(i, j) = saved - h;
        const double minus = weighted_output(f, params, w);
        x(i, j) = saved;
        const double numeric = (plus - minus) / (2 * h);
        const double analytic = params[k].grad(i, j) - junk[k](i, j);
        const double scale = std::max({1.0, std::abs(analytic), std::abs(numeric)});
        const double error = std::abs(analytic - numeric) / scale;
        ++report.entries;
        if (error >= report.max_error) {
          report.max_error = error;
          report.worst = "input " + std::to_string(k) + " (" + shape_str(x) + ") entry (" +
                         std::to_string(i) + ", " + std::to_string(j) + "): analytic " +
                         std::to_string(analytic) + ", numeric " + std::to_string(numeric);
        }
      }
  }
  return report;
}

// Random test inputs.
inline Matrix randn(Index rows, Index cols, Rng& rng) {
  Matrix m(rows, cols);
  rng.fill_normal(m);
  return m;
}
inline Matrix randu(Index rows, Index cols, double lo, double hi, Rng& rng) {
  Matrix m(rows, cols);
  rng.fill_uniform(m, lo, hi);
  return m;
}

}  // namespace nmd::test
