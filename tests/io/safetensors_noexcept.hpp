// The entry point of the translation unit built without exceptions and RTTI.
#pragma once

#include <string>
#include <vector>

namespace nmd::test {

// Parses bytes and copies tensor `name` (column-major); returns "" or the error.
std::string noexcept_read_f32(const std::vector<unsigned char>& bytes, const std::string& name,
                              std::vector<float>& out_col_major);

}  // namespace nmd::test
