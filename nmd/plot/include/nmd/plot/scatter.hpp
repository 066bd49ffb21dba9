// 2-D scatter plots of labelled points (the latent PCA figures): axes with
// ticks, points coloured by class, a legend with the class names.
// Dimensions: N points.
#pragma once

#include <string>
#include <vector>

#include "nmd/core/types.hpp"
#include "nmd/plot/image.hpp"

namespace nmd::plot {

struct ScatterOptions {
  std::string title, x_label = "PC1", y_label = "PC2";
  int width = 760, height = 600;
  double point_radius = 2.5;
};

// Where a scatter plot puts things: the plot area in pixels, the data range it
// shows, and the legend box. scatter() draws with exactly this layout.
struct ScatterLayout {
  int left = 0, top = 0, right = 0, bottom = 0;  // plot area [left, right) x [top, bottom)
  double x_min = 0, x_max = 1, y_min = 0, y_max = 1;
  int legend_left = 0, legend_top = 0, legend_right = 0, legend_bottom = 0;

  double px(double x) const { return left + (x - x_min) / (x_max - x_min) * (right - 1 - left); }
  double py(double y) const {
    return bottom - 1 - (y - y_min) / (y_max - y_min) * (bottom - 1 - top);
  }
};
ScatterLayout scatter_layout(const Matrix& xy, const std::vector<std::string>& names,
                             const ScatterOptions& = {});

// xy: 2 x N; label[i] in [0, names.size()). Points are drawn in a fixed
// interleaved order so no class is painted entirely under another. Throws
// nmd::ShapeError on size mismatch, nmd::ValueError for a label out of range,
// a non-finite coordinate or a size too small for the layout.
Image scatter(const Matrix& xy, const std::vector<int>& label,
              const std::vector<std::string>& names, const ScatterOptions& = {});

}  // namespace nmd::plot
