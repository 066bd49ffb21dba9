// Built with -fno-exceptions -fno-rtti (see tests/io/CMakeLists.txt): proves the
// checkpoint reader core compiles as an embedding game engine would build it,
// and gives the tests a reader that cannot throw.
#include "io/safetensors_noexcept.hpp"

#include "nmd/io/safetensors_reader.hpp"

namespace nmd::test {

std::string noexcept_read_f32(const std::vector<unsigned char>& bytes, const std::string& name,
                              std::vector<float>& out_col_major) {
  nmd::io::SafetensorsView view;
  nmd::io::Status s = view.parse(bytes.data(), bytes.size());
  if (!s) return s.message;
  const nmd::io::TensorInfo* t = view.find(name);
  if (!t) return "missing tensor '" + name + "'";
  out_col_major.assign(static_cast<std::size_t>(t->numel()), 0.0f);
  s = view.copy_float(*t, out_col_major.data(), out_col_major.size(), true);
  return s ? std::string() : s.message;
}

}  // namespace nmd::test
