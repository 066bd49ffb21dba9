// Line charts: the shared axes (axes.hpp), bands, polylines, legend.
#include "nmd/plot/line_chart.hpp"

#include <algorithm>
#include <cmath>

#include "axes.hpp"
#include "nmd/core/error.hpp"

namespace nmd::plot {

using namespace axes;

namespace {

// c mixed towards white: the band colour of a series.
Rgb light(Rgb c, double keep) {
  auto mix = [keep](std::uint8_t v) {
    return static_cast<std::uint8_t>(std::lround(255.0 - keep * (255.0 - v)));
  };
  return {mix(c.r), mix(c.g), mix(c.b)};
}

}  // namespace

Image line_chart(const std::vector<LineSeries>& series, const LineChartOptions& opt) {
  if (series.empty()) throw ValueError("line_chart: no series");
  std::vector<double> xs, ys;
  for (const LineSeries& s : series) {
    if (s.x.size() != s.y.size() || (!s.band.empty() && s.band.size() != s.x.size()))
      throw ShapeError(cat("line_chart: series '", s.name, "' has ", s.x.size(), " x, ", s.y.size(),
                           " y and ", s.band.size(), " band entries"));
    if (s.x.empty()) throw ValueError(cat("line_chart: series '", s.name, "' is empty"));
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i]))
        throw ValueError(cat("line_chart: series '", s.name, "' has a non-finite value"));
      xs.push_back(s.x[i]), ys.push_back(s.y[i]);
    }
  }
  double x_min, x_max, y_min, y_max;
  x_min = *std::min_element(xs.begin(), xs.end());
  x_max = *std::max_element(xs.begin(), xs.end());
  if (!(x_max > x_min)) x_max = x_min + 1;
  {
    RowVector y(static_cast<Index>(ys.size()));
    for (std::size_t i = 0; i < ys.size(); ++i)
      y[static_cast<Index>(i)] = static_cast<Scalar>(ys[i]);
    padded_range(y, y_min, y_max);
  }

  const int title_h = opt.title.empty() ? 0 : text_height(opt.title, 2) + 8;
  int legend_width = 0;
  for (const LineSeries& s : series) legend_width = std::max(legend_width, text_width(s.name));
  legend_width += 40;
  const double y_step = tick_step(y_min, y_max), x_step = tick_step(x_min, x_max);
  int tick_width = 0;
  for (double t : ticks(y_min, y_max, y_step))
    tick_width = std::max(tick_width, text_width(tick_label(t, y_step)));
  const int left = kMargin + 12 + 8 + tick_width + kTickLength + 4;
  const int right = opt.width - kMargin - legend_width - 16;
  const int top = kMargin + title_h;
  const int bottom = opt.height - kMargin - 12 - 8 - 12 - kTickLength;
  if (right - left < 40 || bottom - top < 40)
    throw ValueError(cat("line_chart: a ", opt.width, "x", opt.height,
                         " figure leaves no room for the plot area"));
  auto px = [&](double x) { return left + (x - x_min) / (x_max - x_min) * (right - 1 - left); };
  auto py = [&](double y) {
    return bottom - 1 - (y - y_min) / (y_max - y_min) * (bottom - 1 - top);
  };

  Image img(opt.width, opt.height);
  if (!opt.title.empty())
    draw_text(img, (opt.width - text_width(opt.title, 2)) / 2, kMargin, opt.title, kInk, 2);
  // Bands first: each series' flagged samples as a column of its light colour,
  // series stacked in horizontal stripes so overlapping bands stay visible.
  const int stripes = static_cast<int>(series.size());
  for (int k = 0; k < stripes; ++k) {
    const LineSeries& s = series[static_cast<std::size_t>(k)];
    if (s.band.empty()) continue;
    const int y0 = top + (bottom - top) * k / stripes,
              y1 = top + (bottom - top) * (k + 1) / stripes;
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!s.band[i]) continue;
      // Half the mean sample spacing on either side of the sample.
      const double half =
          s.x.size() > 1 ? 0.5 * (s.x.back() - s.x.front()) / double(s.x.size() - 1) : 0.5;
      const int a = static_cast<int>(std::floor(px(s.x[i] - half)));
      const int b = static_cast<int>(std::ceil(px(s.x[i] + half)));
      fill_rect(img, std::max(a, left), y0, std::min(b, right), y1, light(palette(s.colour), 0.18));
    }
  }
  for (double t : ticks(x_min, x_max, x_step)) {
    const int x = static_cast<int>(std::lround(px(t)));
    fill_rect(img, x, bottom, x + 1, bottom + kTickLength, kFrame);
    const std::string label = tick_label(t, x_step);
    draw_text(img, x - text_width(label) / 2, bottom + kTickLength + 3, label, kInk);
  }
  for (double t : ticks(y_min, y_max, y_step)) {
    const int y = static_cast<int>(std::lround(py(t)));
    fill_rect(img, left, y, right, y + 1, kGrid);
    fill_rect(img, left - kTickLength, y, left, y + 1, kFrame);
    const std::string label = tick_label(t, y_step);
    draw_text(img, left - kTickLength - 3 - text_width(label), y - 4, label, kInk);
  }
  draw_rect(img, left - 1, top - 1, right + 1, bottom + 1, kFrame);
  draw_text(img, (left + right - text_width(opt.x_label)) / 2, opt.height - kMargin - 10,
            opt.x_label, kInk);
  draw_text_vertical(img, kMargin, (top + bottom - text_width(opt.y_label)) / 2, opt.y_label, kInk);
  for (const LineSeries& s : series)
    for (std::size_t i = 1; i < s.x.size(); ++i)
      draw_line(img, px(s.x[i - 1]), py(s.y[i - 1]), px(s.x[i]), py(s.y[i]), palette(s.colour),
                s.thickness);

  const int legend_left = opt.width - kMargin - legend_width, legend_right = opt.width - kMargin;
  const int legend_bottom = top + 8 + kLegendRow * stripes;
  draw_rect(img, legend_left, top, legend_right, legend_bottom, kFrame);
  for (int k = 0; k < stripes; ++k) {
    const LineSeries& s = series[static_cast<std::size_t>(k)];
    const int y = top + 4 + kLegendRow * k + kLegendRow / 2;
    draw_line(img, legend_left + 6, y, legend_left + 24, y, palette(s.colour), 2.0);
    draw_text(img, legend_left + 30, y - 4, s.name, kInk);
  }
  return img;
}

}  // namespace nmd::plot
