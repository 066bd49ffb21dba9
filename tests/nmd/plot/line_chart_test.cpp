// Line charts: curves and bands where the data puts them, legend, errors.
#include <catch2/catch.hpp>

#include <cmath>

#include "nmd/core/error.hpp"
#include "nmd/plot/line_chart.hpp"

using namespace nmd::plot;

namespace {

// Pixels of exactly colour c in column x.
int count_in_column(const Image& img, int x, Rgb c) {
  int n = 0;
  for (int y = 0; y < img.height; ++y) n += img.at(x, y) == c;
  return n;
}

}  // namespace

TEST_CASE("a line chart draws each series in its colour, bands where flagged", "[plot][line]") {
  LineSeries a{"content", {}, {}, 0, 2.0, {}}, b{"output", {}, {}, 1, 2.0, {}};
  for (int i = 0; i < 60; ++i) {
    a.x.push_back(i / 30.0), a.y.push_back(std::sin(i / 6.0));
    b.x.push_back(i / 30.0), b.y.push_back(0.5);
    a.band.push_back(i >= 30);  // the second half flagged
  }
  LineChartOptions o;
  o.title = "foot height";
  o.y_label = "cm";
  const Image img = line_chart({a, b}, o);
  REQUIRE(img.width == o.width);
  REQUIRE(img.height == o.height);
  // Both curves are there: some column has each colour.
  int with_a = 0, with_b = 0;
  for (int x = 0; x < img.width; ++x) {
    with_a += count_in_column(img, x, palette(0)) > 0;
    with_b += count_in_column(img, x, palette(1)) > 0;
  }
  CHECK(with_a > 300);
  CHECK(with_b > 300);
  // The band: a light tint in the right half of the plot, none in the left half.
  auto tinted = [&](int x) {
    int n = 0;
    for (int y = 0; y < img.height; ++y) {
      const Rgb p = img.at(x, y);
      n +=
          p != Rgb{255, 255, 255} && p.r > 200 && p.g > 200 && p.b > 200 && p != Rgb{232, 232, 232};
    }
    return n;
  };
  CHECK(tinted(img.width * 55 / 100) > 20);
  CHECK(tinted(img.width * 15 / 100) < 5);  // anti-aliased text and grid edges at most
}

TEST_CASE("a line chart refuses what it cannot draw", "[plot][line]") {
  CHECK_THROWS_AS(line_chart({}), nmd::ValueError);
  LineSeries bad{"x", {0, 1}, {0}, 0, 1.0, {}};
  CHECK_THROWS_AS(line_chart({bad}), nmd::ShapeError);
  LineSeries nan{"x", {0, 1}, {0, NAN}, 0, 1.0, {}};
  CHECK_THROWS_AS(line_chart({nan}), nmd::ValueError);
  LineSeries ok{"x", {0, 1}, {0, 1}, 0, 1.0, {}};
  LineChartOptions tiny;
  tiny.width = 60;
  CHECK_THROWS_AS(line_chart({ok}, tiny), nmd::ValueError);
}
