// Every op of ops.hpp: its forward against a plain-loop reference and its
// backward against central differences (gradcheck.hpp), in double, over odd shapes.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <vector>

#include "autograd/gradcheck.hpp"
#include "nmd/autograd/ops.hpp"

using nmd::Index;
using nmd::Matrix;
using nmd::Rng;
using nmd::ag::Tape;
using nmd::ag::Var;
using nmd::test::randn;
using nmd::test::randu;
using Vars = std::vector<Var>;

namespace {

constexpr double kGradTol = 1e-6;    // relative, in double
constexpr double kValueTol = 1e-12;  // forward vs the plain-loop reference

// The test shapes (R x C): a scalar, a wide and a tall one.
std::pair<Index, Index> test_shape() {
  return GENERATE(std::pair<Index, Index>{1, 1}, std::pair<Index, Index>{3, 5},
                  std::pair<Index, Index>{8, 2});
}

// Checks f's value against reference(inputs) and its gradients against finite differences.
void check_op(const nmd::test::GraphFn& f, const std::vector<Matrix>& inputs,
              const std::function<Matrix(const std::vector<Matrix>&)>& reference) {
  {
    Tape tape;
    Vars vars;
    for (const Matrix& m : inputs) vars.push_back(tape.constant(m));
    const Matrix got = f(tape, vars).value();
    const Matrix want = reference(inputs);
    REQUIRE(got.rows() == want.rows());
    REQUIRE(got.cols() == want.cols());
    const double err = got.size() == 0 ? 0.0 : (got - want).cwiseAbs().maxCoeff();
    CHECK(err <= kValueTol * std::max(1.0, want.cwiseAbs().maxCoeff()));
  }
  const nmd::test::GradCheckReport r = nmd::test::gradcheck(f, inputs);
  if (std::getenv("NMD_GRADCHECK_PRINT") != nullptr)
    std::printf("gradcheck %-28s %3d entries, max error %.3g\n",
                Catch::getResultCapture().getCurrentTestName().c_str(), r.entries, r.max_error);
  INFO("worst: " << r.worst);
  CHECK(r.entries > 0);
  CHECK(r.max_error < kGradTol);
}

// Applies fn to every entry.
Matrix map(const Matrix& a, const std::function<double(double)>& fn) {
  Matrix out(a.rows(), a.cols());
  for (Index j = 0; j < a.cols(); ++j)
    for (Index i = 0; i < a.rows(); ++i) out(i, j) = fn(a(i, j));
  return out;
}

// b_ij as broadcast to a's shape (same shape, R x 1 or 1 x C).
double bcast(const Matrix& b, Index i, Index j) {
  return b(b.rows() == 1 ? 0 : i, b.cols() == 1 ? 0 : j);
}

// The second operand of a broadcasting op: 0 same shape, 1 a column, 2 a row.
Matrix broadcast_operand(int mode, Index rows, Index cols, Rng& rng) {
  if (mode == 1) return randn(rows, 1, rng);
  if (mode == 2) return randn(1, cols, rng);
  return randn(rows, cols, rng);
}

}  // namespace

TEST_CASE("matmul", "[autograd][matmul]") {
  const auto [R, C] = test_shape();
  Rng rng(1);
  const Index K = 4;
  check_op([](Tape&, const Vars& v) { return nmd::ag::matmul(v[0], v[1]); },
           {randn(R, K, rng), randn(K, C, rng)},
           [](const std::vector<Matrix>& in) {
             Matrix out = Matrix::Zero(in[0].rows(), in[1].cols());
             for (Index i = 0; i < out.rows(); ++i)
               for (Index j = 0; j < out.cols(); ++j)
                 for (Index k = 0; k < in[0].cols(); ++k) out(i, j) += in[0](i, k) * in[1](k, j);
             return out;
           });
}

TEST_CASE("matmul_tn", "[autograd][matmul_tn]") {
  const auto [R, C] = test_shape();
  Rng rng(41);
  const Index K = 5;
  check_op([](Tape&, const Vars& v) { return nmd::ag::matmul_tn(v[0], v[1]); },
           {randn(K, R, rng), randn(K, C, rng)},
           [](const std::vector<Matrix>& in) {
             Matrix out = Matrix::Zero(in[0].cols(), in[1].cols());
             for (Index i = 0; i < out.rows(); ++i)
               for (Index j = 0; j < out.cols(); ++j)
                 for (Index k = 0; k < in[0].rows(); ++k) out(i, j) += in[0](k, i) * in[1](k, j);
             return out;
           });
}

