// The RGB8 image, stacking of images, and the categorical palette.
#include <algorithm>
#include <cmath>

#include "nmd/core/error.hpp"
#include "nmd/plot/image.hpp"

namespace nmd::plot {

Image::Image(int w, int h, Rgb background) : width(w), height(h) {
  if (w < 0 || h < 0) throw ValueError(cat("Image: negative size ", w, "x", h));
  rgb.resize(3 * static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  for (std::size_t i = 0; i < rgb.size(); i += 3) {
    rgb[i] = background.r;
    rgb[i + 1] = background.g;
    rgb[i + 2] = background.b;
  }
}

void Image::set(int x, int y, Rgb c) {
  if (!contains(x, y)) return;
  std::uint8_t* p = &rgb[3 * (static_cast<std::size_t>(y) * width + x)];
  p[0] = c.r;
  p[1] = c.g;
  p[2] = c.b;
}

Rgb Image::at(int x, int y) const {
  if (!contains(x, y))
    throw ValueError(cat("Image::at: (", x, ", ", y, ") outside ", width, "x", height));
  const std::uint8_t* p = &rgb[3 * (static_cast<std::size_t>(y) * width + x)];
  return {p[0], p[1], p[2]};
}

void Image::blend(int x, int y, Rgb c, double alpha) {
  if (!contains(x, y) || !(alpha > 0)) return;
  if (alpha >= 1) return set(x, y, c);
  std::uint8_t* p = &rgb[3 * (static_cast<std::size_t>(y) * width + x)];
  const auto mix = [alpha](std::uint8_t under, std::uint8_t over) {
    return static_cast<std::uint8_t>(std::lround(under + alpha * (over - under)));
  };
  p[0] = mix(p[0], c.r);
  p[1] = mix(p[1], c.g);
  p[2] = mix(p[2], c.b);
}

void Image::paste(const Image& src, int x, int y) {
  const int x0 = std::max(0, x), x1 = std::min(width, x + src.width);
  if (x0 >= x1) return;
  for (int row = std::max(0, y); row < std::min(height, y + src.height); ++row) {
    const std::uint8_t* from =
        &src.rgb[3 * (static_cast<std::size_t>(row - y) * src.width + (x0 - x))];
    std::copy(from, from + 3 * (x1 - x0), &rgb[3 * (static_cast<std::size_t>(row) * width + x0)]);
  }
}

Image stack_vertical(const std::vector<Image>& parts, Rgb background) {
  int w = 0, h = 0;
  for (const Image& p : parts) {
    w = std::max(w, p.width);
    h += p.height;
  }
  Image out(w, h, background);
  int y = 0;
  for (const Image& p : parts) {
    out.paste(p, 0, y);
    y += p.height;
  }
  return out;
}

Image stack_horizontal(const std::vector<Image>& parts, Rgb background) {
  int w = 0, h = 0;
  for (const Image& p : parts) {
    w += p.width;
    h = std::max(h, p.height);
  }
  Image out(w, h, background);
  int x = 0;
  for (const Image& p : parts) {
    out.paste(p, x, 0);
    x += p.width;
  }
  return out;
}

Rgb palette(int i) {
  // matplotlib's tab10 followed by four darker tones from tab20b/tab20c: all
  // readable on white, neighbours well apart in hue or lightness.
  static constexpr Rgb kColours[kPaletteSize] = {
      {31, 119, 180}, {255, 127, 14},  {44, 160, 44},   {214, 39, 40},  {148, 103, 189},
      {140, 86, 75},  {227, 119, 194}, {127, 127, 127}, {188, 189, 34}, {23, 190, 207},
      {57, 59, 121},  {99, 121, 57},   {140, 109, 49},  {132, 60, 57}};
  const int k = ((i % kPaletteSize) + kPaletteSize) % kPaletteSize;
  return kColours[k];
}

}  // namespace nmd::plot
