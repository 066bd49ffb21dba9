// Text from stb_easy_font: the font is made of axis-aligned quads in units of
// one font pixel, which we fill as scale x scale blocks (no anti-aliasing needed).
#include <algorithm>
#include <cmath>
#include <vector>

#include <stb/stb_easy_font.h>

#include "nmd/plot/image.hpp"

namespace nmd::plot {

namespace {

// A quad of the font in font pixels: [x0, x1) x [y0, y1) from the text's top-left.
struct Quad {
  int x0, y0, x1, y1;
};

// stb_easy_font indexes its glyph table with (c - 32) unchecked: anything
// outside printable ASCII (tabs, UTF-8 bytes) would read out of bounds, so it
// becomes '?'.
std::vector<char> printable(const std::string& text) {
  std::vector<char> out(text.begin(), text.end());
  for (char& c : out)
    if (c != '\n' && (c < 32 || c > 126)) c = '?';
  out.push_back('\0');
  return out;
}

std::vector<Quad> text_quads(const std::string& text) {
  std::vector<char> chars = printable(text);
  // A vertex is x, y, z (float) and a colour (4 bytes): 16 bytes, 64 per quad.
  // The densest glyphs take about 20 quads; 40 per character never truncates.
  std::vector<unsigned char> vertices(64 * 40 * chars.size());
  const int n = stb_easy_font_print(0, 0, chars.data(), nullptr, vertices.data(),
                                    static_cast<int>(vertices.size()));
  std::vector<Quad> quads;
  quads.reserve(static_cast<std::size_t>(n));
  for (int q = 0; q < n; ++q) {
    float xs[4], ys[4];
    for (int v = 0; v < 4; ++v) {
      const unsigned char* vertex = &vertices[static_cast<std::size_t>(64 * q + 16 * v)];
      std::copy(vertex, vertex + sizeof(float), reinterpret_cast<unsigned char*>(&xs[v]));
      std::copy(vertex + sizeof(float), vertex + 2 * sizeof(float),
                reinterpret_cast<unsigned char*>(&ys[v]));
    }
    quads.push_back({static_cast<int>(std::lround(*std::min_element(xs, xs + 4))),
                     static_cast<int>(std::lround(*std::min_element(ys, ys + 4))),
                     static_cast<int>(std::lround(*std::max_element(xs, xs + 4))),
                     static_cast<int>(std::lround(*std::max_element(ys, ys + 4)))});
  }
  return quads;
}

}  // namespace

void draw_text(Image& img, int x, int y, const std::string& text, Rgb c, int scale) {
  scale = std::max(scale, 1);
  for (const Quad& q : text_quads(text))
    fill_rect(img, x + q.x0 * scale, y + q.y0 * scale, x + q.x1 * scale, y + q.y1 * scale, c);
}

void draw_text_vertical(Image& img, int x, int y, const std::string& text, Rgb c, int scale) {
  scale = std::max(scale, 1);
  // Turning counter-clockwise maps font (u, v) to (v, width - u): the text's
  // first character ends up at the bottom.
  const int w = text_width(text, scale);
  for (const Quad& q : text_quads(text))
    fill_rect(img, x + q.y0 * scale, y + w - q.x1 * scale, x + q.y1 * scale, y + w - q.x0 * scale,
              c);
}

int text_width(const std::string& text, int scale) {
  std::vector<char> chars = printable(text);
  return stb_easy_font_width(chars.data()) * std::max(scale, 1);
}

int text_height(const std::string& text, int scale) {
  std::vector<char> chars = printable(text);
  return stb_easy_font_height(chars.data()) * std::max(scale, 1);
}

}  // namespace nmd::plot
