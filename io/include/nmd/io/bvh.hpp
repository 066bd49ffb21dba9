// BVH files: reader and writer. Any hierarchy, End Sites, per-joint channel
// lists of any count and order, CRLF, tabs and odd whitespace. Errors are one
// IoError "file:line: what was expected"; the reader never returns a partial
// result. A joint with position channels takes them as its local translation
// (components without a channel keep the OFFSET value).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "nmd/io/motion.hpp"

namespace nmd::io {

// BVH files larger than this are refused before they are read (set 2's largest
// take is about 2 MB; a 100,000-frame clip of its skeleton is 131 MB).
inline constexpr std::uint64_t kMaxBvhBytes = std::uint64_t(512) << 20;
// Hierarchy limits far above any rig (set 2: 22 joints, 6 deep; a full
// Mixamo rig with fingers: 65), so that a crafted file cannot make the
// parser or the writer (one tab per level on every line) take quadratic time
// or memory.
inline constexpr std::size_t kMaxBvhJoints = 4096;
inline constexpr std::size_t kMaxBvhDepth = 256;
// The longest frame time read (1 frame per second): Frame Time 1000 on a
// 2-frame file would otherwise resample to 30,001 frames at 30 fps.
inline constexpr double kMaxBvhFrameTime = 1.0;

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
