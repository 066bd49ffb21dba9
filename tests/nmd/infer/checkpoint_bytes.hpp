// Edits of a safetensors checkpoint in memory, for the load tests: a metadata
// entry set in the header. Standard library only (the no-allocation test's
// Catch2 side includes no Eigen).
#pragma once

#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

namespace nmd::test {

// The checkpoint with "key": "value" in its __metadata__, replacing the key's
// value or adding the key ({} if it has none). Tensor offsets are relative to the data area, so the
// data is unchanged.
inline std::vector<unsigned char> with_metadata(const std::vector<unsigned char>& bytes,
                                                const std::string& key, const std::string& value) {
  if (bytes.size() < 8) return {};
  std::uint64_t len = 0;
  for (int i = 7; i >= 0; --i) len = (len << 8) | bytes[static_cast<std::size_t>(i)];
  if (len > bytes.size() - 8) return {};
  const auto data = bytes.begin() + 8 + static_cast<std::ptrdiff_t>(len);
  std::string header(bytes.begin() + 8, data);
  const std::string opening = "\"__metadata__\":{";
  const std::size_t at = header.find(opening);
  if (at == std::string::npos) return {};
  // Replace the key's value when the file has it (e.g. config.content_segments
  // in a model trained with segments), else add the key.
  const std::string quoted = "\"" + key + "\":\"";
  const std::size_t existing = header.find(quoted);
  if (existing != std::string::npos) {
    const std::size_t from = existing + quoted.size();
    const std::size_t to = header.find('"', from);
    if (to == std::string::npos) return {};
    header.replace(from, to - from, value);
  } else {
    header.insert(at + opening.size(), quoted + value + "\",");
  }
  std::vector<unsigned char> out(8);
  for (int i = 0; i < 8; ++i)
    out[static_cast<std::size_t>(i)] = static_cast<unsigned char>(header.size() >> (8 * i));
  out.insert(out.end(), header.begin(), header.end());
  out.insert(out.end(), data, bytes.end());
  return out;
}

// The checkpoint with every occurrence of `from` in its header replaced by
// `to` of the same length (e.g. "\"rig." -> "\"xrg.", which hides the rig
// from the reader, as in a checkpoint written before it); {} on a length
// mismatch. Same header length, so the data and its offsets are unchanged.
inline std::vector<unsigned char> with_header_renamed(const std::vector<unsigned char>& bytes,
                                                      const std::string& from,
                                                      const std::string& to) {
  if (bytes.size() < 8 || from.size() != to.size() || from.empty()) return {};
  std::uint64_t len = 0;
  for (int i = 7; i >= 0; --i) len = (len << 8) | bytes[static_cast<std::size_t>(i)];
  if (len > bytes.size() - 8) return {};
  std::vector<unsigned char> out = bytes;
  std::string header(bytes.begin() + 8, bytes.begin() + 8 + static_cast<std::ptrdiff_t>(len));
  for (std::size_t at = header.find(from); at != std::string::npos; at = header.find(from, at))
    header.replace(at, from.size(), to);
  std::copy(header.begin(), header.end(), out.begin() + 8);
  return out;
}

}  // namespace nmd::test