namespace {
// add, sub and mul over the three broadcast modes.
void check_binary(Var (*op)(Var, Var), double (*fn)(double, double), std::uint64_t seed) {
  const auto [R, C] = test_shape();
  const int mode = GENERATE(0, 1, 2);
  Rng rng(seed);
  check_op([op](Tape&, const Vars& v) { return op(v[0], v[1]); },
           {randn(R, C, rng), broadcast_operand(mode, R, C, rng)},
           [fn](const std::vector<Matrix>& in) {
             Matrix out(in[0].rows(), in[0].cols());
             for (Index j = 0; j < out.cols(); ++j)
               for (Index i = 0; i < out.rows(); ++i)
                 out(i, j) = fn(in[0](i, j), bcast(in[1], i, j));
             return out;
           });
}
}  // namespace

TEST_CASE("add (with broadcasting)", "[autograd][add]") {
  check_binary(
      &nmd::ag::add, [](double x, double y) { return x + y; }, 2);
}
TEST_CASE("sub (with broadcasting)", "[autograd][sub]") {
  check_binary(
      &nmd::ag::sub, [](double x, double y) { return x - y; }, 3);
}
TEST_CASE("mul (with broadcasting)", "[autograd][mul]") {
  check_binary(
      &nmd::ag::mul, [](double x, double y) { return x * y; }, 4);
}

namespace {
// An element-wise unary op against fn, on inputs drawn from U(lo, hi).
void check_unary(const nmd::test::GraphFn& f, const std::function<double(double)>& fn, double lo,
                 double hi, std::uint64_t seed) {
  const auto [R, C] = test_shape();
  Rng rng(seed);
  check_op(f, {randu(R, C, lo, hi, rng)},
           [&fn](const std::vector<Matrix>& in) { return map(in[0], fn); });
}
}  // namespace

TEST_CASE("scale", "[autograd][scale]") {
  check_unary([](Tape&, const Vars& v) { return nmd::ag::scale(v[0], -1.75); },
              [](double x) { return -1.75 * x; }, -2, 2, 5);
}
TEST_CASE("add_scalar", "[autograd][add_scalar]") {
  check_unary([](Tape&, const Vars& v) { return nmd::ag::add_scalar(v[0], 0.625); },
              [](double x) { return x + 0.625; }, -2, 2, 6);
}
TEST_CASE("sigmoid", "[autograd][sigmoid]") {
  check_unary([](Tape&, const Vars& v) { return nmd::ag::sigmoid(v[0]); },
              [](double x) { return 1 / (1 + std::exp(-x)); }, -4, 4, 7);
}
TEST_CASE("tanh", "[autograd][tanh]") {
  check_unary([](Tape&, const Vars& v) { return nmd::ag::tanh(v[0]); },
              [](double x) { return std::tanh(x); }, -3, 3, 8);
}
TEST_CASE("exp", "[autograd][exp]") {
  check_unary([](Tape&, const Vars& v) { return nmd::ag::exp(v[0]); },
              [](double x) { return std::exp(x); }, -2, 2, 9);
}
TEST_CASE("log (positive inputs)", "[autograd][log]") {
  check_unary([](Tape&, const Vars& v) { return nmd::ag::log(v[0]); },
              [](double x) { return std::log(x); }, 0.2, 3, 10);
}
TEST_CASE("square", "[autograd][square]") {
  check_unary([](Tape&, const Vars& v) { return nmd::ag::square(v[0]); },
              [](double x) { return x * x; }, -2, 2, 11);
}
TEST_CASE("clamp (inputs away from the bounds)", "[autograd][clamp]") {
  const auto [R, C] = test_shape();
  Rng rng(12);
  Matrix x = randu(R, C, -2, 2, rng);
  // Keep every entry at least 0.05 from a bound so the differences never cross a kink.
  for (Index j = 0; j < C; ++j)
    for (Index i = 0; i < R; ++i)
      for (double bound : {-0.5, 0.75})
        if (std::abs(x(i, j) - bound) < 0.05) x(i, j) = bound + 0.1;
  check_op([](Tape&, const Vars& v) { return nmd::ag::clamp(v[0], -0.5, 0.75); }, {x},
           [](const std::vector<Matrix>& in) {
             return map(in[0], [](double v) { return std::min(std::max(v, -0.5), 0.75); });
           });
}

