// The project's CSV reader (csv.hpp).
#include "nmd/io/csv.hpp"

#include "nmd/core/error.hpp"
#include "nmd/core/read_file.hpp"

namespace nmd::io {
namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

// The cells of one line, RFC 4180 quoting within the line: "a,b" is one cell,
// "" inside quotes is one quote; unquoted cells are trimmed, quoted ones kept
// as written. A quote that does not close, text after a closing quote or a
// quote inside an unquoted cell throws IoError with `where` in front.
std::vector<std::string> cells_of(const std::string& line, const std::string& where) {
  std::vector<std::string> cells;
  std::size_t i = 0;
  for (;;) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    std::string cell;
    if (i < line.size() && line[i] == '"') {
      const std::size_t opened = i++;
      for (;; ++i) {
        if (i >= line.size())
          throw IoError(cat(where, "a quote opened at column ", opened + 1, " does not close"));
        if (line[i] != '"') {
          cell += line[i];
        } else if (i + 1 < line.size() && line[i + 1] == '"') {
          cell += '"';
          ++i;
        } else {
          break;
        }
      }
      ++i;  // past the closing quote
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
      if (i < line.size() && line[i] != ',')
        throw IoError(cat(where, "text after a closing quote at column ", i + 1));
    } else {
      const std::size_t comma = line.find(',', i);
      cell = trim(line.substr(i, comma == std::string::npos ? std::string::npos : comma - i));
      if (cell.find('"') != std::string::npos)
        throw IoError(cat(where, "a quote inside an unquoted cell (quote the whole cell)"));
      i = comma == std::string::npos ? line.size() : comma;
    }
    cells.push_back(std::move(cell));
    if (i >= line.size()) return cells;
    ++i;  // past the comma
  }
}

}  // namespace

int CsvTable::column(const std::string& name) const {
  for (std::size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return static_cast<int>(i);
  return -1;
}

std::string CsvTable::where(int line) const {
  return cat(path, ":", line, ": ");
}

CsvTable read_csv(const std::string& path, std::uint64_t max_bytes) {
  std::vector<unsigned char> bytes;
  const Status read = read_file_bytes(path, bytes, max_bytes);
  if (!read) throw IoError(cat(path, ": ", read.message));
  return parse_csv(std::string(bytes.begin(), bytes.end()), path);
}

CsvTable parse_csv(std::string text, const std::string& source) {
  if (text.rfind("\xEF\xBB\xBF", 0) == 0) text.erase(0, 3);  // a byte-order mark
  CsvTable table;
  table.path = source;
  std::size_t at = 0;
  for (int line_no = 1; at <= text.size(); ++line_no) {
    std::size_t end = text.find('\n', at);
    if (end == std::string::npos) end = text.size();
    const std::string line = text.substr(at, end - at);
    at = end + 1;
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    std::vector<std::string> cells = cells_of(line, table.where(line_no));
    if (table.header_line == 0) {
      table.header_line = line_no;
      table.header = std::move(cells);
    } else {
      table.rows.push_back({line_no, std::move(cells)});
    }
  }
  return table;
}

}  // namespace nmd::io
