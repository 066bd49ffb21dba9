// The one CSV reader of the project's small tables (the pairs of `nmd
// transfer --pairs`, the labels of `nmd train --labels`, the joint map of
// `--joints`): read through the guarded path (core/read_file.hpp), an optional
// UTF-8 byte-order mark dropped, blank lines and '#' comment lines skipped, a
// header line first, cells split at commas and trimmed of spaces, tabs and CR,
// a cell optionally quoted (RFC 4180 within one line: "a,b.bvh" is one cell,
// "" inside quotes a quote), so any file name can be listed.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace nmd::io {

// A table file is a list of names: 64 MiB is hundreds of thousands of rows.
inline constexpr std::uint64_t kMaxCsvBytes = std::uint64_t(64) << 20;

struct CsvRow {
  int line = 0;  // 1-based line in the file
  std::vector<std::string> cells;
};

struct CsvTable {
  std::string path;
  int header_line = 0;              // 0 when the file has no non-comment line
  std::vector<std::string> header;  // the header's cells
  std::vector<CsvRow> rows;         // the lines after the header

  // The header column named `name`, or -1.
  int column(const std::string& name) const;
  // "path:line: ", the prefix of an error about a line.
  std::string where(int line) const;
};

// Throws IoError "path: why" when the file cannot be read, "path:line: why"
// for a quote that does not close or stray text around one.
CsvTable read_csv(const std::string& path, std::uint64_t max_bytes = kMaxCsvBytes);
// The same on text already read; `source` stands for the path in messages.
CsvTable parse_csv(std::string text, const std::string& source);

}  // namespace nmd::io
