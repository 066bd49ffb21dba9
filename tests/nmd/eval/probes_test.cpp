// The linear probe on codes whose answer is known: classes that differ in one
// entry among noise are read almost perfectly on held-out codes, labels drawn
// independently of the codes are read at chance, and the majority share.
#include <catch2/catch.hpp>

#include "nmd/core/error.hpp"
#include "nmd/core/random.hpp"
#include "nmd/eval/probes.hpp"

using namespace nmd;
using namespace nmd::eval;

namespace {

// N codes of d entries, N(0, 1) noise; entry 3 holds 4 * class (when
// `informative`) for labels cycling through K classes, or labels drawn at
// random apart from the codes.
void make_codes(Rng& rng, Index n, bool informative, MatrixD& x, std::vector<int>& labels) {
  const Index d = 8;
  const int k = 3;
  x.resize(d, n);
  labels.clear();
  for (Index i = 0; i < n; ++i) {
    for (Index r = 0; r < d; ++r) x(r, i) = rng.normal();
    const int l = informative ? static_cast<int>(i % k) : static_cast<int>(rng.next_u64() % k);
    if (informative) x(3, i) += 4.0 * l;
    labels.push_back(l);
  }
}

}  // namespace

TEST_CASE("a linear probe reads a label that is in the code, and not one that is not",
          "[eval][probes]") {
  Rng rng(7);
  MatrixD xtrain, xtest;
  std::vector<int> ytrain, ytest;
  make_codes(rng, 600, true, xtrain, ytrain);
  make_codes(rng, 300, true, xtest, ytest);
  const SoftmaxProbe p = train_probe(xtrain, ytrain, 3);
  // Classes 4 standard deviations apart on one axis: the Bayes error is
  // 2 * Phi(-2) * 2/3, about 3%.
  CHECK(probe_accuracy(p, xtest, ytest) > 0.93);

  make_codes(rng, 600, false, xtrain, ytrain);
  make_codes(rng, 3000, false, xtest, ytest);
  const SoftmaxProbe q = train_probe(xtrain, ytrain, 3);
  const double a = probe_accuracy(q, xtest, ytest);
  // Chance is 1/3; 3000 test codes put 3 standard errors at 2.6%.
  CHECK(a > 0.28);
  CHECK(a < 0.39);
  CHECK(majority_share(ytest, 3) < 0.37);
  CHECK(majority_share({0, 0, 1, 2}, 3) == Approx(0.5));
  REQUIRE_THROWS_AS(train_probe(xtrain, {0, 1}, 3), ValueError);
  REQUIRE_THROWS_AS(train_probe(xtrain.leftCols(2), {0, 5}, 3), ValueError);
}
