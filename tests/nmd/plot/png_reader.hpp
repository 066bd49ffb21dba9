// Reads a PNG back (with stb_image, an independent decoder) for the tests.
#pragma once

#include <stb/stb_image.h>

#include <string>

#include "nmd/core/error.hpp"
#include "nmd/plot/image.hpp"

namespace nmd::test {

inline plot::Image read_png(const std::string& path) {
  int w = 0, h = 0, channels = 0;
  unsigned char* data = stbi_load(path.c_str(), &w, &h, &channels, 3);
  if (!data) throw IoError("cannot decode " + path + ": " + stbi_failure_reason());
  plot::Image img(w, h);
  img.rgb.assign(data, data + 3 * static_cast<std::size_t>(w) * h);
  stbi_image_free(data);
  return img;
}

// Pixels that differ from the background.
inline long count_not(const plot::Image& img, plot::Rgb background) {
  long n = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) n += img.at(x, y) != background;
  return n;
}

}  // namespace nmd::test
