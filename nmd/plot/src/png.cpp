// PNG output through stb_image_write (the one translation unit that holds its
// implementation): encoded in memory, then written atomically by nmd::io.
#include <string>
#include <vector>

#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STB_IMAGE_WRITE_STATIC
#include <stb/stb_image_write.h>

#include "nmd/core/error.hpp"
#include "nmd/core/write_file.hpp"
#include "nmd/plot/image.hpp"

namespace nmd::plot {

namespace {

void append_bytes(void* context, void* data, int size) {
  auto* out = static_cast<std::vector<unsigned char>*>(context);
  const auto* bytes = static_cast<const unsigned char*>(data);
  out->insert(out->end(), bytes, bytes + size);
}

}  // namespace

void write_png(const std::string& path, const Image& img) {
  if (img.width <= 0 || img.height <= 0)
    throw ValueError(cat(path, ": cannot write an empty ", img.width, "x", img.height, " image"));
  if (img.rgb.size() != 3 * static_cast<std::size_t>(img.width) * img.height)
    throw ShapeError(cat(path, ": image of ", img.width, "x", img.height, " holds ", img.rgb.size(),
                         " bytes, not 3 per pixel"));
  std::vector<unsigned char> bytes;
  if (!stbi_write_png_to_func(&append_bytes, &bytes, img.width, img.height, 3, img.rgb.data(),
                              3 * img.width))
    throw IoError(cat("cannot write ", path, ": PNG encoding failed"));
  nmd::write_file_atomic(path, bytes.data(), bytes.size());
}

}  // namespace nmd::plot
