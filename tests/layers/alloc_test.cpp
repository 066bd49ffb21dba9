// A training step through the layers allocates nothing after the first: malloc,
// calloc and realloc of this test executable are counted (glibc builds without
// AddressSanitizer, which owns malloc itself). Eigen, the tape and OpenMP all
// allocate through malloc, so a resized buffer anywhere in a step shows.
#include <catch2/catch.hpp>

#include <atomic>
#include <cstdlib>
#include <vector>

#include "layers/weighted_sum.hpp"
#include "nmd/layers/gru.hpp"
#include "nmd/layers/linear.hpp"
#include "nmd/layers/lstm.hpp"

#include "common/alloc_counter.hpp"

#ifdef NMD_COUNT_ALLOCS
using nmd::test::g_allocs;
using nmd::test::g_counting;

TEST_CASE("A training step allocates nothing after the first", "[layers][alloc]") {
  using nmd::Index;
  using nmd::Matrix;
  const int threads = GENERATE(1, 2);
  const Index I = 5, H = 8, O = 3, B = 10, T = 8;
  nmd::Rng rng(6);
  nmd::layers::LSTM encoder("enc", I, H, rng);
  nmd::layers::GRU decoder("dec", H, H, rng);
  nmd::layers::Linear head("out", H, O, rng);
  encoder.set_num_threads(threads);
  decoder.set_num_threads(threads);
  head.set_num_threads(threads);
  std::vector<nmd::ag::Param*> params = encoder.params();
  for (auto* p : decoder.params()) params.push_back(p);
  for (auto* p : head.params()) params.push_back(p);
  nmd::ag::Param x("x", I, T * B);
  rng.fill_uniform(x.value, -1, 1);
  Matrix w(O, T * B);
  rng.fill_uniform(w, -1, 1);
  nmd::test::WeightedSum loss({w});
  nmd::ag::Tape tape;
  // An encoder, a decoder fed the final state at every step, a per-step head.
  auto step = [&] {
    tape.clear();
    for (auto* p : params) p->zero_grad();
    const auto e = encoder.forward(tape.param(x), B);
    const auto d = decoder.forward_constant(e.h, T, e.c);
    tape.backward(loss.apply(tape, {head.forward(d.y)}));
  };
  step();
  step();
  g_allocs = 0;
  g_counting = true;
  step();
  g_counting = false;
  CHECK(g_allocs.load() == 0);
  // The counter does count: one more parameter buffer is an allocation.
  g_counting = true;
  Matrix fresh(H, H);
  g_counting = false;
  CHECK(g_allocs.load() >= 1);
  CHECK(fresh.size() == H * H);
}
#endif
