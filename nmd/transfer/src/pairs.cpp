// The pairs CSV (pairs.hpp).
#include "nmd/transfer/pairs.hpp"

#include <algorithm>
#include <filesystem>

#include "nmd/core/error.hpp"
#include "nmd/core/read_file.hpp"
#include "nmd/core/write_file.hpp"

namespace nmd {
namespace {

namespace fs = std::filesystem;

// A pairs file is a list of paths: 64 MiB is hundreds of thousands of pairs.
constexpr std::uint64_t kMaxPairsBytes = std::uint64_t(64) << 20;

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

// The cells of one line, RFC 4180 quoting within the line: "a,b" is one cell,
// "" inside quotes is one quote; unquoted cells are trimmed, quoted ones kept
// as written. A quote that does not close, or text after a closing quote,
// throws IoError with `where` in front.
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

// A path may not hold a control character: a NUL would cut the name the
// system sees short of the one checked here.
void check_path_text(const std::string& p, const std::string& where) {
  for (const char ch : p)
    if (static_cast<unsigned char>(ch) < 0x20)
      throw IoError(cat(where, "a path with a control character (byte ",
                        static_cast<int>(static_cast<unsigned char>(ch)), ")"));
}

}  // namespace

std::vector<PairFiles> read_pairs_csv(const std::string& path, const std::string& out_dir) {
  std::vector<unsigned char> bytes;
  const Status read = read_file_bytes(path, bytes, kMaxPairsBytes);
  if (!read) throw IoError(cat(path, ": ", read.message));
  return parse_pairs_csv(std::string(bytes.begin(), bytes.end()), path,
                         fs::path(path).parent_path().string(), out_dir);
}

std::vector<PairFiles> parse_pairs_csv(std::string text, const std::string& source,
                                       const std::string& base, const std::string& out_dir) {
  if (text.rfind("\xEF\xBB\xBF", 0) == 0) text.erase(0, 3);  // a byte-order mark
  int ci = -1, si = -1, oi = -1;
  std::vector<PairFiles> pairs;
  std::size_t at = 0;
  for (long line_no = 1; at <= text.size(); ++line_no) {
    std::size_t end = text.find('\n', at);
    if (end == std::string::npos) end = text.size();
    const std::string line = text.substr(at, end - at);
    at = end + 1;
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    const std::string where = cat(source, ":", line_no, ": ");
    const std::vector<std::string> cells = cells_of(line, where);
    if (ci < 0) {
      for (int i = 0; i < static_cast<int>(cells.size()); ++i) {
        const std::string& cell = cells[static_cast<std::size_t>(i)];
        if (cell == "content") ci = i;
        if (cell == "style") si = i;
        if (cell == "out") oi = i;
      }
      if (ci < 0 || si < 0 || oi < 0)
        throw IoError(where + "expected a header with the columns content,style,out");
      continue;
    }
    const int need = std::max(ci, std::max(si, oi));
    if (static_cast<int>(cells.size()) <= need)
      throw IoError(cat(where, "expected ", need + 1, " columns, got ", cells.size()));
    auto input = [&](const std::string& p) {
      if (p.empty()) throw IoError(where + "an empty path");
      check_path_text(p, where);
      return fs::path(p).is_absolute() ? p : (fs::path(base) / p).string();
    };
    PairFiles pair;
    pair.content = input(cells[static_cast<std::size_t>(ci)]);
    pair.style = input(cells[static_cast<std::size_t>(si)]);
    const std::string& out_text = cells[static_cast<std::size_t>(oi)];
    check_path_text(out_text, where);
    const fs::path out(out_text);
    if (out.empty() || out.is_absolute() ||
        std::any_of(out.begin(), out.end(), [](const fs::path& part) { return part == ".."; }))
      throw IoError(cat(where, "the output '", out.string(),
                        "' must be a relative path inside the output folder"));
    pair.out = (fs::path(out_dir) / out).string();
    if (same_file(pair.out, pair.content) || same_file(pair.out, pair.style))
      throw IoError(cat(where, "the output '", pair.out, "' is one of the pair's inputs"));
    pairs.push_back(std::move(pair));
  }
  if (pairs.empty()) throw IoError(cat(source, ": no pairs"));
  return pairs;
}

}  // namespace nmd
