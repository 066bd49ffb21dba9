// libFuzzer target of the checkpoint reader: any byte string must parse or be
// rejected with a message, never read out of bounds or crash; accepted files
// must have every tensor readable through the copy helpers.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "nmd/io/safetensors_reader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  nmd::io::SafetensorsView view;
  const nmd::io::Status s = view.parse(data, size);
  // A failure always says what is wrong.
  if (!s.ok() && (s.message == nullptr || s.message[0] == '\0')) __builtin_trap();
  if (!s) return 0;
  std::vector<double> f;
  std::vector<std::int64_t> i;
  for (const nmd::io::TensorInfo& t : view.tensors()) {
    if (t.numel() > (1u << 24)) continue;  // only bytes already in the input count
    f.resize(static_cast<std::size_t>(t.numel()));
    i.resize(f.size());
    (void)view.copy_float(t, f.data(), f.size(), t.shape.size() <= 2);
    (void)view.copy_int(t, i.data(), i.size());
    if (view.find(t.name) != &t) __builtin_trap();  // lookup finds every parsed name
  }
  return 0;
}
