// BVH files: reader and writer. Any hierarchy, End Sites, per-joint channel
// lists of any count and order, CRLF, tabs and odd whitespace. Errors are one
// IoError "file:line: what was expected"; the reader never returns a partial
// result. A joint with position channels takes them as its local translation
// (components without a channel keep the OFFSET value).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "nmd/io/motion.hpp"

namespace nmd::io {

// BVH files larger than this are refused before they are read (set 2's largest
// take is about 2 MB; a 100,000-frame clip of its skeleton is 131 MB).
inline constexpr std::uint64_t kMaxBvhBytes = std::uint64_t(512) << 20;

// Reads (core/read_file.hpp: regular files only) and parses a file; the error
// messages name `path`.
Motion read_bvh(const std::string& path);
// Parses BVH text; `source` names the text in error messages.
Motion parse_bvh(std::string_view text, const std::string& source);

// BVH text with every value in the shortest form that parses back to the same
// double (so parse -> format -> parse is exact).
std::string format_bvh(const Motion& motion);
// Writes atomically (temporary file in the same folder, then rename).
void write_bvh(const std::string& path, const Motion& motion);

}  // namespace nmd::io
