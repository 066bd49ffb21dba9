// Markdown and JSON forms of an evaluation report, and file checksums.
#include "nmd/eval/report.hpp"

#include <openssl/evp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <sstream>

#include "nmd/core/error.hpp"
#include "nmd/core/write_file.hpp"
#include "nmd/io/safetensors.hpp"

namespace nmd::eval {
namespace {

std::string fixed(double x, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, x);
  return buf;
}

std::string pct(double x) {
  return fixed(100.0 * x, 1);
}

std::string pct_stat(const MeanStd& s) {
  return pct(s.mean) + " ± " + pct(s.std);
}

// A mean that may be NaN (no pair defines it): "–".
std::string opt_fixed(double x, int digits) {
  return std::isfinite(x) ? fixed(x, digits) : std::string("–");
}

std::string json_number(double x) {
  if (!std::isfinite(x)) return "null";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", x);
  return buf;
}

// A report whose rows carry the second content judge: the CRA-2 / CRA both
// columns are shown.
bool has_position_judge(const EvalReport& r) {
  for (const RowResult& row : r.rows)
    if (row.has_cra_pos()) return true;
  return false;
}

std::string json_list(const std::vector<double>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + json_number(v[i]);
  return s + "]";
}

std::string json_strings(const std::vector<std::string>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + io::json_quote(v[i]);
  return s + "]";
}

std::string json_confusion(const Confusion& c) {
  std::string s = "[";
  for (int t = 0; t < c.classes(); ++t) {
    s += t ? ",\n        [" : "\n        [";
    for (int p = 0; p < c.classes(); ++p) s += (p ? ", " : "") + std::to_string(c.count(t, p));
    s += "]";
  }
  return s + "]";
}

// A confusion matrix as a Markdown table; columns are numbered, rows named.
void markdown_confusion(std::ostringstream& out, const std::string& title, const Confusion& c,
                        const std::vector<std::string>& names) {
  out << "*" << title << "* (rows: true, columns: predicted; accuracy " << pct(c.accuracy())
      << "% of " << c.total() << ")\n\n| true \\ predicted |";
  for (int p = 0; p < c.classes(); ++p) out << " " << p << " |";
  out << "\n|---|";
  for (int p = 0; p < c.classes(); ++p) out << "---:|";
  out << "\n";
  for (int t = 0; t < c.classes(); ++t) {
    out << "| " << t << " " << names[static_cast<std::size_t>(t)] << " |";
    for (int p = 0; p < c.classes(); ++p) {
      const Index n = c.count(t, p);
      out << " "
          << (n == 0 ? std::string("·")
                     : (t == p ? "**" + std::to_string(n) + "**" : std::to_string(n)))
          << " |";
    }
    out << "\n";
  }
  out << "\n";
}

// The grounding tables: every row's means over its pairs, then the foot
// metrics and pace over the walk/run pairs alone.
void markdown_grounding(std::ostringstream& out, const EvalReport& r) {
  bool any = false;
  for (const RowResult& row : r.rows) any = any || row.grounding.pairs > 0;
  if (!any) return;
  const std::vector<std::string>& names = grounding_metric_names();
  out << "## Grounding (from the output motion; docs/evaluation.md \"Grounding metrics\")\n\n"
         "Means over every trial's pairs. Skate in cm/s (horizontal foot speed), height in cm, "
         "angles in degrees, sway and pace are ratios (1 = the reference's). \"planted\" is "
         "the content clip's foot joint planted (core/foot_contacts.hpp: within 2.5 cm of its "
         "floor, slower than 15 cm/s); \"floor\" the output's own frames within 2.5 cm of its "
         "floor. |lean| is the mean absolute lean; turn max is the largest pelvis-turn error "
         "over the walk-turn pairs.\n\n| row | pairs |";
  for (const std::string& n : names) out << " " << n << " |";
  out << " \\|lean_side\\| | \\|lean_forward\\| | turn pairs | turn max |\n|---|---:|";
  for (std::size_t i = 0; i < names.size() + 4; ++i) out << "---:|";
  out << "\n";
  for (const RowResult& row : r.rows) {
    const GroundingSummary& g = row.grounding;
    if (g.pairs == 0) continue;
    out << "| " << row.name << " | " << g.pairs << " |";
    for (double v : g.mean) out << " " << opt_fixed(v, 2) << " |";
    out << " " << opt_fixed(g.lean_side_abs, 2) << " | " << opt_fixed(g.lean_forward_abs, 2)
        << " | " << g.turn_pairs << " | " << opt_fixed(g.turn_error_max, 1) << " |\n";
  }
  // The sway too: a gait sways, a standing take's pelvis hardly moves, so
  // over all pairs the ratio is dominated by the still takes' small
  // denominators (docs/evaluation.md, "Grounding metrics").
  const char* loco[] = {"skate_planted", "skate_floor", "height_planted",
                        "pace_content",  "sway_side",   "sway_forward"};
  out << "\nWalk/run pairs only (content clip walk, run, walk-turn-*):\n\n| row | pairs |";
  for (const char* n : loco) out << " " << n << " |";
  out << "\n|---|---:|";
  for (std::size_t i = 0; i < std::size(loco); ++i) out << "---:|";
  out << "\n";
  for (const RowResult& row : r.rows) {
    const GroundingSummary& g = row.grounding;
    if (g.pairs == 0) continue;
    out << "| " << row.name << " | " << g.locomotion_pairs << " |";
    for (const char* n : loco) {
      const std::size_t i =
          static_cast<std::size_t>(std::find(names.begin(), names.end(), n) - names.begin());
      out << " " << opt_fixed(g.locomotion[i], 2) << " |";
    }
    out << "\n";
  }
  out << "\n";
}

// "passed / n as %" (one decimal), "–" when n is 0.
std::string share(Index passed, Index n) {
  return n > 0 ? pct(static_cast<double>(passed) / static_cast<double>(n)) : std::string("–");
}

// The decisive-feature checks of every row that has them: per check the
// share of the pairs it applies to whose output passes.
void markdown_checks(std::ostringstream& out, const EvalReport& r) {
  bool any = false;
  for (const RowResult& row : r.rows) any = any || row.checks.pairs > 0;
  if (!any) {
    if (r.check_definitions.empty() && !r.rows.empty())
      out << "No decisive-feature checks (the clips' skeleton has no hand joints, or the rows "
             "no motions).\n\n";
    return;
  }
  out << "## Decisive-feature checks (from the output motion; docs/evaluation.md)\n\n";
  for (const std::string& d : r.check_definitions) out << "- " << d << "\n";
  out << "\nPer check: % of the pairs it applies to (their number in brackets) whose output "
         "passes; all: every check of the pair's content passes; CRA & "
         "checks: that and the content classifier right; agree: the classifier and the checks "
         "say the same (both right or both wrong).\n\n| row | pairs |";
  const std::vector<std::string>& names = check_names();
  for (const std::string& n : names) out << " " << n << " |";
  out << " all | CRA & checks | agree |\n|---|---:|";
  for (std::size_t i = 0; i < names.size() + 3; ++i) out << "---:|";
  out << "\n";
  for (const RowResult& row : r.rows) {
    const CheckSummary& k = row.checks;
    if (k.pairs == 0) continue;
    out << "| " << row.name << " | " << k.pairs << " |";
    for (std::size_t c = 0; c < names.size(); ++c)
      out << " " << share(k.passed[c], k.applies[c]) << " (" << k.applies[c] << ") |";
    out << " " << share(k.all_passed, k.pairs) << " | " << share(k.judge_and_checks, k.pairs)
        << " | " << share(k.agree, k.pairs) << " |\n";
  }
  out << "\n";
}

// The linear probes of every model's codes.
void markdown_probes(std::ostringstream& out, const EvalReport& r) {
  if (r.probes.empty()) return;
  out << "## Linear probes (disentanglement; docs/evaluation.md)\n\n"
         "A softmax regression per row, trained on the codes of every window (every "
      << r.probe_hop << " frames) of the original training takes and scored on those of the "
      << r.split
      << " takes. \"style from z_c\" and \"content from z_s\" read what should not be in the "
         "code (near chance: disentangled); the other two what should. Chance: the evaluated "
         "windows' majority share; uniform: 1/K.\n\n"
         "| model | probe | accuracy | chance | uniform | windows (train / "
      << r.split << ") |\n|---|---|---:|---:|---:|---:|\n";
  for (const auto& [model, probes] : r.probes)
    for (const ProbeResult& p : probes)
      out << "| " << model << " | " << p.name << (p.leak ? " (leak)" : "") << " | "
          << pct(p.accuracy) << " | " << pct(p.chance) << " | " << pct(p.uniform) << " | "
          << p.train << " / " << p.test << " |\n";
  out << "\n";
}

// A CSV field: quoted when it holds a comma, a quote or a line break.
std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string csv_number(double x) {
  if (!std::isfinite(x)) return "nan";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", x);
  return buf;
}

}  // namespace

