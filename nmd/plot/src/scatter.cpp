// Scatter plots: the layout (plot area, data range, legend box), axes with
// "nice" ticks (1, 2 or 5 times a power of ten), points, legend.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>

#include "axes.hpp"
#include "nmd/core/error.hpp"
#include "nmd/plot/scatter.hpp"

namespace nmd::plot {

using namespace axes;

namespace {

int title_height(const ScatterOptions& opt) {
  return opt.title.empty() ? 0 : text_height(opt.title, 2) + 8;
}

}  // namespace

ScatterLayout scatter_layout(const Matrix& xy, const std::vector<std::string>& names,
                             const ScatterOptions& opt) {
  if (xy.rows() != 2) throw ShapeError(cat("scatter: xy must be 2 x N, is ", shape_str(xy)));
  if (!xy.allFinite()) throw ValueError("scatter: xy holds a NaN or infinity");
  ScatterLayout L;
  padded_range(xy.row(0), L.x_min, L.x_max);
  padded_range(xy.row(1), L.y_min, L.y_max);

  int legend_width = 0;
  for (const std::string& n : names) legend_width = std::max(legend_width, text_width(n));
  legend_width += 34;  // marker, gaps, border
  L.legend_right = opt.width - kMargin;
  L.legend_left = L.legend_right - legend_width;
  L.top = kMargin + title_height(opt);
  L.legend_top = L.top;
  L.legend_bottom = L.legend_top + 8 + kLegendRow * static_cast<int>(names.size());

  // Left: the turned y label, the widest tick label, the tick marks.
  int tick_width = 0;
  const double ys = tick_step(L.y_min, L.y_max);
  for (double t : ticks(L.y_min, L.y_max, ys))
    tick_width = std::max(tick_width, text_width(tick_label(t, ys)));
  L.left = kMargin + 12 + 8 + tick_width + kTickLength + 4;
  L.right = L.legend_left - 16;
  L.bottom = opt.height - kMargin - 12 - 8 - 12 - kTickLength;  // x label, tick labels, ticks
  if (L.right - L.left < 40 || L.bottom - L.top < 40)
    throw ValueError(cat("scatter: a ", opt.width, "x", opt.height,
                         " figure leaves no room for the plot area with this legend"));
  return L;
}

Image scatter(const Matrix& xy, const std::vector<int>& label,
              const std::vector<std::string>& names, const ScatterOptions& opt) {
  if (static_cast<Index>(label.size()) != xy.cols())
    throw ShapeError(cat("scatter: ", label.size(), " labels for xy of ", shape_str(xy)));
  for (std::size_t i = 0; i < label.size(); ++i)
    if (label[i] < 0 || label[i] >= static_cast<int>(names.size()))
      throw ValueError(
          cat("scatter: label[", i, "] = ", label[i], " outside [0, ", names.size(), ")"));
  const ScatterLayout L = scatter_layout(xy, names, opt);
  Image img(opt.width, opt.height);

  if (!opt.title.empty())
    draw_text(img, (opt.width - text_width(opt.title, 2)) / 2, kMargin, opt.title, kInk, 2);

  // Grid and ticks first, so points lie on top.
  const double xs = tick_step(L.x_min, L.x_max), ys = tick_step(L.y_min, L.y_max);
  for (double t : ticks(L.x_min, L.x_max, xs)) {
    const int x = static_cast<int>(std::lround(L.px(t)));
    fill_rect(img, x, L.top, x + 1, L.bottom, kGrid);
    fill_rect(img, x, L.bottom, x + 1, L.bottom + kTickLength, kFrame);
    const std::string s = tick_label(t, xs);
    draw_text(img, x - text_width(s) / 2, L.bottom + kTickLength + 3, s, kInk);
  }
  for (double t : ticks(L.y_min, L.y_max, ys)) {
    const int y = static_cast<int>(std::lround(L.py(t)));
    fill_rect(img, L.left, y, L.right, y + 1, kGrid);
    fill_rect(img, L.left - kTickLength, y, L.left, y + 1, kFrame);
    const std::string s = tick_label(t, ys);
    draw_text(img, L.left - kTickLength - 3 - text_width(s), y - 4, s, kInk);
  }
  draw_rect(img, L.left - 1, L.top - 1, L.right + 1, L.bottom + 1, kFrame);
  draw_text(img, (L.left + L.right - text_width(opt.x_label)) / 2, opt.height - kMargin - 10,
            opt.x_label, kInk);
  draw_text_vertical(img, kMargin, (L.top + L.bottom - text_width(opt.y_label)) / 2, opt.y_label,
                     kInk);

  // Interleave the classes: a point's key is its rank within its class over the
  // class size, so every class is spread through the drawing order.
  std::vector<int> count(names.size(), 0), rank(label.size());
  for (std::size_t i = 0; i < label.size(); ++i)
    rank[i] = count[static_cast<std::size_t>(label[i])]++;
  std::vector<std::size_t> order(label.size());
  std::iota(order.begin(), order.end(), 0);
  const auto key = [&](std::size_t i) {
    return (rank[i] + 0.5) / count[static_cast<std::size_t>(label[i])];
  };
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return key(a) < key(b); });
  for (std::size_t i : order)
    fill_circle(img, L.px(xy(0, static_cast<Index>(i))), L.py(xy(1, static_cast<Index>(i))),
                opt.point_radius, palette(label[i]));

  fill_rect(img, L.legend_left, L.legend_top, L.legend_right, L.legend_bottom, {255, 255, 255});
  draw_rect(img, L.legend_left, L.legend_top, L.legend_right, L.legend_bottom, kFrame);
  for (std::size_t c = 0; c < names.size(); ++c) {
    const int y = L.legend_top + 4 + kLegendRow * static_cast<int>(c) + kLegendRow / 2;
    fill_circle(img, L.legend_left + 12, y, 4.5, palette(static_cast<int>(c)));
    draw_text(img, L.legend_left + 24, y - 4, names[c], kInk);
  }
  return img;
}

}  // namespace nmd::plot
