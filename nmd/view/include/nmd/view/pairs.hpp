// The pairs CSV of `nmd transfer --pairs` (header naming the columns content,
// style, out in any order; '#' comments; inputs relative to the CSV's folder,
// outputs inside out_dir) read as rows of an index page.
#pragma once

#include <string>
#include <vector>

#include "nmd/view/page.hpp"

namespace nmd::view {

// Throws IoError "file:line: ..." for a malformed file, or one with no pairs.
std::vector<IndexRow> read_pairs_csv(const std::string& path, const std::string& out_dir);

}  // namespace nmd::view
