// The evaluation report: every number of a run of the protocol with what is
// needed to reproduce it (command line, seed, date, sha256 of every input
// file), written as Markdown for people and JSON for programs, and every
// pair's predictions and grounding metrics as pairs.csv.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "nmd/eval/probes.hpp"
#include "nmd/eval/protocol.hpp"

namespace nmd::eval {

// The lowercase hex SHA-256 of a file's bytes; throws IoError when unreadable.
std::string sha256_file(const std::string& path);

struct ReportFile {
  std::string role;  // "classifiers", "model full", ...
  std::string path;
  std::string sha256;
};

struct ReportFigure {
  std::string file;  // relative to the report folder
  std::string caption;
};

struct EvalReport {
  std::string command_line;
  std::string date;  // UTC, ISO 8601
  std::string data_dir, data_set;
  std::uint64_t seed = 0;
  Index pairs = 0;  // per trial
  int trials = 0;
  std::string split = "validation";          // the split the clips come from
  Index clips = 0;                           // clips the pairs are drawn from
  std::vector<std::string> clip_names;       // per clip, for pairs.csv
  std::vector<ClipLabel> clip_labels;        // per clip, for pairs.csv
  std::map<std::string, Index> group_clips;  // clips per action group
  std::vector<ReportFile> files;
  std::map<std::string, std::string> classifier_notes;
  std::vector<std::string> contents, styles;
  std::vector<RowResult> rows;
  std::map<std::string, std::string> model_configs;  // model name -> one-line config summary
  std::vector<ReportFigure> figures;
  std::vector<std::string> remarks;            // warnings worth reading next to the numbers
  std::vector<std::string> check_definitions;  // the decisive-feature checks (empty: none read)
  // Per model, the linear probes of its codes (empty: not run).
  std::vector<std::pair<std::string, std::vector<ProbeResult>>> probes;
  Index probe_hop = 0;  // the probes' window hop
  double seconds = 0;
};

// Markdown: the table (mean +- sample std over trials, in %; CRA-2 and CRA
// both when some row has the second content judge), the per-trial
// values, the confusion matrices, the inputs and their checksums, the figures.
std::string report_markdown(const EvalReport& report);
// JSON with every number of the Markdown and the per-trial values.
std::string report_json(const EvalReport& report);
// One line per (row, trial, pair): row, trial, pair, content_clip, style_clip,
// content_label, style_label, predicted_content, predicted_style,
// predicted_style_dyn, then every grounding metric (empty for a row without
// motions, "nan" where a metric is undefined), then check_<name> for every
// decisive-feature check (1 passes, 0 fails, empty: does not apply or not
// read) and checks_all, then, when some row has the second content judge,
// predicted_content_pos (empty for a pair without it). Trials and pairs count
// from 1.
std::string pairs_csv(const EvalReport& report);
// Writes report.md, report.json and pairs.csv into `dir` (created when
// missing), atomically.
void write_report(const std::string& dir, const EvalReport& report);

}  // namespace nmd::eval
