// After init, no inference call allocates or throws: infer_noexcept.cpp runs
// them in a -fno-exceptions -fno-rtti build with Eigen's malloc guard on, and
// this file counts every malloc of the process meanwhile (glibc builds without
// AddressSanitizer; the guard works in both). Shipped model, and the same
// weights driven through 4 content segments (the weights do not depend on n).
#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <iterator>

#include "checkpoint_bytes.hpp"
#include "common/alloc_counter.hpp"
#include "infer_noexcept.hpp"

namespace {

std::vector<unsigned char> shipped_bytes() {
  const std::string path =
      std::string(NMD_FIXTURE_DIR) + "/../../docs/models/nmd-bandai2.safetensors";
  std::ifstream in(path, std::ios::binary);
  REQUIRE(in.good());
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

#ifdef NMD_COUNT_ALLOCS
void begin_counting() {
  nmd::test::g_allocs = 0;
  nmd::test::g_counting = true;
}
void end_counting() {
  nmd::test::g_counting = false;
}
#else
void begin_counting() {}
void end_counting() {}
#endif

void check_no_allocation(const std::vector<unsigned char>& bytes) {
  const nmd::test::NoAllocReport r =
      nmd::test::run_without_allocation(bytes, &begin_counting, &end_counting);
  INFO(r.error);
  REQUIRE(r.error.empty());
  CHECK(r.guard_detects);
  CHECK(r.calls > 200);
  CHECK(r.failed_calls == 0);
  CHECK(r.guard_violations == 0);
  CHECK(r.foot_lock);  // the shipped model carries the rig (nmd export)
#ifdef NMD_COUNT_ALLOCS
  CHECK(nmd::test::g_allocs.load() == 0);
#endif
  REQUIRE(!r.transfer.empty());
  for (std::size_t i = 0; i < r.transfer.size(); i += 4) {
    const float* q = r.transfer.data() + i;
    REQUIRE(std::abs(std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]) - 1) < 1e-5f);
  }
}

}  // namespace

TEST_CASE("no inference call allocates after init (shipped model)", "[infer][alloc]") {
  check_no_allocation(shipped_bytes());
}

TEST_CASE("no inference call allocates after init (4 content segments)", "[infer][alloc]") {
  const std::vector<unsigned char> bytes =
      nmd::test::with_metadata(shipped_bytes(), "config.content_segments", "4");
  REQUIRE(!bytes.empty());
  check_no_allocation(bytes);
}
