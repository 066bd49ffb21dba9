// Reads the pairs CSV of `nmd transfer --pairs` into index rows (the same
// format and the same path rules as that command).
#include "nmd/view/pairs.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "nmd/core/error.hpp"

namespace nmd::view {

namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

}  // namespace

std::vector<IndexRow> read_pairs_csv(const std::string& path, const std::string& out_dir) {
  namespace fs = std::filesystem;
  std::ifstream in(path);
  if (!in) throw IoError(cat(path, ": cannot open the pairs file"));
  const fs::path base = fs::path(path).parent_path();
  std::string line;
  int line_no = 0;
  int ci = -1, si = -1, oi = -1;
  std::vector<IndexRow> rows;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    std::vector<std::string> cells;
    for (std::size_t start = 0;;) {
      const auto comma = line.find(',', start);
      cells.push_back(trim(line.substr(start, comma == std::string::npos ? comma : comma - start)));
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    if (ci < 0) {
      for (int i = 0; i < static_cast<int>(cells.size()); ++i) {
        const std::string& cell = cells[static_cast<std::size_t>(i)];
        if (cell == "content") ci = i;
        if (cell == "style") si = i;
        if (cell == "out") oi = i;
      }
      if (ci < 0 || si < 0 || oi < 0)
        throw IoError(
            cat(path, ":", line_no, ": expected a header with the columns content,style,out"));
      continue;
    }
    const int need = std::max(ci, std::max(si, oi));
    if (static_cast<int>(cells.size()) <= need)
      throw IoError(
          cat(path, ":", line_no, ": expected ", need + 1, " columns, got ", cells.size()));
    const auto input = [&](const std::string& p) {
      return fs::path(p).is_absolute() ? p : (base / p).string();
    };
    IndexRow row;
    row.content = input(cells[static_cast<std::size_t>(ci)]);
    row.style = input(cells[static_cast<std::size_t>(si)]);
    row.result = (fs::path(out_dir) / cells[static_cast<std::size_t>(oi)]).string();
    rows.push_back(std::move(row));
  }
  if (rows.empty()) throw IoError(cat(path, ": no pairs"));
  return rows;
}

}  // namespace nmd::view
