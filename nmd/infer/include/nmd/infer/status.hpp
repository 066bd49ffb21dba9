// The result of every inference call: nmd::Status (core/status.hpp), a code and
// a message, never an exception. Messages of calls after loading are static
// strings (no allocation); a failed load points its message at the text the
// Model keeps (valid until the next load).
#pragma once

#include "nmd/core/status.hpp"

namespace nmd::infer {

using nmd::Code;
using nmd::Status;

}  // namespace nmd::infer
