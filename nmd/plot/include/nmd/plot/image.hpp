// RGB8 images and the drawing primitives the figures are made of: anti-aliased
// lines and discs, stb_easy_font text, stacking, a categorical palette, PNG output.
// Coordinates are pixels, (0,0) the top-left corner, x to the right, y down.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace nmd::plot {

struct Rgb {
  std::uint8_t r, g, b;
};
inline bool operator==(Rgb a, Rgb b) {
  return a.r == b.r && a.g == b.g && a.b == b.b;
}
inline bool operator!=(Rgb a, Rgb b) {
  return !(a == b);
}

struct Image {  // row-major RGB8, (0,0) top-left
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  // 3 * width * height

  Image() = default;
  // Throws nmd::ValueError for a negative size.
  Image(int w, int h, Rgb background = {255, 255, 255});
  void set(int x, int y, Rgb c);  // ignores pixels outside
  Rgb at(int x, int y) const;     // throws nmd::ValueError outside
  bool contains(int x, int y) const { return x >= 0 && y >= 0 && x < width && y < height; }
  // Mixes c into the pixel with weight alpha in [0, 1] (ignores pixels outside).
  void blend(int x, int y, Rgb c, double alpha);
  // Copies src with its top-left corner at (x, y), clipped to this image.
  void paste(const Image& src, int x, int y);
};

// A segment of the given thickness, with an anti-aliased edge.
void draw_line(Image&, double x0, double y0, double x1, double y1, Rgb, double thickness = 1.0);
// A disc with an anti-aliased edge; pixels whose centre is within radius - 0.5 get c exactly.
void fill_circle(Image&, double cx, double cy, double radius, Rgb);
// An axis-aligned filled rectangle [x0, x1) x [y0, y1).
void fill_rect(Image&, int x0, int y0, int x1, int y1, Rgb);
// The outline of [x0, x1) x [y0, y1), one pixel wide.
void draw_rect(Image&, int x0, int y0, int x1, int y1, Rgb);

// stb_easy_font text with its top-left corner at (x, y); every font pixel is a
// scale x scale block. '\n' starts a new line.
void draw_text(Image&, int x, int y, const std::string& text, Rgb, int scale = 1);
// The same text turned 90 degrees counter-clockwise (reads bottom to top, for a
// y axis label); (x, y) is the top-left corner of the turned text's box.
void draw_text_vertical(Image&, int x, int y, const std::string& text, Rgb, int scale = 1);
int text_width(const std::string& text, int scale = 1);
int text_height(const std::string& text, int scale = 1);

// Parts one under the other (left-aligned) / side by side (top-aligned); the
// uncovered area is background.
Image stack_vertical(const std::vector<Image>& parts, Rgb background = {255, 255, 255});
Image stack_horizontal(const std::vector<Image>& parts, Rgb background = {255, 255, 255});

// Categorical palette of well-separated colours, all dark enough to read on
// white (kPaletteSize distinct, then cycling; negative i counts from the end).
constexpr int kPaletteSize = 14;
Rgb palette(int i);

// Writes a PNG atomically (temporary file in the same folder, then rename);
// throws nmd::IoError naming the path, nmd::ValueError for an empty image and
// nmd::ShapeError when rgb does not hold 3 * width * height bytes.
void write_png(const std::string& path, const Image&);

}  // namespace nmd::plot
