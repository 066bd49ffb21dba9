// The pairs CSV (pairs.hpp), through the project's CSV reader (io/csv.hpp).
#include "nmd/transfer/pairs.hpp"

#include <algorithm>
#include <filesystem>

#include "nmd/core/error.hpp"
#include "nmd/io/csv.hpp"

namespace nmd {
namespace {

namespace fs = std::filesystem;

// Whether two paths name the same file (the same text once normalised, or the
// same existing file).
bool same_file(const std::string& a, const std::string& b) {
  std::error_code ec;
  if (fs::equivalent(a, b, ec)) return true;
  return fs::path(a).lexically_normal() == fs::path(b).lexically_normal();
}

}  // namespace

std::vector<PairFiles> read_pairs_csv(const std::string& path, const std::string& out_dir) {
  const io::CsvTable table = io::read_csv(path);
  const fs::path base = fs::path(path).parent_path();
  const int ci = table.column("content"), si = table.column("style"), oi = table.column("out");
  if (ci < 0 || si < 0 || oi < 0) {
    if (table.header_line == 0) throw IoError(cat(path, ": no pairs"));
    throw IoError(table.where(table.header_line) +
                  "expected a header with the columns content,style,out");
  }
  std::vector<PairFiles> pairs;
  for (const io::CsvRow& row : table.rows) {
    const std::vector<std::string>& cells = row.cells;
    auto where = [&] { return table.where(row.line); };
    const int need = std::max(ci, std::max(si, oi));
    if (static_cast<int>(cells.size()) <= need)
      throw IoError(cat(where(), "expected ", need + 1, " columns, got ", cells.size()));
    auto input = [&](const std::string& p) {
      if (p.empty()) throw IoError(where() + "an empty path");
      return fs::path(p).is_absolute() ? p : (base / p).string();
    };
    PairFiles pair;
    pair.content = input(cells[static_cast<std::size_t>(ci)]);
    pair.style = input(cells[static_cast<std::size_t>(si)]);
    const fs::path out(cells[static_cast<std::size_t>(oi)]);
    if (out.empty() || out.is_absolute() ||
        std::any_of(out.begin(), out.end(), [](const fs::path& part) { return part == ".."; }))
      throw IoError(cat(where(), "the output '", out.string(),
                        "' must be a relative path inside the output folder"));
    pair.out = (fs::path(out_dir) / out).string();
    if (same_file(pair.out, pair.content) || same_file(pair.out, pair.style))
      throw IoError(cat(where(), "the output '", pair.out, "' is one of the pair's inputs"));
    pairs.push_back(std::move(pair));
  }
  if (pairs.empty()) throw IoError(cat(path, ": no pairs"));
  return pairs;
}

}  // namespace nmd
