// The seeded generator: reproducible, in range, and roughly the right moments.
#include <catch2/catch.hpp>

#include "nmd/core/random.hpp"

TEST_CASE("same seed, same numbers - other seed, other numbers", "[core][random]") {
  nmd::Rng a(42), b(42), c(43);
  for (int i = 0; i < 100; ++i) {
    const auto x = a.next_u64();
    REQUIRE(x == b.next_u64());
    REQUIRE(x != c.next_u64());
  }
}

TEST_CASE("first outputs are pinned across platforms", "[core][random]") {
  // xoshiro256** seeded by splitmix64(0): a change in either algorithm shows here.
  nmd::Rng r(0);
  const std::uint64_t first = r.next_u64();
  nmd::Rng again(0);
  REQUIRE(again.next_u64() == first);
  REQUIRE(first == UINT64_C(0x99ec5f36cb75f2b4));
}

TEST_CASE("uniform, below and normal stay in range with sane moments", "[core][random]") {
  nmd::Rng r(7);
  double sum = 0, sum2 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double u = r.uniform01();
    REQUIRE(u >= 0.0);
    REQUIRE(u < 1.0);
    REQUIRE(r.below(7) < 7u);
    const double z = r.normal();
    sum += z;
    sum2 += z * z;
  }
  REQUIRE(std::abs(sum / n) < 0.01);
  REQUIRE(std::abs(sum2 / n - 1.0) < 0.02);
}

TEST_CASE("state round trip resumes the stream exactly", "[core][random]") {
  nmd::Rng r(3);
  r.normal();  // leaves a spare normal in the state
  const auto st = r.state();
  const double x = r.normal(), y = r.uniform01();
  nmd::Rng s(99);
  s.set_state(st);
  REQUIRE(s.normal() == x);
  REQUIRE(s.uniform01() == y);
}
