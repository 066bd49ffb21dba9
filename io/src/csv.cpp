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

std::vector<std::string> cells_of(const std::string& line) {
  std::vector<std::string> cells;
  for (std::size_t start = 0;;) {
    const auto comma = line.find(',', start);
    cells.push_back(trim(line.substr(start, comma == std::string::npos ? comma : comma - start)));
    if (comma == std::string::npos) return cells;
    start = comma + 1;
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
    if (table.header_line == 0) {
      table.header_line = line_no;
      table.header = cells_of(line);
    } else {
      table.rows.push_back({line_no, cells_of(line)});
    }
  }
  return table;
}

}  // namespace nmd::io
