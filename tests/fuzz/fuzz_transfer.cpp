// libFuzzer target of the transfer path: any byte string is parsed as a BVH
// clip and, when accepted, run through the tiny checkpoint (tiny_model.hpp)
// exactly as `nmd transfer` does (load_clip_model, Stylizer: resampling to
// 30 fps, the skeleton check, nmd::infer's windows, the foot lock, back to
// Euler angles). Refusals are nmd::Error with a message; an accepted clip
// gives a clip of its own length with finite values.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string_view>

#include "nmd/core/error.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/transfer/stylizer.hpp"
#include "tiny_model.hpp"

namespace {

const nmd::ClipModel& model() {
  static const std::unique_ptr<nmd::ClipModel> m =
      nmd::load_clip_model_bytes(nmd::fuzz::tiny_checkpoint(), "tiny.safetensors");
  return *m;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  nmd::io::Motion clip;
  try {
    clip = nmd::io::parse_bvh(text, "fuzz.bvh");
  } catch (const nmd::IoError&) {
    return 0;  // fuzz_bvh holds the parser's own rules
  }
  // Long clips only cost time (the work is linear in frames at 30 fps).
  if (clip.num_frames() > 2000 || static_cast<double>(clip.num_frames()) * clip.frame_time > 60)
    return 0;
  nmd::Stylizer stylizer(model());
  nmd::TransferOptions options;
  options.foot_lock = (size & 1) != 0;  // both paths, by the input's parity
  options.hop = 1 + static_cast<nmd::Index>(size % 8);
  nmd::io::Motion out;
  try {
    out = stylizer.transfer(clip, clip, options);
  } catch (const nmd::Error& e) {
    if (e.what()[0] == '\0') __builtin_trap();  // a refusal says why
    return 0;
  }
  if (out.num_frames() != clip.num_frames() || !out.values.allFinite()) __builtin_trap();
  return 0;
}
