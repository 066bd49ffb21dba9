// A training step through every op, clipping, Adam and StepLR allocates nothing
// after the first: malloc, calloc and realloc of this test executable are
// counted (glibc builds without AddressSanitizer, which owns malloc itself), as
// in tests/layers/alloc_test.cpp. Node reuse and temporary-free Eigen
// expressions are what make this hold.
#include <catch2/catch.hpp>

#include <atomic>
#include <cstdlib>
#include <vector>

#include "autograd/gradcheck.hpp"
#include "nmd/autograd/ops.hpp"
#include "nmd/autograd/optim.hpp"

#include "common/alloc_counter.hpp"

#ifdef NMD_COUNT_ALLOCS
using nmd::test::g_allocs;
using nmd::test::g_counting;

TEST_CASE("a step through every op and the optimiser allocates nothing after the first",
          "[autograd][alloc]") {
  namespace ag = nmd::ag;
  using nmd::Index;
  using nmd::Matrix;
  const Index D = 6, I = 5, B = 7;
  nmd::Rng rng(50);
  ag::Param w("w", D, I), b("b", D, 1), r("r", 1, B);
  w.value = nmd::test::randn(D, I, rng);
  b.value = nmd::test::randn(D, 1, rng);
  r.value = nmd::test::randn(1, B, rng);
  const Matrix x = nmd::test::randn(I, B, rng), target = nmd::test::randn(D, B, rng),
               noise = nmd::test::randn(D, B, rng);
  const std::vector<int> labels = {0, 1, 2, 3, 4, 5, 0};
  ag::Adam adam({ag::ParamGroup{{&w, &b}, 1e-3, 0}, ag::ParamGroup{{&r}, 5e-3, 0.01}});
  ag::StepLR sched(adam, 2, 0.5);
  ag::Tape tape;
  std::vector<ag::Var> parts, terms;
  parts.reserve(8);
  terms.reserve(32);

  auto step = [&] {
    tape.clear();
    adam.zero_grad();
    parts.clear();
    terms.clear();
    const ag::Var h = ag::tanh(ag::add(ag::matmul(tape.param(w), tape.constant(x)), tape.param(b)));
    const ag::Var s = ag::sigmoid(ag::sub(h, tape.param(r)));
    const ag::Var e = ag::exp(ag::scale(h, 0.5));
    const ag::Var l = ag::log(ag::add_scalar(ag::square(h), 1));
    const ag::Var c = ag::clamp(ag::mul(h, tape.param(r)), -0.5, 0.5);
    for (ag::Var p : {h, s, e, l, c}) parts.push_back(p);
    const ag::Var stacked = ag::concat_rows(parts);  // five parts: beyond the inline inputs
    const ag::Var top = ag::slice_rows(stacked, 0, D);
    const ag::Var wide =
        ag::concat_cols({ag::slice_cols(top, 0, 3), ag::slice_cols(top, 3, B - 3)});
    const ag::Var z = ag::reparameterize(h, s, tape.constant(noise));
    terms.push_back(ag::sum_all(ag::sum_rows(wide)));
    terms.push_back(ag::mean_all(ag::mean_cols(e)));
    terms.push_back(ag::sum_all(ag::sum_cols(l)));
    terms.push_back(ag::sum_all(ag::mean_rows(c)));
    terms.push_back(ag::dot(ag::l2_normalize_cols(s), ag::stop_gradient(e)));
    terms.push_back(ag::sum_all(ag::cosine_similarity_cols(s, e)));
    terms.push_back(ag::mse(z, tape.constant(target)));
    terms.push_back(ag::kl_normal(h, ag::gradient_reversal(s, 0.5)));
    terms.push_back(ag::mean_all(ag::log_softmax_cols(l)));
    terms.push_back(ag::cross_entropy(stacked, labels));
    ag::Var loss = terms[0];
    for (std::size_t k = 1; k < terms.size(); ++k) loss = ag::add(loss, terms[k]);
    tape.backward(loss);
    ag::clip_grad_norm(adam.params(), 1.0);
    adam.step();
    sched.step();
  };
  step();
  step();
  g_allocs = 0;
  g_counting = true;
  step();
  g_counting = false;
  CHECK(g_allocs.load() == 0);
  // The counter does count: a fresh matrix is one allocation.
  g_allocs = 0;
  g_counting = true;
  Matrix fresh(D, B);
  g_counting = false;
  CHECK(g_allocs.load() >= 1);
  CHECK(fresh.size() == D * B);
}

#endif
