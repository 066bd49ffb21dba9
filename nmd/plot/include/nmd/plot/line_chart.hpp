// Line charts of values over time (the foot height of a walk, content against
// output): one polyline per series, shaded bands where a series' flag is set
// (the frames a foot is planted), a legend with the series names.
// Dimensions: N samples per series.
#pragma once

#include <string>
#include <vector>

#include "nmd/plot/image.hpp"

namespace nmd::plot {

struct LineSeries {
  std::string name;
  std::vector<double> x, y;  // N samples each, x increasing
  int colour = 0;            // palette index
  double thickness = 1.5;
  // Optional, N entries: the samples drawn as a light band of the series'
  // colour under the curves (e.g. contact frames). Empty: no band.
  std::vector<unsigned char> band;
};

struct LineChartOptions {
  std::string title, x_label = "time (s)", y_label;
  int width = 900, height = 320;
};

// Throws nmd::ShapeError when a series' x, y (and band) differ in length,
// nmd::ValueError for no series, an empty series, a non-finite value or a
// size too small for the layout.
Image line_chart(const std::vector<LineSeries>& series, const LineChartOptions& = {});

}  // namespace nmd::plot