std::string sha256_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(cat(path, ": cannot open to compute its sha256"));
  std::unique_ptr<EVP_MD_CTX, void (*)(EVP_MD_CTX*)> ctx(EVP_MD_CTX_new(), EVP_MD_CTX_free);
  if (!ctx || EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr) != 1)
    throw IoError("sha256: cannot initialise OpenSSL's digest");
  std::vector<char> buf(1 << 16);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    if (in.gcount() > 0)
      EVP_DigestUpdate(ctx.get(), buf.data(), static_cast<std::size_t>(in.gcount()));
  }
  if (in.bad()) throw IoError(cat(path, ": read error while computing its sha256"));
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  EVP_DigestFinal_ex(ctx.get(), md, &len);
  static const char* hex = "0123456789abcdef";
  std::string s;
  for (unsigned int i = 0; i < len; ++i) {
    s += hex[md[i] >> 4];
    s += hex[md[i] & 15];
  }
  return s;
}

std::string report_markdown(const EvalReport& r) {
  std::ostringstream out;
  out << "# NMD evaluation: CRA / SRA / SRA-dyn on " << r.data_set << " (" << r.split
      << " split)\n\n";
  out << "- command: `" << r.command_line << "`\n";
  out << "- date: " << r.date << ", " << fixed(r.seconds, 1) << " s\n";
  out << "- data: " << r.data_dir << "\n";
  out << "- pairs: " << r.trials << " trials of " << r.pairs << " heterogeneous pairs (seed "
      << r.seed << ") drawn from " << r.clips << " whole original " << r.split << " takes (";
  bool first = true;
  for (const auto& [g, n] : r.group_clips) {
    out << (first ? "" : ", ") << g << " " << n;
    first = false;
  }
  out << ")\n";
  out << "- every row is scored on the same pairs; values are mean ± sample standard deviation "
         "(divisor n - 1) over the trials, in %; chance is "
      << pct(1.0 / static_cast<double>(r.contents.size())) << " for CRA and "
      << pct(1.0 / static_cast<double>(r.styles.size())) << " for SRA\n\n";

  const bool pos = has_position_judge(r);
  out << "| row | CRA |" << (pos ? " CRA-2 | CRA both |" : "")
      << " SRA | SRA-dyn | own style | own style-dyn | checks | CRA & checks |\n"
         "|---|---:|"
      << (pos ? "---:|---:|" : "") << "---:|---:|---:|---:|---:|---:|\n";
  for (const RowResult& row : r.rows) {
    const CheckSummary& k = row.checks;
    out << "| " << row.name << " | " << pct_stat(row.cra_stat) << " | ";
    if (pos)
      out << (row.has_cra_pos() ? pct_stat(row.cra_pos_stat) : "–") << " | "
          << (row.has_cra_pos() ? pct_stat(row.cra_both_stat) : "–") << " | ";
    out << pct_stat(row.sra_stat) << " | " << pct_stat(row.sra_dyn_stat) << " | "
        << pct_stat(row.own_style_stat) << " | " << pct_stat(row.own_style_dyn_stat) << " | "
        << share(k.all_passed, k.pairs) << " | " << share(k.judge_and_checks, k.pairs) << " |\n";
  }
  out << "\nCRA: the content classifier gives the content clip's content. SRA: the style "
         "classifier gives the style clip's style. SRA-dyn: the same for the classifier that "
         "sees every window with its mean pose removed. \"real mocap\" judges the content clip "
         "for CRA and the style clip for SRA (the classifiers' accuracy on those clips); "
         "\"posture swap\" is the content clip with the style clip's mean joint rotations; \"style "
         "pose held "
         "still\" is the style clip's mean pose for the content clip's length, the output of a "
         "model that moves nothing (its SRA-dyn is what the style-dyn classifier's answer for "
         "no movement earns). Own style (own style-dyn): the style (style-dyn) classifier gives "
         "the "
         "content clip's own style; for a model's self-reconstruction row (every content clip "
         "decoded with its own style code, strength 0) that is the rate it keeps its style, and "
         "its CRA is the decoder's ceiling. Checks: the share of pairs whose output passes every "
         "decisive-feature check of its content label (below); CRA & checks: the content "
         "classifier and the checks both say the content is there.";
  if (pos)
    out << " CRA-2: the second content judge, which sees joint positions in the pelvis' facing "
           "frame with the root's planar velocity and turn rate (no rotations, no world path), "
           "gives the content clip's content; CRA both: both content judges do (– : a row whose "
           "output has no motion to read positions from).";
  out << "\n\n";
  markdown_checks(out, r);
  markdown_probes(out, r);
  markdown_grounding(out, r);
  if (!r.remarks.empty()) {
    out << "## Remarks\n\n";
    for (const std::string& s : r.remarks) out << "- " << s << "\n";
    out << "\n";
  }
  if (!r.model_configs.empty()) {
    out << "## Models\n\n";
    for (const auto& [name, config] : r.model_configs)
      out << "- **" << name << "**: " << config << "\n";
    out << "\n";
  }

  out << "## Per trial\n\n| row | metric |";
  for (int t = 0; t < r.trials; ++t) out << " trial " << t + 1 << " |";
  out << "\n|---|---|";
  for (int t = 0; t < r.trials; ++t) out << "---:|";
  out << "\n";
  for (const RowResult& row : r.rows) {
    const std::pair<const char*, const std::vector<double>*> metrics[] = {
        {"CRA", &row.cra},
        {"SRA", &row.sra},
        {"SRA-dyn", &row.sra_dyn},
        {"own style", &row.own_style},
        {"own style-dyn", &row.own_style_dyn}};
    for (const auto& [m, values] : metrics) {
      out << "| " << row.name << " | " << m << " |";
      for (double v : *values) out << " " << pct(v) << " |";
      out << "\n";
      if (values == &row.cra && row.has_cra_pos()) {
        out << "| " << row.name << " | CRA-2 |";
        for (double v : row.cra_pos) out << " " << pct(v) << " |";
        out << "\n| " << row.name << " | CRA both |";
        for (double v : row.cra_both) out << " " << pct(v) << " |";
        out << "\n";
      }
    }
  }
  out << "\n";

  if (!r.figures.empty()) {
    out << "## Figures\n\n";
    for (const ReportFigure& f : r.figures) {
      const bool page = f.file.size() > 5 && f.file.compare(f.file.size() - 5, 5, ".html") == 0;
      if (page)  // a viewer page: a link, not an image
        out << "[" << f.caption << "](" << f.file << ")\n\n";
      else
        out << "![" << f.caption << "](" << f.file << ")\n\n*" << f.caption << "*\n\n";
    }
  }

  out << "## Confusion matrices (pooled over the trials)\n\n";
  for (const RowResult& row : r.rows) {
    out << "### " << row.name << "\n\n";
    markdown_confusion(out, "content", row.content_confusion, r.contents);
    markdown_confusion(out, "style", row.style_confusion, r.styles);
    markdown_confusion(out, "style-dyn", row.style_dyn_confusion, r.styles);
  }

  out << "## Inputs\n\n| role | file | sha256 |\n|---|---|---|\n";
  for (const ReportFile& f : r.files)
    out << "| " << f.role << " | `" << f.path << "` | `" << f.sha256 << "` |\n";
  if (!r.classifier_notes.empty()) {
    out << "\nClassifier file notes:\n\n| key | value |\n|---|---|\n";
    for (const auto& [k, v] : r.classifier_notes) out << "| " << k << " | " << v << " |\n";
  }
  return out.str();
}

