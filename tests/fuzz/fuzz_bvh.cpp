// libFuzzer target of the BVH reader: any byte string parses or is rejected
// with one IoError "source:line: ..." (any other exception escapes and is
// reported as a crash); an accepted file formats and parses back identically,
// and forward kinematics runs on it.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

#include "nmd/core/error.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/kinematics.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  nmd::io::Motion m;
  try {
    m = nmd::io::parse_bvh(text, "fuzz.bvh");
  } catch (const nmd::IoError& e) {
    if (std::strncmp(e.what(), "fuzz.bvh:", 9) != 0)
      __builtin_trap();  // every message names the input
    return 0;
  }
  const std::string out = nmd::io::format_bvh(m);
  const nmd::io::Motion back = nmd::io::parse_bvh(out, "formatted");
  if (back.skeleton != m.skeleton || back.frame_time != m.frame_time ||
      back.values.rows() != m.values.rows() || back.values.cols() != m.values.cols() ||
      !(back.values.array() == m.values.array()).all())
    __builtin_trap();
  if (nmd::io::format_bvh(back) != out) __builtin_trap();
  if (m.num_frames() <= 64) (void)nmd::io::forward_kinematics(m);
  return 0;
}
