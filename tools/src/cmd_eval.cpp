// `nmd eval`: the CRA/SRA/SRA-dyn protocol of the spec on one or more models:
// heterogeneous pairs of whole takes of the validation split (or, once, the
// test split), the calibration rows (real mocap, output = content clip,
// output = style clip, posture swap, still pose) and one row per model on the
// same pairs, the grounding metrics of every pair, confusion matrices, latent
// PCA plots and filmstrips, written as report.md, report.json and pairs.csv.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <sstream>

#include "cli.hpp"
#include "commands.hpp"
#include "foot_lock_options.hpp"
#include "interrupt.hpp"
#include "nmd/core/checkpoint_schema.hpp"
#include "nmd/core/error.hpp"
#include "nmd/core/write_file.hpp"
#include "nmd/eval/decisive.hpp"
#include "nmd/eval/figures.hpp"
#include "nmd/eval/report.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/data_path.hpp"
#include "nmd/io/dataset.hpp"
#include "nmd/io/safetensors.hpp"
#include "nmd/transfer/stylizer.hpp"
#include "nmd/view/page.hpp"

namespace nmd::tools {
namespace {

struct ModelArg {
  std::string name, path;
};

struct EvalConfig {
  std::vector<ModelArg> models;
  std::string classifiers, data, set = "bandai2", out;
  io::Split split = io::Split::Validation;
  Index pairs = 300;
  int trials = 5;
  std::uint64_t seed = 0;
  int threads = 2;
  TransferOptions transfer;
  // A row per strength per model (1: the style clip's code); the strength-0
  // row (the self-reconstruction) is added when the list lacks it.
  std::vector<double> strengths{1.0};
  bool calibrate_checks = false;
  bool probes = true;
  Index probe_hop = 32;
  bool figures = true;
  Index filmstrip_pairs = 4;
  std::string command_line;
  bool progress = true;
};

// "NAME=PATH", or PATH alone (named by its file stem).
ModelArg parse_model(const std::string& arg) {
  const auto eq = arg.find('=');
  ModelArg m;
  if (eq == std::string::npos) {
    m.path = arg;
    m.name = std::filesystem::path(arg).stem().string();
  } else {
    m.name = arg.substr(0, eq);
    m.path = arg.substr(eq + 1);
  }
  if (m.name.empty() || m.path.empty())
    throw UsageError(cat("--model '", arg, "': expected PATH or NAME=PATH"));
  return m;
}

bool parse_args(int argc, char** argv, EvalConfig& c) {
  cxxopts::Options o(
      "nmd eval",
      "Evaluate style-transfer models with the CRA / SRA / SRA-dyn protocol on heterogeneous\n"
      "pairs of whole takes of one split, with calibration rows on the same pairs.\n"
      "  nmd eval --model M [--model NAME=M2 ...] --classifiers C --out report/");
  add_common_options(o);
  add_foot_lock_options(o);
  o.add_options()("model", "model to evaluate, PATH or NAME=PATH (repeatable)",
                  cxxopts::value<std::vector<std::string>>())(
      "classifiers",
      "classifier file from nmd train-classifiers (required; one with the position judge adds "
      "the CRA-2 and CRA both columns)",
      cxxopts::value<std::string>())("out", "report folder (required)",
                                     cxxopts::value<std::string>())(
      "data", "data folder (default $NMD_DATA, then ../shared/data)",
      cxxopts::value<std::string>()->default_value(""))(
      "set", "data set: bandai2, bandai1 or xia",
      cxxopts::value<std::string>()->default_value("bandai2"))(
      "split",
      "takes the pairs are drawn from: validation (to screen choices) or test (read once, for "
      "the shipped model)",
      cxxopts::value<std::string>()->default_value("validation"))(
      "pairs", "heterogeneous pairs per trial", cxxopts::value<long>()->default_value("300"))(
      "trials", "trials", cxxopts::value<int>()->default_value("5"))(
      "seed", "seed of the pair sampler", cxxopts::value<std::uint64_t>()->default_value("0"))(
      "hop", "window hop of the transfers in frames", cxxopts::value<long>()->default_value("8"))(
      "strengths",
      "style strengths, a row per strength per model (comma-separated in [0, 1]; 1 the style "
      "clip's code, 0 each content clip's own: the self-reconstruction row, always added)",
      cxxopts::value<std::string>()->default_value("1"))(
      "strength", "one style strength (the same as --strengths with one value)",
      cxxopts::value<double>())(
      "blend-codes",
      "at strengths between 0 and 1, decode one blended style code (the outputs of the two "
      "codes are blended by default; nmd transfer --blend-codes)")(
      "calibrate-checks",
      "print the decisive-feature checks' figures and pass rates on the real takes of the "
      "training split (where their thresholds were chosen) into OUT/check-calibration.md; no "
      "model or classifiers needed")(
      "no-probes", "skip the linear probes (they encode every window of the training takes)")(
      "probe-hop", "window hop of the linear probes' codes in frames",
      cxxopts::value<long>()->default_value("32"))(
      "filmstrip-pairs", "pairs shown in each model's filmstrip (0: none)",
      cxxopts::value<long>()->default_value("4"))("no-figures", "skip the PNG figures")(
      "no-progress", "plain log lines even on a terminal");
  cxxopts::ParseResult a;
  if (!parse_or_help(o, argc, argv, a)) return false;
  apply_log_level(a);
  c.calibrate_checks = a.count("calibrate-checks") > 0;
  if (!a.count("classifiers") && !c.calibrate_checks)
    throw UsageError("--classifiers is required (train them with nmd train-classifiers)");
  if (!a.count("out")) throw UsageError("--out is required (the report folder)");
  if (a.count("model"))
    for (const std::string& m : a["model"].as<std::vector<std::string>>())
      c.models.push_back(parse_model(m));
  if (c.calibrate_checks && !c.models.empty())
    throw UsageError("--calibrate-checks reads real takes only: it takes no --model");
  for (std::size_t i = 0; i < c.models.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (c.models[i].name == c.models[j].name)
        throw UsageError(cat("two models named '", c.models[i].name, "' (use NAME=PATH)"));
  if (a.count("classifiers")) c.classifiers = a["classifiers"].as<std::string>();
  c.out = a["out"].as<std::string>();
  c.data = a["data"].as<std::string>();
  c.set = a["set"].as<std::string>();
  const std::string split = a["split"].as<std::string>();
  if (split == "validation")
    c.split = io::Split::Validation;
  else if (split == "test")
    c.split = io::Split::Test;
  else
    throw UsageError(cat("--split must be validation or test, got '", split, "'"));
  c.pairs = a["pairs"].as<long>();
  c.trials = a["trials"].as<int>();
  c.seed = a["seed"].as<std::uint64_t>();
  c.threads = thread_count(a);
  c.transfer.hop = a["hop"].as<long>();
  read_foot_lock_options(a, c.transfer);
  if (a.count("strength") && a.count("strengths"))
    throw UsageError("--strength and --strengths exclude each other");
  if (a.count("strength")) {
    c.strengths = {a["strength"].as<double>()};
  } else {
    c.strengths.clear();
    std::stringstream list(a["strengths"].as<std::string>());
    for (std::string item; std::getline(list, item, ',');) {
      char* end = nullptr;
      const double v = std::strtod(item.c_str(), &end);
      if (item.empty() || end == item.c_str() || *end != '\0')
        throw UsageError(cat("--strengths: '", item, "' is not a number"));
      c.strengths.push_back(v);
    }
    if (c.strengths.empty()) throw UsageError("--strengths: an empty list");
  }
  for (std::size_t i = 0; i < c.strengths.size(); ++i) {
    if (!(c.strengths[i] >= 0.0 && c.strengths[i] <= 1.0))
      throw UsageError(cat("--strengths must be in [0, 1], got ", c.strengths[i]));
    for (std::size_t k = 0; k < i; ++k)
      if (c.strengths[k] == c.strengths[i])
        throw UsageError(cat("--strengths: ", c.strengths[i], " twice"));
  }
  // The figures and the filmstrip show the strongest transfer of the list.
  c.transfer.strength = *std::max_element(c.strengths.begin(), c.strengths.end());
  c.transfer.blend_outputs = a.count("blend-codes") == 0;
  c.figures = a.count("no-figures") == 0;
  c.probes = a.count("no-probes") == 0;
  c.probe_hop = a["probe-hop"].as<long>();
  if (c.probe_hop < 1) throw UsageError("--probe-hop must be at least 1");
  c.filmstrip_pairs = a["filmstrip-pairs"].as<long>();
  if (c.pairs < 1) throw UsageError(cat("--pairs must be at least 1, got ", c.pairs));
  if (c.trials < 1) throw UsageError(cat("--trials must be at least 1, got ", c.trials));
  if (c.transfer.hop < 1) throw UsageError("--hop must be at least 1");
  if (c.filmstrip_pairs < 0) throw UsageError("--filmstrip-pairs must be >= 0");
  c.progress = a.count("no-progress") == 0 && stderr_is_tty();
  c.command_line = joined_command_line(argc, argv);
  return true;
}

// A number written with 17 digits by an older checkpoint (0.10000000000000001)
// as the shortest text of the same double (0.1); anything else unchanged.
std::string shortest(const std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0') return text;
  char buf[32];
  return std::string(buf, std::to_chars(buf, buf + sizeof buf, v).ptr);
}

// The configuration values that tell the models of a table apart.
// The training configuration a model's checkpoint records (its config.* metadata).
std::string config_summary(const std::string& path) {
  // The training levers of issue 13 too (absent from older checkpoints, then left out).
  static const char* keys[] = {"hidden",
                               "content_dim",
                               "style_dim",
                               "content_segments",
                               "w_kl",
                               "lambda_adv",
                               "tau",
                               "beta",
                               "epochs",
                               "use_neutral_decoder",
                               "use_clustering",
                               "content_temperature",
                               "content_cross_style",
                               "w_vel",
                               "kl_per_window",
                               "w_swap",
                               "swap_keep",
                               "swap_fixed_encoders",
                               "rec_style_partner",
                               "w_foot",
                               "w_style_adv",
                               "style_adv_steps",
                               "confusable_contents",
                               "ema_decay"};
  const std::map<std::string, std::string> meta = io::Checkpoint::load(path).all_metadata();
  std::string s;
  for (const char* want : keys) {
    const auto it = meta.find(schema::config_key(want));
    if (it != meta.end()) s += (s.empty() ? "" : ", ") + it->first + "=" + shortest(it->second);
  }
  return s;
}

// The name of a model's row at a strength: the model's own name at 1 (as
// before strengths had rows), "self-reconstruction" at 0.
std::string strength_row_name(const std::string& model, double strength) {
  if (strength == 1.0) return model;
  if (strength == 0.0) return model + " self-reconstruction";
  char buf[32];
  return model + " strength " +
         std::string(buf, std::to_chars(buf, buf + sizeof buf, strength).ptr);
}

void log_row(const eval::RowResult& r) {
  spdlog::info(
      "{:<24} CRA {:5.1f} ± {:4.1f}  SRA {:5.1f} ± {:4.1f}  SRA-dyn {:5.1f} ± {:4.1f}  own style "
      "{:5.1f}",
      r.name, 100 * r.cra_stat.mean, 100 * r.cra_stat.std, 100 * r.sra_stat.mean,
      100 * r.sra_stat.std, 100 * r.sra_dyn_stat.mean, 100 * r.sra_dyn_stat.std,
      100 * r.own_style_stat.mean);
  if (r.has_cra_pos())
    spdlog::info("{:<24} CRA-2 (positions) {:5.1f} ± {:4.1f}  CRA both {:5.1f} ± {:4.1f}", "",
                 100 * r.cra_pos_stat.mean, 100 * r.cra_pos_stat.std, 100 * r.cra_both_stat.mean,
                 100 * r.cra_both_stat.std);
  if (r.checks.pairs > 0)
    spdlog::info(
        "{:<24} decisive checks pass on {:.1f}% of {} pairs, with the content judge {:.1f}%", "",
        100.0 * static_cast<double>(r.checks.all_passed) / static_cast<double>(r.checks.pairs),
        r.checks.pairs,
        100.0 * static_cast<double>(r.checks.judge_and_checks) /
            static_cast<double>(r.checks.pairs));
  if (r.grounding.pairs > 0)  // mean[0..3]: skate_planted, skate_floor, height_planted, heading
    spdlog::info("{:<24} skate {:.2f} cm/s on planted frames, height {:.2f} cm, heading {:.1f} deg",
                 "", r.grounding.mean[0], r.grounding.mean[2], r.grounding.mean[3]);
}

// --calibrate-checks: the checks' figures on the real (original) takes of the
// training split, the split their thresholds were chosen on.
int calibrate_checks(const EvalConfig& c) {
  const io::DataSetName& set = io::data_set_by_key(c.set);
  const std::string dir = io::find_set_dir(io::resolve_data_dir(c.data), set);
  spdlog::info("reading {} from {}", set.key, dir);
  const io::Dataset ds = io::Dataset::build(dir, set, io::DatasetOptions{});
  const std::vector<eval::EvalClip> clips = eval::split_clips(ds, io::Split::Train, dir, true);
  std::vector<eval::LabelledFeatures> takes;
  for (const eval::EvalClip& clip : clips) {
    takes.push_back({ds.contents()[static_cast<std::size_t>(clip.label.content)],
                     eval::decisive_features(clip.motion)});
  }
  const std::string md =
      cat("# Decisive-feature checks on the ", clips.size(), " original training takes of ",
          set.key, "\n\n", eval::check_calibration_markdown(takes));
  std::filesystem::create_directories(c.out);
  const std::string path = (std::filesystem::path(c.out) / "check-calibration.md").string();
  nmd::write_file_atomic(path, reinterpret_cast<const unsigned char*>(md.data()), md.size());
  std::fputs(md.c_str(), stdout);
  spdlog::info("written to {}", path);
  return 0;
}

}  // namespace

int cmd_eval(int argc, char** argv) {
  EvalConfig c;
  if (!parse_args(argc, argv, c)) return 0;
  const auto start = std::chrono::steady_clock::now();
  if (c.calibrate_checks) return calibrate_checks(c);

  // Missing inputs fail now, not after the data set and the calibration rows.
  for (const ModelArg& m : c.models) {
    const auto kind = std::filesystem::status(m.path).type();
    if (kind != std::filesystem::file_type::regular)
      throw IoError(cat("model ", m.name, ": ", m.path, ": ",
                        kind == std::filesystem::file_type::not_found ? "no such file"
                        : kind == std::filesystem::file_type::directory
                            ? "is a directory, not a file"
                            : "is not a regular file"));
  }
  eval::ClassifierSet classifiers = eval::load_classifiers(c.classifiers);
  classifiers.content->set_num_threads(c.threads);
  classifiers.style->set_num_threads(c.threads);
  classifiers.style_dyn->set_num_threads(c.threads);
  if (classifiers.content_pos) classifiers.content_pos->set_num_threads(c.threads);
  if (classifiers.data_set != c.set)
    throw UsageError(cat("the classifiers in ", c.classifiers, " were trained on ",
                         classifiers.data_set, ", not on --set ", c.set));

  const io::DataSetName& set = io::data_set_by_key(c.set);
  const std::string dir = io::find_set_dir(io::resolve_data_dir(c.data), set);
  spdlog::info("reading {} from {}", set.key, dir);
  const io::Dataset ds = io::Dataset::build(dir, set, io::DatasetOptions{});
  eval::check_layout(classifiers, ds.layout(), "data set " + dir);
  if (ds.contents() != classifiers.contents || ds.styles() != classifiers.styles)
    throw ValueError(cat("the label vocabularies of ", dir, " differ from the classifiers'"));

  const std::vector<eval::EvalClip> clips = eval::split_clips(ds, c.split, dir, true);
  std::vector<std::vector<eval::ClipPair>> trials =
      eval::sample_trials(eval::clip_labels(clips), c.pairs, c.trials, c.seed);
  spdlog::info("{} {} clips; {} trials of {} heterogeneous pairs (seed {})", clips.size(),
               io::split_name(c.split), c.trials, c.pairs, c.seed);

  eval::EvalReport report;
  report.command_line = c.command_line;
  report.date = utc_now();
  report.data_dir = dir;
  report.data_set = set.key;
  report.seed = c.seed;
  report.pairs = c.pairs;
  report.trials = c.trials;
  report.split = io::split_name(c.split);
  report.clips = static_cast<Index>(clips.size());
  for (const eval::EvalClip& clip : clips) report.clip_names.push_back(clip.name);
  report.clip_labels = eval::clip_labels(clips);
  std::vector<std::string> group_names;
  eval::content_groups(ds.contents(), &group_names);
  for (const eval::EvalClip& clip : clips)
    ++report.group_clips[group_names[static_cast<std::size_t>(clip.label.group)]];
  report.contents = ds.contents();
  report.styles = ds.styles();
  report.classifier_notes = classifiers.notes;
  report.files.push_back({"classifiers", c.classifiers, eval::sha256_file(c.classifiers)});
  if (!classifiers.content_pos)
    report.remarks.push_back(cat("no second content judge in ", c.classifiers,
                                 ": no CRA-2 column (docs/evaluation.md, the position judge)"));

  eval::Protocol protocol(classifiers, clips, trials);
  if (protocol.has_checks())
    report.check_definitions = eval::check_definitions(protocol.check_thresholds());
  else
    report.remarks.push_back(
        "no decisive-feature checks: the clips' skeleton has no hand joints the checks know");
  report.rows.push_back(protocol.real_mocap());
  report.rows.push_back(protocol.output_content_clip());
  report.rows.push_back(protocol.output_style_clip());
  report.rows.push_back(protocol.posture_swap_row(&ds.layout()));
  report.rows.push_back(protocol.still_pose_row(&ds.layout()));
  for (const eval::RowResult& r : report.rows) log_row(r);

  // SIGINT / SIGTERM: stops at the next pair and writes no report (exit 130 /
  // 143); figures already written are whole files (atomic).
  const StopScope stop;
  std::filesystem::create_directories(c.out);
  // The probes train on the training takes' codes (read once for all models).
  std::vector<eval::EvalClip> train_clips;
  if (c.probes && !c.models.empty()) {
    train_clips = eval::split_clips(ds, io::Split::Train, dir, true);
    report.probe_hop = c.probe_hop;
  }
  const bool tty = c.progress;
  for (const ModelArg& m : c.models) {
    stop_if_interrupted();
    const auto model_start = std::chrono::steady_clock::now();
    report.files.push_back({"model " + m.name, m.path, eval::sha256_file(m.path)});
    const std::unique_ptr<ClipModel> loaded = load_clip_model(m.path);
    eval::check_layout(classifiers, loaded->data.layout, "model " + m.path);
    // The data set here is read with the legacy features the classifiers
    // judge (DatasetOptions{}); a model on the canonical features has its own
    // statistics, so only a legacy model's mean is comparable with it.
    const bool comparable = !loaded->data.layout.canonical();
    const double stats_gap =
        comparable ? (loaded->data.mean - ds.mean()).cwiseAbs().maxCoeff() : 0.0;
    if (stats_gap > 1e-4)
      report.remarks.push_back(cat("model ", m.name,
                                   ": its z-score mean differs from the data "
                                   "set's by up to ",
                                   stats_gap, " (trained on another split or data?)"));
    report.model_configs[m.name] = config_summary(m.path);
    Stylizer stylizer(*loaded);
    // A row per strength on the same pairs, then the self-reconstruction
    // (strength 0) when the list lacks it: it costs one transfer per content
    // clip, not per pair.
    std::vector<double> strengths = c.strengths;
    if (std::find(strengths.begin(), strengths.end(), 0.0) == strengths.end())
      strengths.push_back(0.0);
    for (double strength : strengths) {
      TransferOptions options = c.transfer;
      options.strength = strength;
      const std::string name = strength_row_name(m.name, strength);
      eval::RowResult row =
          protocol.model_row(name, stylizer, ds.layout(), options, [&](Index done, Index total) {
            stop_if_interrupted();
            if (tty && (done % 10 == 0 || done == total)) {
              std::fprintf(stderr, "\r\033[K%s: %ld/%ld pairs", name.c_str(),
                           static_cast<long>(done), static_cast<long>(total));
              std::fflush(stderr);
            }
          });
      if (tty) std::fprintf(stderr, "\r\033[K");
      log_row(row);
      report.rows.push_back(std::move(row));
    }
    if (c.probes) {
      const auto probe_start = std::chrono::steady_clock::now();
      const eval::WindowCodes train = eval::window_codes(stylizer, train_clips, c.probe_hop);
      const eval::WindowCodes tested = eval::window_codes(stylizer, clips, c.probe_hop);
      std::vector<eval::ProbeResult> probes =
          eval::latent_probes(train, tested, static_cast<int>(ds.contents().size()),
                              static_cast<int>(ds.styles().size()));
      for (const eval::ProbeResult& p : probes)
        spdlog::info("{:<24} probe {:<16} {:5.1f}% (chance {:.1f}%)", m.name, p.name,
                     100 * p.accuracy, 100 * p.chance);
      spdlog::info(
          "{}: probes in {:.1f} s", m.name,
          std::chrono::duration<double>(std::chrono::steady_clock::now() - probe_start).count());
      report.probes.emplace_back(m.name, std::move(probes));
    }
    if (c.figures) {
      const std::string prefix = m.name + "-";
      for (const std::string& f : eval::write_latent_figures(
               stylizer, clips, ds.contents(), ds.styles(), m.name,
               (std::filesystem::path(c.out) / prefix).string(), c.transfer.hop)) {
        const std::string file = std::filesystem::path(f).filename().string();
        const bool content = file.find("content-pca") != std::string::npos;
        report.figures.push_back({file, cat(m.name, ": PCA of the ",
                                            content ? "content codes (every window), "
                                                      "coloured by content"
                                                    : "style codes (every clip), "
                                                      "coloured by style")});
      }
      if (c.filmstrip_pairs > 0) {
        const std::vector<eval::ClipPair>& first = trials.front();
        const std::vector<eval::ClipPair> shown(
            first.begin(),
            first.begin() + static_cast<std::ptrdiff_t>(std::min<Index>(
                                c.filmstrip_pairs, static_cast<Index>(first.size()))));
        const std::string file = prefix + "filmstrip.png";
        eval::write_filmstrip(stylizer, clips, shown, ds.contents(), ds.styles(), m.name,
                              (std::filesystem::path(c.out) / file).string(), c.transfer);
        report.figures.push_back(
            {file, cat(m.name, ": the first ", shown.size(),
                       " pairs of trial 1 (content clip, style clip, result; the first 96 "
                       "frames, every 8th)")});
        // The same pairs as BVH files and viewer pages (docs/viewer.md): an
        // index whose rows play content, style and result side by side.
        const std::filesystem::path pairs_dir = std::filesystem::path(c.out) / (prefix + "pairs");
        std::vector<view::IndexRow> rows;
        for (std::size_t k = 0; k < shown.size(); ++k) {
          const eval::EvalClip& cc = clips[static_cast<std::size_t>(shown[k].content_clip)];
          const eval::EvalClip& sc = clips[static_cast<std::size_t>(shown[k].style_clip)];
          const std::filesystem::path pd = pairs_dir / std::to_string(k + 1);
          std::filesystem::create_directories(pd);
          view::IndexRow page;
          page.content = (pd / (cc.name + ".bvh")).string();
          page.style = (pd / (sc.name + ".bvh")).string();
          page.result = (pd / (cc.name + "_as_" +
                               ds.styles()[static_cast<std::size_t>(sc.label.style)] + ".bvh"))
                            .string();
          io::write_bvh(page.content, cc.motion);
          io::write_bvh(page.style, sc.motion);
          io::write_bvh(page.result, stylizer.transfer(cc.motion, sc.motion, c.transfer));
          rows.push_back(std::move(page));
        }
        view::IndexOptions vo;
        vo.title = cat(m.name, ": the first ", rows.size(), " pairs of trial 1");
        try {
          const std::string index = view::write_index_page(pairs_dir.string(), rows, vo);
          report.figures.push_back(
              {std::filesystem::relative(index, c.out).string(),
               cat(m.name,
                   ": the same pairs in the browser (content, style and result side by "
                   "side, in 3-D)")});
        } catch (const Error& e) {  // e.g. no viewer bundle: the numbers are still good
          spdlog::warn("no viewer pages: {}", e.what());
        }
      }
    }
    spdlog::info(
        "{} done in {:.1f} s", m.name,
        std::chrono::duration<double>(std::chrono::steady_clock::now() - model_start).count());
  }
  stop_if_interrupted();
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  eval::write_report(c.out, report);
  spdlog::info("report written to {}/report.md and report.json in {:.1f} s", c.out, report.seconds);
  return 0;
}

}  // namespace nmd::tools
