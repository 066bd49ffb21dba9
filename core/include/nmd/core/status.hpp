// The one result type of every call that does not throw: the inference library
// (nmd::infer), the checkpoint reader core (io/safetensors_reader.hpp) and the
// guarded file reader (core/file.hpp). A code and a message, never an exception.
//
// Messages are either static strings (every call of the inference library after
// loading: no allocation) or, for failures found while loading, text built at
// run time and kept in a per-thread buffer until the next such failure on the
// same thread; a caller that keeps a message longer copies it (infer::Model
// keeps its last load error).
#pragma once

#include <string>
#include <utility>

namespace nmd {

enum class Code : int {
  kOk = 0,
  kIoError = 1,          // a file cannot be read
  kFormatError = 2,      // a file is not what it claims (names, shapes, metadata)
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
  // A static message: no allocation.
  static Status failure(Code c, const char* static_message) noexcept { return {c, static_message}; }
  // A message built at run time (load paths only; allocates).
  static Status failure(Code c, std::string message) noexcept {
    std::string& kept = failure_text();
    kept = std::move(message);
    return {c, kept.c_str()};
  }

 private:
  static std::string& failure_text() noexcept {
    thread_local std::string text;
    return text;
  }
};

}  // namespace nmd
