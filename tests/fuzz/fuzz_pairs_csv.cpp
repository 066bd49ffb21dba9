// libFuzzer target of the --pairs CSV parser (nmd/transfer/pairs.hpp): any
// byte string is a list of pairs or one IoError "fuzz.csv..."; an accepted
// output is always inside the output folder and never one of its inputs.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>

#include "nmd/core/error.hpp"
#include "nmd/transfer/pairs.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<nmd::PairFiles> pairs;
  try {
    pairs = nmd::parse_pairs_csv(text, "fuzz.csv", "in", "results");
  } catch (const nmd::IoError& e) {
    if (std::strncmp(e.what(), "fuzz.csv", 8) != 0) __builtin_trap();  // names the file
    return 0;
  }
  if (pairs.empty()) __builtin_trap();  // "no pairs" is an error
  for (const nmd::PairFiles& p : pairs) {
    const std::filesystem::path out(p.out);
    auto part = out.begin();
    if (part == out.end() || *part != "results") __builtin_trap();  // under the folder
    for (; part != out.end(); ++part)
      if (*part == "..") __builtin_trap();  // and never above it
    for (const std::string* s : {&p.content, &p.style, &p.out})
      for (const char ch : *s)
        if (static_cast<unsigned char>(ch) < 0x20) __builtin_trap();  // no control bytes
    if (p.out == p.content || p.out == p.style) __builtin_trap();
  }
  return 0;
}
