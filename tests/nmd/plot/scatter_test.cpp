// Tests of scatter(): points at the layout's pixel positions in their class
// colours and nowhere else, the legend drawn, the axes inside the figure, errors.
#include <catch2/catch.hpp>

#include <cmath>

#include "nmd/plot/scatter.hpp"
#include "png_reader.hpp"

using namespace nmd;
using namespace nmd::plot;

TEST_CASE("Scatter points land where the layout says, in their class colours", "[plot][scatter]") {
  Matrix xy(2, 6);
  xy << -1.0, 0.0, 2.0, 3.5, -0.5, 1.0,  //
      0.5, -2.0, 1.0, 4.0, 3.0, 0.0;
  const std::vector<int> label{0, 1, 2, 0, 1, 2};
  const std::vector<std::string> names{"walk", "run", "raise-up-both-hands"};
  ScatterOptions opt;
  opt.title = "content codes";
  opt.point_radius = 3;
  const ScatterLayout L = scatter_layout(xy, names, opt);
  const Image img = scatter(xy, label, names, opt);
  REQUIRE(img.width == opt.width);
  REQUIRE(img.height == opt.height);

  // The layout maps the data into the plot area (padded, so no point on the frame),
  // up is +y, and the legend sits right of the plot inside the figure.
  CHECK(L.px(xy.row(0).minCoeff()) > L.left);
  CHECK(L.px(xy.row(0).maxCoeff()) < L.right - 1);
  CHECK(L.py(xy.row(1).maxCoeff()) > L.top);
  CHECK(L.py(xy.row(1).maxCoeff()) < L.py(xy.row(1).minCoeff()));
  CHECK(L.legend_left > L.right);
  CHECK(L.legend_right <= img.width);
  // Point 3 is the largest x and y: right of and above point 1.
  CHECK(L.px(3.5) > L.px(0.0) + 0.5 * (L.right - L.left));

  for (Index i = 0; i < xy.cols(); ++i) {
    const int x = static_cast<int>(std::lround(L.px(xy(0, i))));
    const int y = static_cast<int>(std::lround(L.py(xy(1, i))));
    CHECK(img.at(x, y) == palette(label[static_cast<std::size_t>(i)]));
  }
  // Every pixel of exactly a class colour is part of a point of that class or of
  // the legend's marker.
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      for (int c = 0; c < 3; ++c) {
        if (img.at(x, y) != palette(c)) continue;
        const bool in_legend =
            x >= L.legend_left && x < L.legend_right && y >= L.legend_top && y < L.legend_bottom;
        bool near_point = false;
        for (Index i = 0; i < xy.cols(); ++i)
          near_point |= label[static_cast<std::size_t>(i)] == c &&
                        std::hypot(x - L.px(xy(0, i)), y - L.py(xy(1, i))) <= opt.point_radius + 1;
        CHECK((in_legend || near_point));
      }
  // The legend: a marker of each class colour, and text (dark pixels) right of it.
  long legend_ink = 0;
  std::vector<int> marker(3, 0);
  for (int y = L.legend_top + 1; y < L.legend_bottom - 1; ++y)
    for (int x = L.legend_left + 1; x < L.legend_right - 1; ++x) {
      const Rgb p = img.at(x, y);
      for (int c = 0; c < 3; ++c) marker[static_cast<std::size_t>(c)] += p == palette(c);
      legend_ink += p.r < 100 && p.g < 100 && p.b < 100;
    }
  CHECK(marker == std::vector<int>(3, marker[0]));  // same marker size for each class
  CHECK(marker[0] > 20);
  CHECK(legend_ink > 3 * 20);
  CHECK(L.legend_right - L.legend_left > text_width("raise-up-both-hands"));
  // Title, tick labels and axis labels leave ink outside the plot area and legend.
  long outside = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      if ((y < L.top - 1 || y > L.bottom || x < L.left - 1) && img.at(x, y) != Rgb{255, 255, 255})
        ++outside;
  CHECK(outside > 500);
}

TEST_CASE("Scatter of a single point or identical points still has a range", "[plot][scatter]") {
  Matrix xy(2, 3);
  xy << 5, 5, 5, -1, -1, -1;
  const ScatterLayout L = scatter_layout(xy, {"a"});
  CHECK(L.x_min < 5);
  CHECK(L.x_max > 5);
  const Image img = scatter(xy, {0, 0, 0}, {"a"});
  CHECK(img.at(static_cast<int>(std::lround(L.px(5))), static_cast<int>(std::lround(L.py(-1)))) ==
        palette(0));
  CHECK(scatter(Matrix(2, 0), {}, {"empty"}).width == 760);
}

TEST_CASE("Scatter errors", "[plot][scatter]") {
  const Matrix xy = Matrix::Random(2, 4);
  CHECK_THROWS_AS(scatter(xy, {0, 1, 0}, {"a", "b"}), ShapeError);
  CHECK_THROWS_AS(scatter(Matrix::Random(3, 4), {0, 1, 0, 1}, {"a", "b"}), ShapeError);
  CHECK_THROWS_AS(scatter(xy, {0, 1, 2, 0}, {"a", "b"}), ValueError);
  CHECK_THROWS_AS(scatter(xy, {0, -1, 0, 0}, {"a", "b"}), ValueError);
  Matrix nan = xy;
  nan(0, 1) = std::nanf("");
  CHECK_THROWS_AS(scatter(nan, {0, 1, 0, 1}, {"a", "b"}), ValueError);
  ScatterOptions tiny;
  tiny.width = 80;
  CHECK_THROWS_AS(scatter(xy, {0, 1, 0, 1}, {"a", "b"}, tiny), ValueError);
}
