// Error messages carry the shapes and values at fault.
#include <catch2/catch.hpp>

#include "nmd/core/error.hpp"

TEST_CASE("shape_str and cat build readable messages", "[core][error]") {
  nmd::Matrix m(3, 4);
  REQUIRE(nmd::shape_str(m) == "3x4");
  REQUIRE(nmd::cat("matmul: ", nmd::shape_str(m), " vs ", nmd::shape_str(5, 6)) ==
          "matmul: 3x4 vs 5x6");
  try {
    throw nmd::ShapeError("bad");
  } catch (const nmd::Error& e) {
    REQUIRE(std::string(e.what()) == "bad");
  }
}
