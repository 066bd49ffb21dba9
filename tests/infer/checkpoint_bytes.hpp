// Edits of a safetensors checkpoint in memory, for the load tests: a metadata
// entry added to the header. Standard library only (the no-allocation test's
// Catch2 side includes no Eigen).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace nmd::test {

// The checkpoint with "key": "value" added to its __metadata__ ({} if it has
// none). Tensor offsets are relative to the data area, so the data is unchanged.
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
  header.insert(at + opening.size(), "\"" + key + "\":\"" + value + "\",");
  std::vector<unsigned char> out(8);
  for (int i = 0; i < 8; ++i)
    out[static_cast<std::size_t>(i)] = static_cast<unsigned char>(header.size() >> (8 * i));
  out.insert(out.end(), header.begin(), header.end());
  out.insert(out.end(), data, bytes.end());
  return out;
}

}  // namespace nmd::test