std::string report_json(const EvalReport& r) {
  std::ostringstream out;
  out << "{\n";
  out << "  \"command\": " << io::json_quote(r.command_line) << ",\n";
  out << "  \"date\": " << io::json_quote(r.date) << ",\n";
  out << "  \"seconds\": " << json_number(r.seconds) << ",\n";
  out << "  \"data_dir\": " << io::json_quote(r.data_dir) << ",\n";
  out << "  \"data_set\": " << io::json_quote(r.data_set) << ",\n";
  out << "  \"seed\": " << r.seed << ",\n";
  out << "  \"pairs_per_trial\": " << r.pairs << ",\n";
  out << "  \"trials\": " << r.trials << ",\n";
  out << "  \"split\": " << io::json_quote(r.split) << ",\n";
  out << "  \"clips\": " << r.clips << ",\n";
  out << "  \"std\": \"sample (divisor n - 1)\",\n";
  out << "  \"contents\": " << json_strings(r.contents) << ",\n";
  out << "  \"styles\": " << json_strings(r.styles) << ",\n";
  out << "  \"files\": [";
  for (std::size_t i = 0; i < r.files.size(); ++i)
    out << (i ? ",\n" : "\n") << "    {\"role\": " << io::json_quote(r.files[i].role)
        << ", \"path\": " << io::json_quote(r.files[i].path)
        << ", \"sha256\": " << io::json_quote(r.files[i].sha256) << "}";
  out << "\n  ],\n  \"classifier_notes\": {";
  {
    bool first = true;
    for (const auto& [k, v] : r.classifier_notes) {
      out << (first ? "\n" : ",\n") << "    " << io::json_quote(k) << ": " << io::json_quote(v);
      first = false;
    }
  }
  out << "\n  },\n  \"model_configs\": {";
  {
    bool first = true;
    for (const auto& [k, v] : r.model_configs) {
      out << (first ? "\n" : ",\n") << "    " << io::json_quote(k) << ": " << io::json_quote(v);
      first = false;
    }
  }
  out << "\n  },\n  \"remarks\": " << json_strings(r.remarks) << ",\n";
  out << "  \"figures\": [";
  for (std::size_t i = 0; i < r.figures.size(); ++i)
    out << (i ? ",\n" : "\n") << "    {\"file\": " << io::json_quote(r.figures[i].file)
        << ", \"caption\": " << io::json_quote(r.figures[i].caption) << "}";
  out << "\n  ],\n  \"check_definitions\": " << json_strings(r.check_definitions) << ",\n";
  out << "  \"probe_hop\": " << r.probe_hop << ",\n  \"probes\": {";
  for (std::size_t i = 0; i < r.probes.size(); ++i) {
    out << (i ? ",\n" : "\n") << "    " << io::json_quote(r.probes[i].first) << ": [";
    for (std::size_t k = 0; k < r.probes[i].second.size(); ++k) {
      const ProbeResult& p = r.probes[i].second[k];
      out << (k ? ",\n" : "\n") << "      {\"probe\": " << io::json_quote(p.name)
          << ", \"leak\": " << (p.leak ? "true" : "false")
          << ", \"accuracy\": " << json_number(p.accuracy)
          << ", \"chance\": " << json_number(p.chance)
          << ", \"uniform\": " << json_number(p.uniform) << ", \"train\": " << p.train
          << ", \"test\": " << p.test << "}";
    }
    out << "]";
  }
  out << (r.probes.empty() ? "},\n" : "\n  },\n");
  out << "  \"rows\": [";
  for (std::size_t i = 0; i < r.rows.size(); ++i) {
    const RowResult& row = r.rows[i];
    out << (i ? ",\n" : "\n") << "    {\n      \"name\": " << io::json_quote(row.name) << ",\n";
    const std::pair<const char*, std::pair<const MeanStd*, const std::vector<double>*>> metrics[] =
        {{"cra", {&row.cra_stat, &row.cra}},
         {"sra", {&row.sra_stat, &row.sra}},
         {"sra_dyn", {&row.sra_dyn_stat, &row.sra_dyn}},
         {"own_style", {&row.own_style_stat, &row.own_style}},
         {"own_style_dyn", {&row.own_style_dyn_stat, &row.own_style_dyn}}};
    for (const auto& [m, v] : metrics)
      out << "      \"" << m << "\": {\"mean\": " << json_number(v.first->mean)
          << ", \"std\": " << json_number(v.first->std) << ", \"trials\": " << json_list(*v.second)
          << "},\n";
    if (row.has_cra_pos()) {
      const std::pair<const char*, std::pair<const MeanStd*, const std::vector<double>*>> pos[] = {
          {"cra_pos", {&row.cra_pos_stat, &row.cra_pos}},
          {"cra_both", {&row.cra_both_stat, &row.cra_both}}};
      for (const auto& [m, v] : pos)
        out << "      \"" << m << "\": {\"mean\": " << json_number(v.first->mean)
            << ", \"std\": " << json_number(v.first->std)
            << ", \"trials\": " << json_list(*v.second) << "},\n";
    }
    out << "      \"content_confusion\": " << json_confusion(row.content_confusion) << ",\n";
    out << "      \"style_confusion\": " << json_confusion(row.style_confusion) << ",\n";
    out << "      \"style_dyn_confusion\": " << json_confusion(row.style_dyn_confusion);
    if (row.strength >= 0) out << ",\n      \"strength\": " << json_number(row.strength);
    const CheckSummary& cs = row.checks;
    if (cs.pairs > 0) {
      out << ",\n      \"checks\": {\"pairs\": " << cs.pairs
          << ", \"all_passed\": " << cs.all_passed
          << ", \"judge_and_checks\": " << cs.judge_and_checks << ", \"agree\": " << cs.agree;
      for (std::size_t c = 0; c < check_names().size(); ++c)
        out << ", \"" << check_names()[c] << "\": {\"applies\": " << cs.applies[c]
            << ", \"passed\": " << cs.passed[c] << "}";
      out << "}";
    }
    const GroundingSummary& g = row.grounding;
    if (g.pairs > 0) {
      const std::vector<std::string>& names = grounding_metric_names();
      out << ",\n      \"grounding\": {\"pairs\": " << g.pairs
          << ", \"locomotion_pairs\": " << g.locomotion_pairs
          << ", \"turn_pairs\": " << g.turn_pairs << ",\n        \"mean\": {";
      for (std::size_t k = 0; k < names.size(); ++k)
        out << (k ? ", " : "") << "\"" << names[k] << "\": " << json_number(g.mean[k]);
      out << "},\n        \"locomotion\": {";
      for (std::size_t k = 0; k < names.size(); ++k)
        out << (k ? ", " : "") << "\"" << names[k] << "\": " << json_number(g.locomotion[k]);
      out << "},\n        \"lean_side_abs\": " << json_number(g.lean_side_abs)
          << ", \"lean_forward_abs\": " << json_number(g.lean_forward_abs)
          << ", \"turn_error_mean\": " << json_number(g.turn_error_mean)
          << ", \"turn_error_max\": " << json_number(g.turn_error_max) << "}";
    }
    out << "\n    }";
  }
  out << "\n  ]\n}\n";
  return out.str();
}

