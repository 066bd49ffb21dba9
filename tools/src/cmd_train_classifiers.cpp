// `nmd train-classifiers`: trains the evaluation's content, style and
// style-dynamics classifiers and the second content judge (joint positions,
// position_features.hpp) on the training windows of a data set, selects each
// by its validation accuracy, reports the test accuracy (the "real mocap" row)
// and writes the four into one safetensors file. With --base the first three
// are copied unchanged from an existing file and only the position judge trains.
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdio>
#include <functional>

#include "cli.hpp"
#include "commands.hpp"
#include "nmd/core/error.hpp"
#include "nmd/core/write_file.hpp"
#include "nmd/eval/classifier_set.hpp"
#include "nmd/eval/position_features.hpp"
#include "nmd/eval/report.hpp"
#include "nmd/eval/train_classifier.hpp"
#include "nmd/io/data_path.hpp"
#include "nmd/io/dataset.hpp"

namespace nmd::tools {
namespace {

struct TrainClassifiersConfig {
  std::string data, set = "bandai2", out, base;
  eval::ClassifierTrainOptions train;
  std::string command_line;
  bool progress = true;
};

bool parse_args(int argc, char** argv, TrainClassifiersConfig& c) {
  cxxopts::Options o("nmd train-classifiers",
                     "Train the content, style and style-dynamics classifiers of nmd eval on the\n"
                     "training split of a data set (split seed 0, as nmd train).\n"
                     "  nmd train-classifiers --out C.safetensors [--data DIR] [--epochs N]\n"
                     "  nmd train-classifiers --base OLD.safetensors --out NEW.safetensors  (the "
                     "position judge only)");
  add_common_options(o);
  const eval::ClassifierTrainOptions d;
  o.add_options()("out", "classifier file to write (required)", cxxopts::value<std::string>())(
      "data", "data folder (default $NMD_DATA, then ../shared/data)",
      cxxopts::value<std::string>()->default_value(""))(
      "set", "data set: bandai2, bandai1 or xia",
      cxxopts::value<std::string>()->default_value("bandai2"))(
      "epochs", "epochs per classifier (the best validation epoch is kept)",
      cxxopts::value<int>()->default_value(std::to_string(d.epochs)))(
      "seed", "seed of the initialisation and the batch order",
      cxxopts::value<std::uint64_t>()->default_value("0"))(
      "hidden", "GRU hidden size", cxxopts::value<long>()->default_value(std::to_string(d.hidden)))(
      "batch", "windows per batch", cxxopts::value<long>()->default_value(std::to_string(d.batch)))(
      "lr", "Adam learning rate", cxxopts::value<double>()->default_value("0.002"))(
      "base",
      "copy the content, style and style_dyn classifiers (statistics, vocabularies, notes) from "
      "this file unchanged and train only the position content judge",
      cxxopts::value<std::string>()->default_value(""))("no-progress",
                                                        "plain log lines even on a terminal");
  cxxopts::ParseResult a;
  if (!parse_or_help(o, argc, argv, a)) return false;
  apply_log_level(a);
  if (!a.count("out")) throw UsageError("--out is required (the classifier file to write)");
  c.out = a["out"].as<std::string>();
  c.data = a["data"].as<std::string>();
  c.set = a["set"].as<std::string>();
  c.base = a["base"].as<std::string>();
  c.train.epochs = a["epochs"].as<int>();
  c.train.seed = a["seed"].as<std::uint64_t>();
  c.train.hidden = a["hidden"].as<long>();
  c.train.batch = a["batch"].as<long>();
  c.train.lr = a["lr"].as<double>();
  c.train.threads = thread_count(a);
  if (c.train.epochs < 1)
    throw UsageError(cat("--epochs must be at least 1, got ", c.train.epochs));
  if (c.train.hidden < 1)
    throw UsageError(cat("--hidden must be at least 1, got ", c.train.hidden));
  if (c.train.batch < 1) throw UsageError(cat("--batch must be at least 1, got ", c.train.batch));
  if (!(c.train.lr > 0)) throw UsageError(cat("--lr must be positive, got ", c.train.lr));
  c.progress = a.count("no-progress") == 0 && stderr_is_tty();
  c.command_line = joined_command_line(argc, argv);
  return true;
}

std::string percent(double x) {
  return fmt::format("{:.1f}", 100.0 * x);
}

// The progress line (on a terminal) and the log line per epoch of one
// classifier's training.
std::function<void(const eval::ClassifierProgress&)> progress_line(const char* name, bool tty) {
  return [name, tty](const eval::ClassifierProgress& p) {
    if (!tty) return;
    std::fprintf(stderr, "\r\033[K%s epoch %d/%d step %ld/%ld | loss %.4f acc %.3f", name,
                 p.epoch + 1, p.epochs, static_cast<long>(p.step), static_cast<long>(p.steps),
                 p.loss, p.accuracy);
    std::fflush(stderr);
  };
}

std::function<void(const eval::ClassifierEpoch&)> epoch_line(const char* name, bool tty) {
  return [name, tty](const eval::ClassifierEpoch& e) {
    if (tty) std::fprintf(stderr, "\r\033[K");
    spdlog::info("{} epoch {}: loss {:.4f}, training accuracy {}%, validation {}% ({:.1f} s)", name,
                 e.epoch + 1, e.loss, percent(e.train_accuracy), percent(e.validation_accuracy),
                 e.seconds);
  };
}

}  // namespace

int cmd_train_classifiers(int argc, char** argv) {
  TrainClassifiersConfig c;
  if (!parse_args(argc, argv, c)) return 0;
  const auto start = std::chrono::steady_clock::now();
  check_can_write(c.out);  // now, not after the three classifiers have trained

  const io::DataSetName& set = io::data_set_by_key(c.set);
  const std::string dir = io::find_set_dir(io::resolve_data_dir(c.data), set);
  spdlog::info("reading {} from {}", set.key, dir);
  const io::Dataset ds = io::Dataset::build(dir, set, io::DatasetOptions{});
  const std::vector<Index> train = ds.window_ids(io::Split::Train);
  const std::vector<Index> validation = ds.window_ids(io::Split::Validation);
  const std::vector<Index> test = ds.window_ids(io::Split::Test);
  spdlog::info("{} takes, D = {}; windows: {} training, {} validation, {} test", ds.takes().size(),
               ds.dim(), train.size(), validation.size(), test.size());

  eval::ClassifierSet out;
  const bool from_base = !c.base.empty();
  if (from_base) {
    out = eval::load_classifiers(c.base);
    if (out.data_set != set.key)
      throw UsageError(
          cat("--base ", c.base, " was trained on ", out.data_set, ", not on --set ", set.key));
    eval::check_layout(out, ds.layout(), "data set " + dir);
    if (ds.contents() != out.contents || ds.styles() != out.styles)
      throw ValueError(cat("the label vocabularies of ", dir, " differ from ", c.base, "'s"));
    if (out.frames != ds.window_length())
      throw ValueError(cat(c.base, " reads windows of ", out.frames, " frames, the data set ",
                           ds.window_length()));
    out.content_pos.reset();
    spdlog::info("content, style and style_dyn copied unchanged from {}", c.base);
    out.notes["base"] = c.base;
    out.notes["base.sha256"] = eval::sha256_file(c.base);
  } else {
    out.stats = eval::input_stats(ds, train);
    out.contents = ds.contents();
    out.styles = ds.styles();
    out.rotating_joints = eval::rotating_joint_names(ds.layout());
    out.data_set = set.key;
    out.frames = ds.window_length();
    out.hop = 8;
  }

  struct Job {
    const char* name;
    eval::Target target;
    eval::ClassifierInput input;
    std::unique_ptr<eval::MotionClassifier>* slot;
  };
  const Job jobs[] = {
      {"content", eval::Target::Content, eval::ClassifierInput::Posture, &out.content},
      {"style", eval::Target::Style, eval::ClassifierInput::Posture, &out.style},
      {"style_dyn", eval::Target::Style, eval::ClassifierInput::Dynamics, &out.style_dyn},
  };
  const std::vector<int> test_takes = eval::split_takes(ds, io::Split::Test, false);
  const bool tty = c.progress;
  for (const Job& job : jobs) {
    if (from_base) break;
    spdlog::info("training the {} classifier ({} labels, {} input)", job.name,
                 eval::target_name(job.target), eval::input_name(job.input));
    const auto on_progress = progress_line(job.name, tty);
    const auto on_epoch = epoch_line(job.name, tty);
    eval::TrainedClassifier t =
        eval::train_classifier(ds, job.name, job.target, job.input, out.stats, train, validation,
                               c.train, on_progress, on_epoch);
    const double window_acc = eval::window_accuracy(*t.net, ds, test, job.target, out.stats);
    const double clip_acc =
        eval::take_accuracy(*t.net, ds, test_takes, job.target, out.stats, out.hop);
    spdlog::info(
        "{}: epoch {} kept (validation {}%); test accuracy {}% per window, {}% per take "
        "({} takes)",
        job.name, t.best_epoch + 1, percent(t.validation_accuracy), percent(window_acc),
        percent(clip_acc), test_takes.size());
    const std::string n = job.name;
    out.notes[n + ".best_epoch"] = std::to_string(t.best_epoch + 1);
    out.notes[n + ".validation_window_accuracy"] = fmt::format("{:.4f}", t.validation_accuracy);
    out.notes[n + ".test_window_accuracy"] = fmt::format("{:.4f}", window_acc);
    out.notes[n + ".test_take_accuracy"] = fmt::format("{:.4f}", clip_acc);
    *job.slot = std::move(t.net);
  }

  // The second content judge: the same windows, read as joint positions in the
  // pelvis' facing frame (position_features.hpp) from the BVH files.
  {
    const auto read_start = std::chrono::steady_clock::now();
    const std::vector<Matrix> pos_takes = eval::position_takes(ds, dir, out.rotating_joints);
    spdlog::info(
        "position features of {} takes (P = {}) in {:.1f} s", pos_takes.size(),
        pos_takes.front().rows(),
        std::chrono::duration<double>(std::chrono::steady_clock::now() - read_start).count());
    out.pos_stats = eval::position_stats(ds, pos_takes, train);
    const eval::WindowSource source = eval::position_source(ds, pos_takes, eval::Target::Content);
    const char* name = "content_pos";
    spdlog::info("training the {} classifier (content labels, posture input on positions)", name);
    const auto on_progress = progress_line(name, tty);
    const auto on_epoch = epoch_line(name, tty);
    eval::TrainedClassifier t =
        eval::train_classifier(source, name, eval::ClassifierInput::Posture, out.pos_stats, train,
                               validation, c.train, on_progress, on_epoch);
    auto take_acc = [&](const std::vector<int>& takes) {
      Index hits = 0;
      for (int k : takes)
        hits += t.net->classify_clip(pos_takes[static_cast<std::size_t>(k)], out.pos_stats,
                                     out.hop) == ds.takes()[static_cast<std::size_t>(k)].content;
      return takes.empty() ? -1.0 : static_cast<double>(hits) / static_cast<double>(takes.size());
    };
    const std::vector<int> validation_takes = eval::split_takes(ds, io::Split::Validation, false);
    const double val_take_acc = take_acc(validation_takes);
    const double window_acc = eval::window_accuracy(*t.net, source, test, out.pos_stats);
    const double clip_acc = take_acc(test_takes);
    spdlog::info(
        "{}: epoch {} kept (validation {}% per window, {}% per take of {}); test accuracy {}% "
        "per window, {}% per take ({} takes)",
        name, t.best_epoch + 1, percent(t.validation_accuracy), percent(val_take_acc),
        validation_takes.size(), percent(window_acc), percent(clip_acc), test_takes.size());
    const std::string n = name;
    out.notes[n + ".best_epoch"] = std::to_string(t.best_epoch + 1);
    out.notes[n + ".validation_window_accuracy"] = fmt::format("{:.4f}", t.validation_accuracy);
    out.notes[n + ".validation_take_accuracy"] = fmt::format("{:.4f}", val_take_acc);
    out.notes[n + ".test_window_accuracy"] = fmt::format("{:.4f}", window_acc);
    out.notes[n + ".test_take_accuracy"] = fmt::format("{:.4f}", clip_acc);
    out.notes[n + ".features"] = eval::kPositionFeatures;
    out.content_pos = std::move(t.net);
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  // With --base the first three nets keep the notes of the run that trained
  // them; this run's are under content_pos.*.
  const std::string run = from_base ? "content_pos." : "";
  out.notes[run + "command"] = c.command_line;
  out.notes[run + "date"] = utc_now();
  out.notes[run + "seconds"] = fmt::format("{:.1f}", seconds);
  out.notes[run + "epochs"] = std::to_string(c.train.epochs);
  out.notes[run + "seed"] = std::to_string(c.train.seed);
  out.notes["split"] = "split seed 0, validation 0.1, test 0.1 of the takes of every cell";
  eval::save_classifiers(c.out, out);
  spdlog::info("classifiers written to {} in {:.1f} s", c.out, seconds);
  return 0;
}

}  // namespace nmd::tools
