// Tests of the image primitives and the PNG writer: pixels, lines, discs, text,
// stacking, the palette; PNG files read back with stb_image, atomic writes, errors.
#include <catch2/catch.hpp>

#include <filesystem>

#include "io/scratch.hpp"
#include "nmd/plot/image.hpp"
#include "png_reader.hpp"

using namespace nmd;
using namespace nmd::plot;

namespace {
constexpr Rgb kWhite{255, 255, 255};
constexpr Rgb kRed{200, 10, 20};
}  // namespace

TEST_CASE("Image set, at and bounds", "[plot][image]") {
  Image img(4, 3, {1, 2, 3});
  CHECK(img.rgb.size() == 36u);
  CHECK(img.at(3, 2) == Rgb{1, 2, 3});
  img.set(2, 1, kRed);
  CHECK(img.at(2, 1) == kRed);
  CHECK(img.rgb[3 * (1 * 4 + 2)] == 200);  // row-major, 3 bytes a pixel
  img.set(-1, 0, kRed);                    // outside: ignored
  img.set(4, 0, kRed);
  img.set(0, 3, kRed);
  CHECK(test::count_not(img, {1, 2, 3}) == 1);
  CHECK_THROWS_AS(img.at(4, 0), ValueError);
  CHECK_THROWS_AS(Image(-1, 2), ValueError);
}

TEST_CASE("PNG written then read back", "[plot][png]") {
  const std::string dir = test::scratch_dir("plot_png");
  Image img(37, 21);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      img.set(x, y,
              {static_cast<std::uint8_t>(7 * x), static_cast<std::uint8_t>(11 * y),
               static_cast<std::uint8_t>(x * y)});
  const std::string path = dir + "/gradient.png";
  write_png(path, img);
  const Image back = test::read_png(path);
  CHECK(back.width == 37);
  CHECK(back.height == 21);
  CHECK(back.rgb == img.rgb);

  // Atomic: the folder holds the PNG and nothing else (no temporary left behind),
  // and writing again replaces the file.
  img.set(0, 0, kRed);
  write_png(path, img);
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    names.push_back(e.path().filename());
  CHECK(names == std::vector<std::string>{"gradient.png"});
  CHECK(test::read_png(path).at(0, 0) == kRed);
}

TEST_CASE("PNG errors", "[plot][png]") {
  const std::string bad = test::scratch_dir("plot_png_bad") + "/no/such/folder/x.png";
  try {
    write_png(bad, Image(2, 2));
    FAIL("no IoError");
  } catch (const IoError& e) {
    CHECK_THAT(e.what(), Catch::Contains(bad));
  }
  CHECK_THROWS_AS(write_png(bad, Image()), ValueError);
  Image broken(2, 2);
  broken.rgb.pop_back();
  CHECK_THROWS_AS(write_png(bad, broken), ShapeError);
}

TEST_CASE("Lines and discs cover the right pixels", "[plot][image]") {
  Image img(40, 30);
  draw_line(img, 5, 10, 30, 10, kRed, 3.0);  // horizontal, rows 9..11 fully covered
  for (int x = 6; x < 30; ++x) {
    CHECK(img.at(x, 9) == kRed);
    CHECK(img.at(x, 10) == kRed);
    CHECK(img.at(x, 11) == kRed);
    CHECK(img.at(x, 13) == kWhite);
    CHECK(img.at(x, 7) == kWhite);
  }
  CHECK(img.at(35, 10) == kWhite);  // beyond the end

  Image disc(30, 30);
  fill_circle(disc, 15, 15, 5, kRed);
  CHECK(disc.at(15, 15) == kRed);
  CHECK(disc.at(19, 15) == kRed);    // 4 px from the centre: inside
  CHECK(disc.at(15, 22) == kWhite);  // 7 px: outside
  CHECK(disc.at(21, 21) == kWhite);
  // The area is about pi r^2, counting partly covered pixels as half.
  long full = 0, partial = 0;
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 30; ++x)
      (disc.at(x, y) == kRed ? full : partial) += disc.at(x, y) != kWhite;
  CHECK(full + partial / 2.0 == Approx(3.14159 * 25).epsilon(0.1));

  // Drawing partly or wholly outside the image is clipped, not an error.
  draw_line(img, -50, -50, 100, 100, kRed, 2.0);
  fill_circle(img, -100, 5, 3, kRed);
}

TEST_CASE("Text is drawn inside its measured box", "[plot][text]") {
  const std::string s = "PC1 (42%) walk";
  const int w = text_width(s, 2), h = text_height(s, 2);
  CHECK(w == 2 * text_width(s));
  CHECK(w > 2 * 5 * static_cast<int>(s.size()) / 2);
  Image img(w + 20, h + 20);
  draw_text(img, 10, 10, s, kRed, 2);
  long inside = 0, outside = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      if (img.at(x, y) != kWhite)
        (x >= 10 && x < 10 + w && y >= 10 && y < 10 + h ? inside : outside) += 1;
  CHECK(inside > 100);
  CHECK(outside == 0);
  // Different strings, different pixels; unprintable bytes are drawn, not read out of bounds.
  Image a(80, 20), b(80, 20);
  draw_text(a, 0, 0, "abc", kRed);
  draw_text(b, 0, 0, "abd", kRed);
  CHECK(a.rgb != b.rgb);
  draw_text(a, 0, 0, "\t\xc3\xa9\x7f", kRed);

  // Turned text: the box is h wide and w tall.
  Image v(h + 20, w + 20);
  draw_text_vertical(v, 10, 10, s, kRed, 2);
  long v_out = 0, v_in = 0;
  for (int y = 0; y < v.height; ++y)
    for (int x = 0; x < v.width; ++x)
      if (v.at(x, y) != kWhite)
        (x >= 10 && x < 10 + h && y >= 10 && y < 10 + w ? v_in : v_out) += 1;
  CHECK(v_in == inside);
  CHECK(v_out == 0);
}

TEST_CASE("Stacking images", "[plot][image]") {
  const Image a(3, 2, kRed), b(5, 1, {0, 0, 255});
  const Image v = stack_vertical({a, b}, {9, 9, 9});
  CHECK(v.width == 5);
  CHECK(v.height == 3);
  CHECK(v.at(2, 1) == kRed);
  CHECK(v.at(4, 0) == Rgb{9, 9, 9});  // right of the narrower part
  CHECK(v.at(4, 2) == Rgb{0, 0, 255});
  const Image h = stack_horizontal({a, b});
  CHECK(h.width == 8);
  CHECK(h.height == 2);
  CHECK(h.at(3, 0) == Rgb{0, 0, 255});
  CHECK(h.at(3, 1) == kWhite);
  CHECK(stack_vertical({}).width == 0);
}

TEST_CASE("Palette: distinct readable colours, then cycling", "[plot][palette]") {
  CHECK(kPaletteSize >= 12);
  for (int i = 0; i < kPaletteSize; ++i) {
    const Rgb c = palette(i);
    CHECK(c.r + c.g + c.b < 3 * 230);  // visible on white
    for (int k = 0; k < i; ++k) {
      const Rgb d = palette(k);
      CHECK(std::abs(c.r - d.r) + std::abs(c.g - d.g) + std::abs(c.b - d.b) > 40);
    }
  }
  CHECK(palette(kPaletteSize + 3) == palette(3));
  CHECK(palette(-1) == palette(kPaletteSize - 1));
}
