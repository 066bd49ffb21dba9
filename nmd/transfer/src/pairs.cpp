// The pairs CSV (pairs.hpp), read by the project's one CSV reader (io/csv.hpp).
#include "nmd/transfer/pairs.hpp"

#include <algorithm>
#include <filesystem>

#include "nmd/core/error.hpp"
#include "nmd/core/write_file.hpp"
#include "nmd/io/csv.hpp"

namespace nmd {
namespace {

namespace fs = std::filesystem;

// A path may not hold a control character: a NUL would cut the name the
// system sees short of the one checked here.
void check_path_text(const std::string& p, const std::string& where) {
  for (const char ch : p)
    if (static_cast<unsigned char>(ch) < 0x20)
      throw IoError(cat(where, "a path with a control character (byte ",
                        static_cast<int>(static_cast<unsigned char>(ch)), ")"));
}

std::vector<PairFiles> pairs_of(const io::CsvTable& table, const std::string& base,
                                const std::string& out_dir) {
  const int ci = table.column("content"), si = table.column("style"), oi = table.column("out");
  if (ci < 0 || si < 0 || oi < 0) {
    if (table.header_line == 0) throw IoError(cat(table.path, ": no pairs"));
    throw IoError(table.where(table.header_line) +
                  "expected a header with the columns content,style,out");
  }
  std::vector<PairFiles> pairs;
  for (const io::CsvRow& row : table.rows) {
    const std::vector<std::string>& cells = row.cells;
    const std::string where = table.where(row.line);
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
  if (pairs.empty()) throw IoError(cat(table.path, ": no pairs"));
  return pairs;
}

}  // namespace

std::vector<PairFiles> read_pairs_csv(const std::string& path, const std::string& out_dir) {
  return pairs_of(io::read_csv(path), fs::path(path).parent_path().string(), out_dir);
}

std::vector<PairFiles> parse_pairs_csv(std::string text, const std::string& source,
                                       const std::string& base, const std::string& out_dir) {
  return pairs_of(io::parse_csv(std::move(text), source), base, out_dir);
}

}  // namespace nmd