namespace {
// A reduction against its plain-loop reference (scale = 1 for sums, 1/n for means).
void check_reduction(const nmd::test::GraphFn& f, bool over_rows, bool over_cols, bool mean,
                     std::uint64_t seed) {
  const auto [R, C] = test_shape();
  Rng rng(seed);
  check_op(f, {randn(R, C, rng)}, [=](const std::vector<Matrix>& in) {
    const Matrix& a = in[0];
    Matrix out = Matrix::Zero(over_rows ? 1 : a.rows(), over_cols ? 1 : a.cols());
    for (Index j = 0; j < a.cols(); ++j)
      for (Index i = 0; i < a.rows(); ++i) out(over_rows ? 0 : i, over_cols ? 0 : j) += a(i, j);
    const double n = (over_rows ? a.rows() : 1) * (over_cols ? a.cols() : 1);
    return mean ? Matrix(out / n) : out;
  });
}
}  // namespace

TEST_CASE("sum_all", "[autograd][sum_all]") {
  check_reduction([](Tape&, const Vars& v) { return nmd::ag::sum_all(v[0]); }, true, true, false,
                  13);
}
TEST_CASE("mean_all", "[autograd][mean_all]") {
  check_reduction([](Tape&, const Vars& v) { return nmd::ag::mean_all(v[0]); }, true, true, true,
                  14);
}
TEST_CASE("sum_rows", "[autograd][sum_rows]") {
  check_reduction([](Tape&, const Vars& v) { return nmd::ag::sum_rows(v[0]); }, true, false, false,
                  15);
}
TEST_CASE("sum_cols", "[autograd][sum_cols]") {
  check_reduction([](Tape&, const Vars& v) { return nmd::ag::sum_cols(v[0]); }, false, true, false,
                  16);
}
TEST_CASE("mean_rows", "[autograd][mean_rows]") {
  check_reduction([](Tape&, const Vars& v) { return nmd::ag::mean_rows(v[0]); }, true, false, true,
                  17);
}
TEST_CASE("mean_cols", "[autograd][mean_cols]") {
  check_reduction([](Tape&, const Vars& v) { return nmd::ag::mean_cols(v[0]); }, false, true, true,
                  18);
}

TEST_CASE("dot", "[autograd][dot]") {
  const auto [R, C] = test_shape();
  Rng rng(19);
  check_op([](Tape&, const Vars& v) { return nmd::ag::dot(v[0], v[1]); },
           {randn(R, C, rng), randn(R, C, rng)},
           [](const std::vector<Matrix>& in) {
             Matrix out = Matrix::Zero(1, 1);
             for (Index j = 0; j < in[0].cols(); ++j)
               for (Index i = 0; i < in[0].rows(); ++i) out(0, 0) += in[0](i, j) * in[1](i, j);
             return out;
           });
}

namespace {
// concat of six parts (more than a node's kMaxInputs) of different sizes along one axis.
void check_concat(bool along_rows, std::uint64_t seed) {
  const auto [R, C] = test_shape();
  Rng rng(seed);
  std::vector<Matrix> parts;
  for (Index k = 0; k < 6; ++k)
    parts.push_back(along_rows ? randn(1 + k % 3, C, rng) : randn(R, 1 + k % 3, rng));
  check_op(
      [along_rows](Tape&, const Vars& v) {
        return along_rows ? nmd::ag::concat_rows(v) : nmd::ag::concat_cols(v);
      },
      parts,
      [along_rows](const std::vector<Matrix>& in) {
        Index total = 0;
        for (const Matrix& p : in) total += along_rows ? p.rows() : p.cols();
        Matrix out(along_rows ? total : in[0].rows(), along_rows ? in[0].cols() : total);
        Index offset = 0;
        for (const Matrix& p : in) {
          for (Index j = 0; j < p.cols(); ++j)
            for (Index i = 0; i < p.rows(); ++i)
              out(along_rows ? offset + i : i, along_rows ? j : offset + j) = p(i, j);
          offset += along_rows ? p.rows() : p.cols();
        }
        return out;
      });
}
// A slice of count rows (or columns) starting at start.
void check_slice(bool rows, std::uint64_t seed) {
  const auto [R, C] = test_shape();
  Rng rng(seed);
  const Index extent = rows ? R : C;
  const Index start = extent / 3, count = extent - start - (extent > 2 ? 1 : 0);
  check_op(
      [=](Tape&, const Vars& v) {
        return rows ? nmd::ag::slice_rows(v[0], start, count)
                    : nmd::ag::slice_cols(v[0], start, count);
      },
      {randn(R, C, rng)},
      [=](const std::vector<Matrix>& in) {
        Matrix out(rows ? count : R, rows ? C : count);
        for (Index j = 0; j < out.cols(); ++j)
          for (Index i = 0; i < out.rows(); ++i)
            out(i, j) = in[0](rows ? start + i : i, rows ? j : start + j);
        return out;
      });
}
}  // namespace

