// The result of every inference call: a code and a message, never an exception.
// Messages of calls after loading are static strings (no allocation); a failed
// load points its message at the text the Model keeps (valid until the next load).
#pragma once

namespace nmd::infer {

enum class Code : int {
  kOk = 0,
  kIoError = 1,          // the checkpoint file cannot be read
  kFormatError = 2,      // the checkpoint is not a valid NMD model (names, shapes, metadata)
  kInvalidArgument = 3,  // a null pointer, a frame count < 1, an option out of range
  kNotReady = 4,         // the model or session is not loaded / initialised
  kNumericError = 5,     // a non-finite input, or a style code of (near) zero length
};

struct Status {
  Code code = Code::kOk;
  const char* message = "ok";

  bool ok() const noexcept { return code == Code::kOk; }
  explicit operator bool() const noexcept { return ok(); }

  static Status success() noexcept { return {}; }
  static Status failure(Code c, const char* msg) noexcept { return {c, msg}; }
};

}  // namespace nmd::infer
