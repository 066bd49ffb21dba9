// Labels of takes from their file names (Bandai-Namco and Xia patterns) and the
// splits and windows of a data set (dataset.hpp).
#include "nmd/io/dataset.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include "nmd/core/error.hpp"
#include "nmd/core/random.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/csv.hpp"
#include "nmd/io/mirror.hpp"
#include "nmd/io/resample.hpp"
#include "nmd/io/safetensors.hpp"

#include "dataset_internal.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace nmd::io {

using namespace dataset_detail;

namespace {

bool all_digits(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

}  // namespace

// ---- labels ------------------------------------------------------------------------

std::string xia_content(int index, bool merge_walk_run) {
  if (index >= 1 && index <= 12) return "walk";
  if (index >= 13 && index <= 15) return merge_walk_run ? "walk" : "run";
  if (index >= 16 && index <= 17) return "jump";
  if (index >= 18 && index <= 21) return "punch";
  if (index >= 22 && index <= 23) return "kick";
  if (index >= 24 && index <= 28) return "transition";
  return "";
}

std::optional<TakeLabel> parse_take_name(const std::string& stem, LabelPattern pattern,
                                         bool merge_walk_run, std::string* why) {
  const std::vector<std::string> f = split_fields(stem, '_');
  auto fail = [&](const std::string& reason) -> std::optional<TakeLabel> {
    if (why) *why = reason;
    return std::nullopt;
  };
  if (pattern == LabelPattern::BandaiNamco) {
    if (f.size() != 4) return fail("name does not match dataset-N_{content}_{style}_{take}");
    if (f[0].rfind("dataset-", 0) != 0 || !all_digits(f[0].substr(8)))
      return fail("name does not start with dataset-N_");
    if (f[1].empty() || f[2].empty()) return fail("empty content or style in the name");
    if (!all_digits(f[3])) return fail("take '" + f[3] + "' is not a number");
    return TakeLabel{f[2], f[1], f[3]};
  }
  if (f.size() != 3) return fail("name does not match {style}_{contentIndex}_{take}");
  if (f[0].empty()) return fail("empty style in the name");
  if (!all_digits(f[1]) || !all_digits(f[2])) return fail("content index or take is not a number");
  const int index = f[1].size() > 3 ? 0 : std::stoi(f[1]);
  const std::string content = xia_content(index, merge_walk_run);
  if (content.empty()) return fail("content index " + f[1] + " is outside 1-28");
  if (content == "transition")
    return fail("content " + f[1] + " is a transition (dropped, as in the paper)");
  return TakeLabel{f[0], content, f[2]};
}

// ---- labels from a file --------------------------------------------------------------

LabelTable read_label_table(const std::string& path) {
  const CsvTable t = read_csv(path);
  LabelTable table;
  table.path = path;
  const int fi = t.column("file"), ci = t.column("content"), si = t.column("style"),
            pi = t.column("split");
  if (fi < 0 || ci < 0 || si < 0)
    throw IoError(t.header_line == 0 ? cat(path,
                                           ": no rows (expected the columns "
                                           "file,content,style and optionally split)")
                                     : t.where(t.header_line) +
                                           "expected a header with the columns file,content,style "
                                           "(and optionally split)");
  table.has_split = pi >= 0;
  const int need = std::max(std::max(fi, ci), std::max(si, pi));
  std::map<std::string, int> lines;  // stem -> line
  for (const CsvRow& r : t.rows) {
    if (static_cast<int>(r.cells.size()) <= need)
      throw IoError(cat(t.where(r.line), "expected ", need + 1, " columns, got ", r.cells.size()));
    LabelRow row;
    row.line = r.line;
    row.file = r.cells[static_cast<std::size_t>(fi)];
    row.content = r.cells[static_cast<std::size_t>(ci)];
    row.style = r.cells[static_cast<std::size_t>(si)];
    if (row.file.empty() || row.content.empty() || row.style.empty())
      throw IoError(t.where(r.line) + "an empty file, content or style");
    for (const std::string* s : {&row.content, &row.style})
      if (has_separator(*s) || s->find(',') != std::string::npos)
        throw IoError(cat(t.where(r.line), "the label '", *s, "' holds a tab or newline"));
    row.stem = std::filesystem::path(row.file).filename().string();
    if (row.stem.size() > 4 && row.stem.compare(row.stem.size() - 4, 4, ".bvh") == 0)
      row.stem.resize(row.stem.size() - 4);
    if (pi >= 0) {
      const std::string& s = r.cells[static_cast<std::size_t>(pi)];
      for (Split k : {Split::Train, Split::Validation, Split::Test})
        if (s == split_name(k)) row.split = static_cast<int>(k);
      if (row.split < 0)
        throw IoError(
            cat(t.where(r.line), "unknown split '", s, "' (expected train, validation or test)"));
    }
    const auto [it, fresh] = lines.emplace(row.stem, r.line);
    if (!fresh)
      throw IoError(cat(t.where(r.line), "the file '", row.file, "' has a row already (line ",
                        it->second, ")"));
    table.rows.push_back(std::move(row));
  }
  if (table.rows.empty()) throw IoError(cat(path, ": no rows"));
  return table;
}

// ---- splits and windows --------------------------------------------------------------

const char* split_name(Split s) {
  switch (s) {
    case Split::Train:
      return "train";
    case Split::Validation:
      return "validation";
    case Split::Test:
      return "test";
  }
  return "?";
}

std::vector<Split> split_takes(const std::vector<int>& style, const std::vector<int>& content,
                               const SplitOptions& options) {
  if (style.size() != content.size())
    throw ShapeError(
        cat("split_takes: ", style.size(), " styles vs ", content.size(), " contents"));
  const double v = options.validation, t = options.test;
  if (!(v >= 0 && v < 1 && t >= 0 && t < 1 && v + t < 1))
    throw ValueError(cat("split fractions validation ", v, " and test ", t,
                         " must be in [0, 1) and sum below 1"));
  std::map<std::pair<int, int>, std::vector<std::size_t>> cells;  // ordered: deterministic
  for (std::size_t i = 0; i < style.size(); ++i) cells[{style[i], content[i]}].push_back(i);
  std::vector<Split> out(style.size(), Split::Train);
  for (auto& [cell, takes] : cells) {
    // One generator per cell, seeded by the cell, so a cell's split does not
    // depend on which other cells exist.
    Rng rng(options.seed * 0x9E3779B97F4A7C15ULL +
            static_cast<std::uint64_t>(cell.first) * 1000003ULL +
            static_cast<std::uint64_t>(cell.second));
    rng.shuffle(takes);
    const std::size_t n = takes.size();
    std::size_t n_test = static_cast<std::size_t>(std::llround(static_cast<double>(n) * t));
    std::size_t n_val = static_cast<std::size_t>(std::llround(static_cast<double>(n) * v));
    while (n_test + n_val > n - 1) {  // keep one training take per cell
      if (n_val > 0 && n_val >= n_test)
        --n_val;
      else
        --n_test;
    }
    for (std::size_t k = 0; k < n; ++k)
      out[takes[k]] =
          k < n_test ? Split::Test : (k < n_test + n_val ? Split::Validation : Split::Train);
  }
  return out;
}

std::vector<Index> window_starts(Index frames, int length, int step) {
  if (length <= 0 || step <= 0)
    throw ValueError(cat("window length ", length, " and step ", step, " must be positive"));
  std::vector<Index> out;
  for (Index s = 0; s + length <= frames; s += step) out.push_back(s);
  return out;
}

std::vector<int> content_steps(const std::vector<Index>& frames, const std::vector<int>& content,
                               int num_contents, const WindowOptions& options) {
  if (frames.size() != content.size())
    throw ShapeError(
        cat("content_steps: ", frames.size(), " takes vs ", content.size(), " contents"));
  std::vector<double> count(static_cast<std::size_t>(num_contents), 0.0);
  std::vector<bool> present(count.size(), false);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (content[i] < 0 || content[i] >= num_contents)
      throw ValueError(
          cat("content_steps: content id ", content[i], " outside [0, ", num_contents, ")"));
    const auto c = static_cast<std::size_t>(content[i]);
    present[c] = true;
    count[c] += static_cast<double>(window_starts(frames[i], options.length, options.step).size());
  }
  double total = 0;
  int n_present = 0;
  for (std::size_t c = 0; c < count.size(); ++c)
    if (present[c]) total += count[c], ++n_present;
  const double average = n_present ? total / n_present : 0.0;
  std::vector<int> steps(count.size(), options.step);
  for (std::size_t c = 0; c < count.size(); ++c)
    if (present[c] && count[c] < average) steps[c] = options.rebalanced_step;
  return steps;
}

}  // namespace nmd::io
