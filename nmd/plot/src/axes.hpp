// The axes every chart shares (scatter plots, line charts): colours and sizes,
// the padded data range, "nice" ticks (1, 2 or 5 times a power of ten) and
// their labels. Internal to nmd::plot.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "nmd/core/types.hpp"
#include "nmd/plot/image.hpp"

namespace nmd::plot::axes {

inline constexpr Rgb kInk{30, 30, 30};
inline constexpr Rgb kGrid{232, 232, 232};
inline constexpr Rgb kFrame{90, 90, 90};
inline constexpr int kMargin = 12;  // around the whole figure
inline constexpr int kTickLength = 5;
inline constexpr int kLegendRow = 16;     // pixels per legend entry
inline constexpr double kPadding = 0.05;  // share of the data span left free on each side

// The [lo, hi] a set of values is shown over: its range widened by kPadding,
// or a unit range around a single value.
inline void padded_range(const Eigen::Ref<const RowVector>& v, double& lo, double& hi) {
  if (v.size() == 0) {
    lo = 0, hi = 1;
    return;
  }
  lo = v.minCoeff(), hi = v.maxCoeff();
  const double span = hi - lo;
  const double pad = span > 0 ? kPadding * span : std::max(0.5, 0.5 * std::abs(lo));
  lo -= pad, hi += pad;
}

inline double tick_step(double lo, double hi) {
  const double raw = (hi - lo) / 5;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  const double norm = raw / magnitude;
  return (norm < 1.5 ? 1 : norm < 3 ? 2 : norm < 7 ? 5 : 10) * magnitude;
}

inline std::vector<double> ticks(double lo, double hi, double step) {
  std::vector<double> out;
  for (double k = std::ceil(lo / step); k * step <= hi; ++k) out.push_back(k * step);
  return out;
}

inline std::string tick_label(double value, double step) {
  const int decimals = std::max(0, -static_cast<int>(std::floor(std::log10(step) + 1e-9)));
  if (std::abs(value) < 1e-6 * step) value = 0;  // no "-0"
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, value);
  return buf;
}

}  // namespace nmd::plot::axes
