// The pairs CSV (pairs.hpp).
#include "nmd/transfer/pairs.hpp"

#include <algorithm>
#include <filesystem>

#include "nmd/core/error.hpp"
#include "nmd/core/read_file.hpp"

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

std::vector<std::string> cells_of(const std::string& line) {
  std::vector<std::string> cells;
  for (std::size_t start = 0;;) {
    const auto comma = line.find(',', start);
    cells.push_back(trim(line.substr(start, comma == std::string::npos ? comma : comma - start)));
    if (comma == std::string::npos) return cells;
    start = comma + 1;
  }
}

// Whether two paths name the same file (the same text once normalised, or the
// same existing file).
bool same_file(const std::string& a, const std::string& b) {
  std::error_code ec;
  if (fs::equivalent(a, b, ec)) return true;
  return fs::path(a).lexically_normal() == fs::path(b).lexically_normal();
}

}  // namespace

std::vector<PairFiles> read_pairs_csv(const std::string& path, const std::string& out_dir) {
  std::vector<unsigned char> bytes;
  const Status read = read_file_bytes(path, bytes, kMaxPairsBytes);
  if (!read) throw IoError(cat(path, ": ", read.message));
  std::string text(bytes.begin(), bytes.end());
  if (text.rfind("\xEF\xBB\xBF", 0) == 0) text.erase(0, 3);  // a byte-order mark
  const fs::path base = fs::path(path).parent_path();
  int ci = -1, si = -1, oi = -1;
  std::vector<PairFiles> pairs;
  std::size_t at = 0;
  for (int line_no = 1; at <= text.size(); ++line_no) {
    std::size_t end = text.find('\n', at);
    if (end == std::string::npos) end = text.size();
    const std::string line = text.substr(at, end - at);
    at = end + 1;
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    const std::vector<std::string> cells = cells_of(line);
    auto where = [&] { return cat(path, ":", line_no, ": "); };
    if (ci < 0) {
      for (int i = 0; i < static_cast<int>(cells.size()); ++i) {
        const std::string& cell = cells[static_cast<std::size_t>(i)];
        if (cell == "content") ci = i;
        if (cell == "style") si = i;
        if (cell == "out") oi = i;
      }
      if (ci < 0 || si < 0 || oi < 0)
        throw IoError(where() + "expected a header with the columns content,style,out");
      continue;
    }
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