std::string pairs_csv(const EvalReport& r) {
  std::ostringstream out;
  out << "row,trial,pair,content_clip,style_clip,content_label,style_label,predicted_content,"
         "predicted_style,predicted_style_dyn";
  for (const std::string& n : grounding_metric_names()) out << "," << n;
  for (const std::string& n : check_names()) out << ",check_" << n;
  out << ",checks_all";
  const bool pos = has_position_judge(r);
  if (pos) out << ",predicted_content_pos";
  out << "\n";
  auto name_of = [](const std::vector<std::string>& names, int id) {
    return id >= 0 && static_cast<std::size_t>(id) < names.size()
               ? names[static_cast<std::size_t>(id)]
               : std::to_string(id);
  };
  for (const RowResult& row : r.rows)
    for (const PairRecord& p : row.pairs) {
      const auto c = static_cast<std::size_t>(p.pair.content_clip);
      const auto s = static_cast<std::size_t>(p.pair.style_clip);
      const std::string content_clip =
          c < r.clip_names.size() ? r.clip_names[c] : std::to_string(c);
      const std::string style_clip = s < r.clip_names.size() ? r.clip_names[s] : std::to_string(s);
      const int content_label = c < r.clip_labels.size() ? r.clip_labels[c].content : -1;
      const int style_label = s < r.clip_labels.size() ? r.clip_labels[s].style : -1;
      out << csv_field(row.name) << "," << p.trial + 1 << "," << p.index + 1 << ","
          << csv_field(content_clip) << "," << csv_field(style_clip) << ","
          << csv_field(name_of(r.contents, content_label)) << ","
          << csv_field(name_of(r.styles, style_label)) << ","
          << csv_field(name_of(r.contents, p.judgement.content.content)) << ","
          << csv_field(name_of(r.styles, p.judgement.style.style)) << ","
          << csv_field(name_of(r.styles, p.judgement.style.style_dyn));
      if (p.judgement.grounding)
        for (double v : grounding_values(*p.judgement.grounding)) out << "," << csv_number(v);
      else
        for (std::size_t k = 0; k < grounding_metric_names().size(); ++k) out << ",";
      if (p.judgement.checks && p.judgement.checks->any()) {
        for (signed char v : p.judgement.checks->pass)
          out << "," << (v < 0 ? std::string() : std::to_string(static_cast<int>(v)));
        out << "," << (p.judgement.checks->all() ? 1 : 0);
      } else {
        for (int k = 0; k <= kChecks; ++k) out << ",";
      }
      if (pos)
        out << ","
            << (p.judgement.content.content_pos < 0
                    ? std::string()
                    : csv_field(name_of(r.contents, p.judgement.content.content_pos)));
      out << "\n";
    }
  return out.str();
}

void write_report(const std::string& dir, const EvalReport& report) {
  std::filesystem::create_directories(dir);
  const std::string md = report_markdown(report), json = report_json(report);
  const std::string csv = pairs_csv(report);
  nmd::write_file_atomic(dir + "/pairs.csv", reinterpret_cast<const unsigned char*>(csv.data()),
                         csv.size());
  nmd::write_file_atomic(dir + "/report.md", reinterpret_cast<const unsigned char*>(md.data()),
                         md.size());
  nmd::write_file_atomic(dir + "/report.json", reinterpret_cast<const unsigned char*>(json.data()),
                         json.size());
}

}  // namespace nmd::eval