TEST_CASE("concat_rows (six parts)", "[autograd][concat_rows]") {
  check_concat(true, 20);
}
TEST_CASE("concat_cols (six parts)", "[autograd][concat_cols]") {
  check_concat(false, 21);
}
TEST_CASE("slice_rows", "[autograd][slice_rows]") {
  check_slice(true, 22);
}
TEST_CASE("slice_cols", "[autograd][slice_cols]") {
  check_slice(false, 23);
}

namespace {
double column_norm(const Matrix& a, Index j) {
  double s = 0;
  for (Index i = 0; i < a.rows(); ++i) s += a(i, j) * a(i, j);
  return std::sqrt(s);
}
}  // namespace

TEST_CASE("l2_normalize_cols", "[autograd][l2_normalize_cols]") {
  const auto [R, C] = test_shape();
  Rng rng(24);
  Matrix x = randn(R, C, rng);
  // eps = 0.5 with one column scaled below it exercises the clamped branch (y = a / eps).
  const bool clamped = GENERATE(false, true);
  const double eps = clamped ? 0.5 : 1e-12;
  if (clamped) x.col(0) *= 0.2 / column_norm(x, 0);
  check_op([eps](Tape&, const Vars& v) { return nmd::ag::l2_normalize_cols(v[0], eps); }, {x},
           [eps](const std::vector<Matrix>& in) {
             Matrix out = in[0];
             for (Index j = 0; j < out.cols(); ++j)
               out.col(j) /= std::max(column_norm(in[0], j), eps);
             return out;
           });
}

TEST_CASE("cosine_similarity_cols", "[autograd][cosine_similarity_cols]") {
  const auto [R, C] = test_shape();
  Rng rng(25);
  check_op([](Tape&, const Vars& v) { return nmd::ag::cosine_similarity_cols(v[0], v[1]); },
           {randn(R, C, rng), randn(R, C, rng)},
           [](const std::vector<Matrix>& in) {
             Matrix out(1, in[0].cols());
             for (Index j = 0; j < out.cols(); ++j) {
               double d = 0;
               for (Index i = 0; i < in[0].rows(); ++i) d += in[0](i, j) * in[1](i, j);
               out(0, j) = d / (column_norm(in[0], j) * column_norm(in[1], j));
             }
             return out;
           });
}

TEST_CASE("mse", "[autograd][mse]") {
  const auto [R, C] = test_shape();
  Rng rng(26);
  check_op([](Tape&, const Vars& v) { return nmd::ag::mse(v[0], v[1]); },
           {randn(R, C, rng), randn(R, C, rng)},
           [](const std::vector<Matrix>& in) {
             Matrix out = Matrix::Zero(1, 1);
             for (Index j = 0; j < in[0].cols(); ++j)
               for (Index i = 0; i < in[0].rows(); ++i) {
                 const double d = in[0](i, j) - in[1](i, j);
                 out(0, 0) += d * d / static_cast<double>(in[0].size());
               }
             return out;
           });
}

TEST_CASE("kl_normal", "[autograd][kl_normal]") {
  const auto [R, C] = test_shape();
  Rng rng(27);
  check_op([](Tape&, const Vars& v) { return nmd::ag::kl_normal(v[0], v[1]); },
           {randn(R, C, rng), randu(R, C, -1.5, 1.5, rng)},
           [](const std::vector<Matrix>& in) {
             // KL(N(mu, s^2) || N(0, 1)) = 0.5 (s^2 + mu^2 - 1 - log s^2) per entry, per column
             // mean.
             Matrix out = Matrix::Zero(1, 1);
             for (Index j = 0; j < in[0].cols(); ++j)
               for (Index i = 0; i < in[0].rows(); ++i) {
                 const double mu = in[0](i, j), lv = in[1](i, j);
                 out(0, 0) +=
                     0.5 * (std::exp(lv) + mu * mu - 1 - lv) / static_cast<double>(in[0].cols());
               }
             return out;
           });
}

