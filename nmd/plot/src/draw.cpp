// Rasterising lines, discs and rectangles: each pixel's coverage is estimated
// from the distance of its centre to the shape (a one-pixel linear ramp at the
// edge), which anti-aliases without supersampling.
#include <algorithm>
#include <cmath>

#include "nmd/plot/image.hpp"

namespace nmd::plot {

namespace {

// Coverage of a pixel whose centre is at distance d from a shape of half-width r.
double coverage(double d, double r) {
  return std::clamp(r + 0.5 - d, 0.0, 1.0);
}

}  // namespace

void draw_line(Image& img, double x0, double y0, double x1, double y1, Rgb c, double thickness) {
  if (!std::isfinite(x0) || !std::isfinite(y0) || !std::isfinite(x1) || !std::isfinite(y1)) return;
  const double r = std::max(thickness, 0.0) / 2;
  const double dx = x1 - x0, dy = y1 - y0, len2 = dx * dx + dy * dy;
  const int xa = std::max(0, static_cast<int>(std::floor(std::min(x0, x1) - r - 1)));
  const int xb = std::min(img.width - 1, static_cast<int>(std::ceil(std::max(x0, x1) + r + 1)));
  const int ya = std::max(0, static_cast<int>(std::floor(std::min(y0, y1) - r - 1)));
  const int yb = std::min(img.height - 1, static_cast<int>(std::ceil(std::max(y0, y1) + r + 1)));
  for (int y = ya; y <= yb; ++y)
    for (int x = xa; x <= xb; ++x) {
      // Distance from the pixel centre to the segment (its nearest point at t).
      const double t =
          len2 > 0 ? std::clamp(((x - x0) * dx + (y - y0) * dy) / len2, 0.0, 1.0) : 0.0;
      const double d = std::hypot(x - (x0 + t * dx), y - (y0 + t * dy));
      img.blend(x, y, c, coverage(d, r));
    }
}

void fill_circle(Image& img, double cx, double cy, double radius, Rgb c) {
  if (!std::isfinite(cx) || !std::isfinite(cy) || !(radius > 0)) return;
  const int xa = std::max(0, static_cast<int>(std::floor(cx - radius - 1)));
  const int xb = std::min(img.width - 1, static_cast<int>(std::ceil(cx + radius + 1)));
  const int ya = std::max(0, static_cast<int>(std::floor(cy - radius - 1)));
  const int yb = std::min(img.height - 1, static_cast<int>(std::ceil(cy + radius + 1)));
  for (int y = ya; y <= yb; ++y)
    for (int x = xa; x <= xb; ++x) img.blend(x, y, c, coverage(std::hypot(x - cx, y - cy), radius));
}

void fill_rect(Image& img, int x0, int y0, int x1, int y1, Rgb c) {
  for (int y = std::max(0, y0); y < std::min(img.height, y1); ++y)
    for (int x = std::max(0, x0); x < std::min(img.width, x1); ++x) img.set(x, y, c);
}

void draw_rect(Image& img, int x0, int y0, int x1, int y1, Rgb c) {
  if (x1 <= x0 || y1 <= y0) return;
  fill_rect(img, x0, y0, x1, y0 + 1, c);
  fill_rect(img, x0, y1 - 1, x1, y1, c);
  fill_rect(img, x0, y0, x0 + 1, y1, c);
  fill_rect(img, x1 - 1, y0, x1, y1, c);
}

}  // namespace nmd::plot
