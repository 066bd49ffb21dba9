// The pairs file of `nmd transfer --pairs` (and `nmd view --index`): CSV with
// a header naming the columns content, style, out in any order, '#' comment
// lines and blank lines skipped, an optional UTF-8 byte-order mark, cells
// optionally quoted (RFC 4180, within one line: "a,b.bvh"; "" is a quote). Inputs
// are relative to the CSV's folder (or absolute); outputs are relative to
// out_dir and must stay inside it.
#pragma once

#include <string>
#include <vector>

namespace nmd {

struct PairFiles {
  std::string content, style, out;
};

// Throws IoError "file:line: what" for a malformed file, an output outside
// out_dir (absolute, or with '..'), an output that is one of the pair's
// inputs, or a file with no pairs.
std::vector<PairFiles> read_pairs_csv(const std::string& path, const std::string& out_dir);

// The same over the file's text (source names it in messages; inputs are
// relative to base): the parser alone, for the fuzzer.
std::vector<PairFiles> parse_pairs_csv(std::string text, const std::string& source,
                                       const std::string& base, const std::string& out_dir);

}  // namespace nmd