TEST_CASE("reparameterize", "[autograd][reparameterize]") {
  const auto [R, C] = test_shape();
  Rng rng(28);
  check_op([](Tape&, const Vars& v) { return nmd::ag::reparameterize(v[0], v[1], v[2]); },
           {randn(R, C, rng), randu(R, C, -1.5, 1.5, rng), randn(R, C, rng)},
           [](const std::vector<Matrix>& in) {
             Matrix out(in[0].rows(), in[0].cols());
             for (Index j = 0; j < out.cols(); ++j)
               for (Index i = 0; i < out.rows(); ++i)
                 out(i, j) = in[0](i, j) + in[2](i, j) * std::sqrt(std::exp(in[1](i, j)));
             return out;
           });
}

namespace {
// log softmax of column j of a, by the definition (no max shift: the test values are small).
double log_softmax_ref(const Matrix& a, Index i, Index j) {
  double s = 0;
  for (Index k = 0; k < a.rows(); ++k) s += std::exp(a(k, j));
  return a(i, j) - std::log(s);
}
}  // namespace

TEST_CASE("log_softmax_cols", "[autograd][log_softmax_cols]") {
  const auto [R, C] = test_shape();
  Rng rng(29);
  check_op([](Tape&, const Vars& v) { return nmd::ag::log_softmax_cols(v[0]); },
           {randu(R, C, -3, 3, rng)},
           [](const std::vector<Matrix>& in) {
             Matrix out(in[0].rows(), in[0].cols());
             for (Index j = 0; j < out.cols(); ++j)
               for (Index i = 0; i < out.rows(); ++i) out(i, j) = log_softmax_ref(in[0], i, j);
             return out;
           });
}

TEST_CASE("cross_entropy", "[autograd][cross_entropy]") {
  const auto [R, C] = test_shape();
  Rng rng(30);
  std::vector<int> labels;
  for (Index j = 0; j < C; ++j)
    labels.push_back(static_cast<int>(rng.below(static_cast<std::uint64_t>(R))));
  check_op([labels](Tape&, const Vars& v) { return nmd::ag::cross_entropy(v[0], labels); },
           {randu(R, C, -3, 3, rng)},
           [labels](const std::vector<Matrix>& in) {
             Matrix out = Matrix::Zero(1, 1);
             for (Index j = 0; j < in[0].cols(); ++j)
               out(0, 0) -= log_softmax_ref(in[0], labels[static_cast<std::size_t>(j)], j) /
                            static_cast<double>(in[0].cols());
             return out;
           });
}

TEST_CASE("stop_gradient: identity forward, no gradient back", "[autograd][stop_gradient]") {
  const auto [R, C] = test_shape();
  Rng rng(31);
  // f = x .* stop(x): the true derivative is 2x, but only the direct path (stop(x)) counts.
  nmd::ag::Param x("x", R, C);
  x.value = randn(R, C, rng);
  Tape tape;
  const Var xv = tape.param(x);
  const Var s = nmd::ag::stop_gradient(xv);
  CHECK(s.value() == x.value);
  CHECK_FALSE(tape.needs_grad(s.id));
  tape.backward(nmd::ag::sum_all(nmd::ag::mul(xv, s)));
  CHECK((x.grad - x.value).cwiseAbs().maxCoeff() == 0.0);
}

TEST_CASE("gradient_reversal: identity forward, -lambda g back", "[autograd][gradient_reversal]") {
  const auto [R, C] = test_shape();
  const double lambda = GENERATE(1.0, 0.3);
  Rng rng(32);
  nmd::ag::Param x("x", R, C);
  x.value = randn(R, C, rng);
  const Matrix w = randn(R, C, rng);
  Tape tape;
  const Var y = nmd::ag::gradient_reversal(tape.param(x), lambda);
  CHECK(y.value() == x.value);
  // loss = sum(W .* y): the identity would send W back; the reversal sends -lambda W.
  tape.backward(nmd::ag::dot(y, tape.constant(w)));
  CHECK((x.grad + lambda * w).cwiseAbs().maxCoeff() < 1e-15);
}
