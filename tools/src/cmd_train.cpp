// `nmd train`: trains an NMD model on a data set from the command line, with a
// progress line, periodic atomic checkpoints, Ctrl-C that saves and exits, and
// --resume that continues exactly where a checkpoint stopped. Under mpirun -np N
// it is one of N data-parallel processes (docs/distributed.md); process 0 logs.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "cli.hpp"
#include "commands.hpp"
#include "interrupt.hpp"
#include "nmd/core/error.hpp"
#include "nmd/core/write_file.hpp"
#include "nmd/io/data_path.hpp"
#include "nmd/io/dataset.hpp"
#include "nmd/io/model_data.hpp"
#include "nmd/io/safetensors.hpp"
#include "nmd/model/sampler.hpp"
#include "nmd/train/checkpoint.hpp"
#include "nmd/train/foot_contacts.hpp"
#include "nmd/train/run.hpp"

namespace nmd::tools {
namespace {

// The std floor of new models (docs/grounding.md): 0.01 is a rotation of about
// 1.1 degrees in a quaternion component, below which a channel's spread is
// mocap noise, not motion.
constexpr const char* kDefaultStdFloor = "0.01";

struct TrainConfig {
  std::string data, set = "bandai2", out, resume;
  std::string labels, joints;  // --labels labels.csv, --joints map.csv (own data)
  NmdConfig model;
  TrainOptions run;
  double validation = 0.1, test = 0.1;
  std::uint64_t split_seed = 0;
  double std_floor = 0;
  bool canonical = true;
  bool grounded = false;  // --grounded-channels
  bool progress = true;
  std::vector<std::string> given;  // the options on the command line (for --resume)
  bool given_option(const std::string& name) const {
    return std::find(given.begin(), given.end(), name) != given.end();
  }
};

bool parse_args(int argc, char** argv, TrainConfig& c) {
  cxxopts::Options o("nmd train", "Train an NMD model on a motion data set.");
  add_common_options(o);
  const NmdConfig d;
  o.add_options()("data", "data folder (default $NMD_DATA, then ../shared/data)",
                  cxxopts::value<std::string>()->default_value(""))(
      "set", "data set: bandai2, bandai1 or xia",
      cxxopts::value<std::string>()->default_value("bandai2"))(
      "labels",
      "labels file of your own data (columns file,content,style, optional split) for the BVH "
      "files in --data; replaces --set",
      cxxopts::value<std::string>()->default_value(""))(
      "joints", "joint map file (columns role,joint) for a skeleton whose names are not found",
      cxxopts::value<std::string>()->default_value(""))("out", "checkpoint to write (required)",
                                                        cxxopts::value<std::string>())(
      "epochs", "epochs of the schedule",
      cxxopts::value<int>()->default_value(std::to_string(d.epochs)))(
      "batch", "windows per batch (a multiple of 16)",
      cxxopts::value<long>()->default_value(std::to_string(d.batch)))(
      "seed", "seed of the initialisation, batches and noise",
      cxxopts::value<std::uint64_t>()->default_value("0"))(
      "resume", "continue the run saved in this checkpoint",
      cxxopts::value<std::string>()->default_value(""))(
      "checkpoint-minutes", "minutes between checkpoints (0: only at the end)",
      cxxopts::value<double>()->default_value("10"))(
      "max-iterations", "stop after this many iterations in total (-1: no limit)",
      cxxopts::value<long>()->default_value("-1"))(
      "check-every",
      "under mpirun: iterations between the checks that every process holds "
      "the same parameters (0: never)",
      cxxopts::value<long>()->default_value("100"))(
      "triplet-groups",
      "draw clustering partners within this many equal parts of the batch "
      "(0: one per process; a single process given N takes the steps of N processes)",
      cxxopts::value<long>()->default_value("0"))(
      "lambda-adv", "weight of the adversarial term",
      cxxopts::value<double>()->default_value(std::to_string(d.lambda_adv)))(
      "w-kl", "weight of the KL term", cxxopts::value<double>()->default_value("0.001"))(
      "tau", "clamp of L_neutral in the adversarial term",
      cxxopts::value<double>()->default_value(std::to_string(d.tau)))(
      "beta", "weight of the clustering losses",
      cxxopts::value<double>()->default_value(std::to_string(d.beta)))(
      "lr", "learning rate (encoders, main decoder)",
      cxxopts::value<double>()->default_value("0.001"))(
      "lr-neutral", "learning rate of the neutral decoder",
      cxxopts::value<double>()->default_value("0.005"))(
      "grid-styles", "styles per batch (a small data set of few styles: 2)",
      cxxopts::value<long>()->default_value(std::to_string(d.grid_styles)))(
      "grid-contents", "contents per batch (a small data set of few contents: 2)",
      cxxopts::value<long>()->default_value(std::to_string(d.grid_contents)))(
      "hidden", "hidden size of every recurrent layer",
      cxxopts::value<long>()->default_value(std::to_string(d.hidden)))(
      "content-segments", "content codes per window (a divisor of the window's 32 frames)",
      cxxopts::value<long>()->default_value(std::to_string(d.content_segments)))(
      "content-temperature",
      "L_cont as the supervised contrastive loss at this temperature, every other-content "
      "window of the batch a negative (0: the cosine triplet loss)",
      cxxopts::value<double>()->default_value("0"))(
      "content-cross-style",
      "with --content-temperature: a window's positives are the same-content windows of other "
      "styles only, so the content code gains nothing from carrying the style")(
      "w-vel", "weight of the velocity (frame-difference) reconstruction term",
      cxxopts::value<double>()->default_value("0"))(
      "kl-per-window", "weigh the KL per window (summed over its content codes), not per code")(
      "w-swap",
      "weight of the swapped-code term: decode each window's content with the style of a "
      "window of another style, then ask the re-encoded result to keep the content, take the "
      "style and decode back to the window (an iteration costs about twice as much)",
      cxxopts::value<double>()->default_value("0"))(
      "swap-keep",
      "with --w-swap: weight of its keep-the-content part (the re-encoded result's content "
      "code against the window's own, which carries the window's style too); 0 leaves the "
      "content to the cycle back to the window",
      cxxopts::value<double>()->default_value("1"))(
      "swap-fixed-encoders",
      "with --w-swap: the encoders that re-encode the swapped decode take no gradient from the "
      "term (fixed judges), so the decode itself must take the style")(
      "rec-style-partner",
      "reconstruct each window with the style code of another window of its style and another "
      "content, not its own (which is made from its motion)")(
      "w-style-adv",
      "weight of the style adversary's confusion term: a linear classifier learns the style "
      "from the content code in its own phase, and the content encoder is trained to leave it "
      "at chance (the cross-entropy of its prediction against uniform styles)",
      cxxopts::value<double>()->default_value("0"))(
      "style-adv-steps",
      "with --w-style-adv: the classifier's steps per iteration, on the same batch, before "
      "the content encoder is trained against it",
      cxxopts::value<long>()->default_value("1"))(
      "w-foot",
      "weight of the foot-speed term: on the frames where the training window's foot is "
      "planted, the squared error of the decoded foot's root-frame velocity (forward "
      "kinematics on the tape, in m/s) against the window's (reads every take's BVH file "
      "once, to label its contacts)",
      cxxopts::value<double>()->default_value("0"))(
      "ema-decay",
      "keep an exponential moving average of the weights with this decay per iteration "
      "(0.999: about the last 1,000 iterations), in the checkpoint beside the trained "
      "weights; `nmd export` ships the average (0: none)",
      cxxopts::value<double>()->default_value("0"))(
      "confusable-contents",
      "draw every batch's contents in confusable pairs: each content brings its nearest other "
      "content (by the distance of their mean training windows), so that the contents the codes "
      "confuse are negatives of each other in every batch")(
      "no-neutral-decoder", "ablation: no neutral phase and no adversarial term")(
      "no-clustering-loss", "ablation: no L_sty and L_cont")(
      "validation", "fraction of takes held out for validation",
      cxxopts::value<double>()->default_value("0.1"))(
      "test", "fraction of takes held out for testing",
      cxxopts::value<double>()->default_value("0.1"))(
      "split-seed", "seed of the split by take",
      cxxopts::value<std::uint64_t>()->default_value("0"))(
      "std-floor", "lower bound of a feature channel's std (docs/grounding.md)",
      cxxopts::value<double>()->default_value(kDefaultStdFloor))(
      "legacy-features",
      "the features of models before the canonical conventions: the root's world heading "
      "kept, first-frame quaternion signs (docs/grounding.md)")(
      "grounded-channels",
      "features gain the root in its facing frame (yaw rate, planar velocity, height) and a "
      "0/1 contact channel per foot joint, read by the encoders and predicted by the decoders "
      "(docs/grounding.md); what `nmd transfer --root model` integrates")(
      "w-contact",
      "with --grounded-channels: weight of an extra reconstruction MSE over the contact "
      "channels alone",
      cxxopts::value<double>()->default_value("0"))("no-progress",
                                                    "plain log lines even on a terminal");
  cxxopts::ParseResult a;
  if (!parse_or_help(o, argc, argv, a)) return false;
  apply_log_level(a);
  if (!a.count("out")) throw UsageError("--out is required (the checkpoint to write)");
  c.data = a["data"].as<std::string>();
  c.set = a["set"].as<std::string>();
  c.labels = a["labels"].as<std::string>();
  c.joints = a["joints"].as<std::string>();
  if (!c.labels.empty() && a.count("set")) throw UsageError("--labels replaces --set");
  if (!c.labels.empty() && c.data.empty())
    throw UsageError("--labels needs --data, the folder of the BVH files it names");
  c.out = a["out"].as<std::string>();
  c.resume = a["resume"].as<std::string>();
  c.model.epochs = a["epochs"].as<int>();
  c.model.batch = a["batch"].as<long>();
  c.model.lambda_adv = a["lambda-adv"].as<double>();
  c.model.w_kl = a["w-kl"].as<double>();
  c.model.tau = a["tau"].as<double>();
  c.model.beta = a["beta"].as<double>();
  c.model.lr = a["lr"].as<double>();
  c.model.lr_neutral = a["lr-neutral"].as<double>();
  c.model.hidden = a["hidden"].as<long>();
  c.model.grid_styles = a["grid-styles"].as<long>();
  c.model.grid_contents = a["grid-contents"].as<long>();
  c.model.content_segments = a["content-segments"].as<long>();
  c.model.use_neutral_decoder = a.count("no-neutral-decoder") == 0;
  c.model.use_clustering = a.count("no-clustering-loss") == 0;
  c.model.content_temperature = a["content-temperature"].as<double>();
  c.model.content_cross_style = a.count("content-cross-style") != 0;
  c.model.w_vel = a["w-vel"].as<double>();
  c.model.kl_per_window = a.count("kl-per-window") != 0;
  c.model.w_swap = a["w-swap"].as<double>();
  c.model.swap_keep = a["swap-keep"].as<double>();
  c.model.swap_fixed_encoders = a.count("swap-fixed-encoders") != 0;
  c.model.rec_style_partner = a.count("rec-style-partner") != 0;
  c.model.w_style_adv = a["w-style-adv"].as<double>();
  c.model.style_adv_steps = a["style-adv-steps"].as<long>();
  c.model.w_foot = a["w-foot"].as<double>();
  c.model.confusable_contents = a.count("confusable-contents") != 0;
  c.model.w_contact = a["w-contact"].as<double>();
  c.model.ema_decay = a["ema-decay"].as<double>();
  c.grounded = a.count("grounded-channels") != 0;
  c.run.out = c.out;
  c.run.seed = a["seed"].as<std::uint64_t>();
  c.run.threads = thread_count(a);
  c.run.checkpoint_minutes = a["checkpoint-minutes"].as<double>();
  c.run.max_iterations = a["max-iterations"].as<long>();
  if (c.run.max_iterations < -1)
    throw UsageError(
        cat("--max-iterations must be -1 (no limit) or at least 0, got ", c.run.max_iterations));
  c.run.check_every = a["check-every"].as<long>();
  c.run.triplet_groups = a["triplet-groups"].as<long>();
  if (c.run.check_every < 0) throw UsageError("--check-every must be >= 0");
  if (c.run.triplet_groups < 0) throw UsageError("--triplet-groups must be >= 0");
  c.run.command_line = joined_command_line(argc, argv);
  c.validation = a["validation"].as<double>();
  c.test = a["test"].as<double>();
  c.split_seed = a["split-seed"].as<std::uint64_t>();
  c.std_floor = a["std-floor"].as<double>();
  c.canonical = a.count("legacy-features") == 0;
  if (!(c.std_floor > 0) || !std::isfinite(c.std_floor))
    throw UsageError("--std-floor must be a positive number");
  if (!c.resume.empty() &&
      (a.count("std-floor") || a.count("legacy-features") || a.count("grounded-channels")))
    throw UsageError(
        "--std-floor, --legacy-features and --grounded-channels are the resumed checkpoint's own");
  if (c.grounded && !c.canonical)
    throw UsageError("--grounded-channels needs the canonical features (drop --legacy-features)");
  if (c.resume.empty() && c.model.w_contact > 0 && !c.grounded)
    throw UsageError("--w-contact needs --grounded-channels (the contact channels it weighs)");
  c.progress = a.count("no-progress") == 0 && stderr_is_tty();
  for (const auto& kv : a.arguments()) c.given.push_back(kv.key());
  if (!(c.run.checkpoint_minutes >= 0) || !std::isfinite(c.run.checkpoint_minutes))
    throw UsageError("--checkpoint-minutes must be a finite number >= 0");
  return true;
}

// --resume continues the checkpoint's run, whose model and schedule are its
// own: a given option that differs from the checkpoint's is refused, naming
// it; --epochs alone may change (to lengthen the schedule) and says so. An
// option not given takes the checkpoint's value, --epochs too.
void check_resume_options(TrainConfig& c, const io::Checkpoint& ckpt) {
  const auto m = ckpt.all_metadata();
  const NmdConfig had = config_from_metadata({m.begin(), m.end()});
  auto same = [&](const char* option, const auto& had_value, const auto& given_value) {
    if (!c.given_option(option) || had_value == given_value) return;
    throw UsageError(fmt::format(
        "--{} {} differs from the resumed checkpoint's {} ({}): a resumed run keeps its "
        "model and schedule; drop the option, or start a new run without --resume",
        option, given_value, had_value, c.resume));
  };
  const NmdConfig& g = c.model;
  same("hidden", had.hidden, g.hidden);
  same("batch", had.batch, g.batch);
  same("content-segments", had.content_segments, g.content_segments);
  same("lambda-adv", had.lambda_adv, g.lambda_adv);
  same("w-kl", had.w_kl, g.w_kl);
  same("tau", had.tau, g.tau);
  same("beta", had.beta, g.beta);
  same("lr", had.lr, g.lr);
  same("lr-neutral", had.lr_neutral, g.lr_neutral);
  same("content-temperature", had.content_temperature, g.content_temperature);
  same("w-vel", had.w_vel, g.w_vel);
  same("w-swap", had.w_swap, g.w_swap);
  same("swap-keep", had.swap_keep, g.swap_keep);
  same("w-style-adv", had.w_style_adv, g.w_style_adv);
  same("style-adv-steps", had.style_adv_steps, g.style_adv_steps);
  same("w-foot", had.w_foot, g.w_foot);
  c.model.w_foot = had.w_foot;  // the resumed run's term decides whether contacts load
  same("w-contact", had.w_contact, g.w_contact);
  same("ema-decay", had.ema_decay, g.ema_decay);
  // A flag given on --resume must agree with the checkpoint's run: `differs`
  // is true when it does not, `had_instead` says what the run does instead.
  struct FlagCheck {
    const char* option;
    bool differs;
    const char* had_instead;
  };
  const FlagCheck flags[] = {
      {"content-cross-style", !had.content_cross_style,
       "takes every same-content window as a positive"},
      {"swap-fixed-encoders", !had.swap_fixed_encoders,
       "trains the encoders on the swapped-code term"},
      {"rec-style-partner", !had.rec_style_partner,
       "reconstructs each window with its own style code"},
      {"confusable-contents", !had.confusable_contents,
       "draws its batches' contents independently"},
      {"kl-per-window", !had.kl_per_window, "weighs the KL per code"},
      {"no-neutral-decoder", had.use_neutral_decoder, "has a neutral decoder"},
      {"no-clustering-loss", had.use_clustering, "trains with the clustering losses"},
  };
  for (const FlagCheck& f : flags)
    if (c.given_option(f.option) && f.differs)
      throw UsageError(cat("--", f.option, ": the resumed checkpoint ", c.resume, " ",
                           f.had_instead, "; start a new run without --resume"));
  if (c.given_option("seed") && ckpt.has("train.counters")) {
    const auto seed = static_cast<std::uint64_t>(ckpt.int64s("train.counters", 5)[4]);
    same("seed", seed, c.run.seed);
  }
  if (!c.given_option("epochs"))
    c.model.epochs = had.epochs;
  else if (had.epochs != c.model.epochs)
    spdlog::info("--epochs {} replaces the resumed checkpoint's {}", c.model.epochs, had.epochs);
}

// " vel X" when the velocity term is trained (w_vel > 0), " swap X" when the
// swapped-code term is (w_swap > 0), " foot X" when the foot-speed term is
// (w_foot > 0; 0 on a batch without planted feet), " sadv X sclf Y" when the style
// adversary is (w_style_adv > 0: L_conf, then D's own cross-entropy),
// " contact X" when the contact rows' own MSE is (w_contact > 0), else nothing.
std::string lever_text(const IterationLosses& l) {
  std::string out;
  char buf[48];
  if (l.vel != 0) {
    std::snprintf(buf, sizeof buf, " vel %.4f", l.vel);
    out += buf;
  }
  if (l.swap != 0) {
    std::snprintf(buf, sizeof buf, " swap %.4f", l.swap);
    out += buf;
  }
  if (l.foot != 0) {
    std::snprintf(buf, sizeof buf, " foot %.4f", l.foot);
    out += buf;
  }
  if (l.style_adv != 0 || l.style_clf != 0) {
    std::snprintf(buf, sizeof buf, " sadv %.4f sclf %.4f", l.style_adv, l.style_clf);
    out += buf;
  }
  if (l.contact != 0) {
    std::snprintf(buf, sizeof buf, " contact %.4f", l.contact);
    out += buf;
  }
  return out;
}

std::string losses_text(const IterationLosses& l) {
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "rec %.4f kl %.3f neutral %.4f adv %.4f sty %.3f cont %.3f%s total %.4f", l.rec,
                l.kl, l.neutral, l.adv, l.sty, l.cont, lever_text(l).c_str(), l.total);
  return buf;
}

std::string duration_text(double seconds) {
  char buf[32];
  const long s = static_cast<long>(seconds);
  std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  return buf;
}

int train(Distributed& dist, int argc, char** argv) {
  TrainConfig c;
  if (!parse_args(argc, argv, c)) return 0;
  if (!dist.root()) spdlog::set_level(spdlog::level::err);  // process 0 alone reports
  c.run.distributed = &dist;
  if (c.resume.empty()) {  // before the data loads (a resumed run checks its own config)
    NmdConfig probe = c.model;
    probe.features = 12;  // the sizes the data set gives; every option is checked now
    if (probe.w_contact > 0) probe.contact_channels = 4;
    if (probe.w_style_adv > 0) probe.style_classes = 2;
    probe.validate();
    check_batch_parts(c.model, c.run.triplet_groups == 0 ? dist.size() : c.run.triplet_groups);
  }

  const io::DataSetName set = c.labels.empty() ? io::data_set_by_key(c.set) : io::labels_data_set();
  const std::string dir =
      c.labels.empty() ? io::find_set_dir(io::resolve_data_dir(c.data), set) : c.data;
  io::DatasetOptions dopt;
  if (!c.labels.empty()) dopt.labels = io::read_label_table(c.labels);
  if (!c.joints.empty()) dopt.joint_map = io::read_joint_map_file(c.joints);
  dopt.windows.length = static_cast<int>(c.model.frames);
  dopt.splits.validation = c.validation;
  dopt.splits.test = c.test;
  dopt.splits.seed = c.split_seed;
  dopt.canonical = c.canonical;
  dopt.std_floor = c.std_floor;
  dopt.grounded = c.grounded;
  if (!c.resume.empty()) {  // the features the checkpoint was trained on
    // The whole checkpoint is validated now, before the data set is read.
    if (!load_checkpoint(c.resume).state)
      throw IoError(cat("checkpoint ", c.resume,
                        ": has no training state to resume from (it is a model only)"));
    const io::Checkpoint ckpt = io::Checkpoint::load(c.resume);
    check_resume_options(c, ckpt);
    const io::FeatureOptions f = io::read_feature_options(ckpt);
    dopt.canonical = f.canonical;
    dopt.std_floor = f.std_floor;
    dopt.grounded = f.grounded;
  }
  // --out must be writable now, not after hours of training (a missing
  // folder, a folder or device at its name, an input); --out = --resume is
  // the usual way to continue a run in place.
  if (dist.root()) check_can_write(c.out);
  spdlog::info("reading {} from {}", set.key, dir);
  const io::Dataset ds = io::Dataset::build(dir, set, dopt);
  spdlog::info(
      "{} takes ({} skipped), {} windows, D = {}, {} features, std floor {:g}, {} in {:.2f} s",
      ds.takes().size(), ds.skipped().size(), ds.windows().size(), ds.dim(),
      dopt.grounded    ? "canonical + grounded"
      : dopt.canonical ? "canonical"
                       : "legacy",
      dopt.std_floor, ds.loaded_from_cache() ? "loaded from the cache" : "built",
      ds.build_seconds());
  c.model.features = ds.dim();
  c.model.contact_channels = ds.layout().contact_dim();
  if (c.resume.empty() && c.model.w_style_adv > 0) {
    // The style adversary tells apart the data set's styles.
    c.model.style_classes = static_cast<Index>(ds.styles().size());
    spdlog::info("style adversary: a classifier of the {} styles, weight {:g}",
                 c.model.style_classes, c.model.w_style_adv);
  }
  TrainingData data = training_data_from(ds, set.key);
  if (c.model.w_foot > 0) {
    const auto start = std::chrono::steady_clock::now();
    add_foot_contacts(data, ds);
    spdlog::info("foot-speed term: contacts of {} takes labelled in {:.1f} s, weight {:g}",
                 ds.takes().size(),
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
                 c.model.w_foot);
  }
  if (!dist.root()) data.validation.clear();  // process 0 alone validates
  spdlog::info("training on {} windows, validating on {} batches", data.styles.size(),
               data.validation.size());

  TrainingRun run(std::move(data), c.model, c.run, c.resume);
  if (!run.content_partners().empty()) {
    const auto& names = ds.contents();
    const auto name = [&](int k) {
      return k >= 0 && static_cast<std::size_t>(k) < names.size()
                 ? names[static_cast<std::size_t>(k)]
                 : std::to_string(k);
    };
    std::string pairs;
    for (std::size_t k = 0; k < run.content_partners().size(); ++k)
      pairs +=
          fmt::format("{}{} -> {}", k == 0 ? "" : ", ", name(static_cast<int>(k)),
                      run.content_partners()[k] < 0 ? "none" : name(run.content_partners()[k]));
    spdlog::info("confusable contents (each batch's contents come with their partners): {}", pairs);
  }
  if (!c.resume.empty())
    spdlog::info("resuming {} at epoch {} step {} ({} iterations done)", c.resume,
                 run.state().epoch, run.state().step, run.state().iterations);
  if (dist.size() > 1) {
    const Index b = run.model().config().batch;  // a resumed run's own batch
    spdlog::info("data parallel: {} processes, {} clips each of every batch of {}", dist.size(),
                 b / dist.size(), b);
  }
  const bool tty = c.progress;
  run.on_progress = [tty](const Progress& p) {
    const IterationLosses& l = p.losses;  // every term to float precision, for comparisons
    spdlog::debug(
        "iteration {}: rec {:.7g} kl {:.7g} neutral {:.7g} neutral' {:.7g} adv {:.7g} "
        "sty {:.7g} cont {:.7g} total {:.7g} norm_neutral {:.7g} norm_coupled {:.7g}",
        p.iterations, l.rec, l.kl, l.neutral, l.neutral_coupled, l.adv, l.sty, l.cont, l.total,
        l.norm_neutral, l.norm_coupled);
    if (!tty && p.step != p.steps && p.iterations % 50 != 0) return;
    const std::string line = fmt::format("epoch {}/{} step {}/{} | {:.0f} clips/s | ETA {} | {}",
                                         p.epoch + 1, p.epochs, p.step, p.steps, p.clips_per_second,
                                         duration_text(p.eta_seconds), losses_text(p.losses));
    if (tty) {
      std::fprintf(stderr, "\r\033[K%s", line.c_str());
      std::fflush(stderr);
    } else {
      spdlog::info("{}", line);
    }
  };
  run.on_epoch = [tty](const EpochSummary& e) {
    if (tty) std::fprintf(stderr, "\r\033[K");
    spdlog::info("epoch {} done in {:.1f} s: mean {} | validation rec {:.4f}{}", e.epoch + 1,
                 e.seconds, losses_text(e.mean), e.validation_rec,
                 e.validation_rec_average >= 0
                     ? fmt::format(", weight average {:.4f}", e.validation_rec_average)
                     : "");
  };
  run.on_checkpoint = [tty](const std::string& path) {
    if (tty) std::fprintf(stderr, "\r\033[K");
    spdlog::info("checkpoint written: {}", path);
  };
  run.on_checkpoint_failed = [tty](const std::string& path, const std::string& why) {
    if (tty) std::fprintf(stderr, "\r\033[K");
    spdlog::warn(
        "checkpoint not written ({}); {} keeps the last good one, retrying at the next "
        "period",
        why, path);
  };

  // SIGINT / SIGTERM: the run stops at the next iteration, saves and exits 130 / 143.
  const StopScope stop;
  const std::int64_t first_iteration = run.state().iterations;
  const double first_seconds = run.state().elapsed_seconds;
  RunEnd end;
  try {
    end = run.run(&stop.flag());
  } catch (const ValueError& e) {
    if (tty) std::fprintf(stderr, "\n");
    throw ValueError(cat("training stopped at epoch ", run.state().epoch + 1, " step ",
                         run.state().step, ": ", e.what(),
                         "; the last good checkpoint (if any) is ", c.out));
  }
  if (tty) std::fprintf(stderr, "\n");
  const char* how = end == RunEnd::Finished  ? "finished"
                    : end == RunEnd::Stopped ? "interrupted"
                                             : "paused";
  spdlog::info("training {} after {} iterations ({} epochs) in {}; checkpoint {}", how,
               run.state().iterations, run.state().epoch,
               duration_text(run.state().elapsed_seconds), c.out);
  const double done = static_cast<double>(run.state().iterations - first_iteration);
  const double seconds = run.state().elapsed_seconds - first_seconds;
  if (done > 0 && seconds > 0)
    spdlog::info("this session: {:.0f} iterations in {:.2f} s, {:.1f} clips/s", done, seconds,
                 done * static_cast<double>(run.model().config().batch) / seconds);
  if (dist.size() > 1 && done > 0) {
    // The time includes waiting for the slowest process to reach the reduction.
    const ReduceStats& r = dist.stats();
    spdlog::info("gradient allreduce: {} calls, {:.0f} bytes and {:.3f} ms per iteration", r.calls,
                 static_cast<double>(r.bytes) / done, r.seconds * 1e3 / done);
  }
  // Under mpirun another process's signal stopped this one too: it exits 0.
  return end == RunEnd::Stopped && interrupt_signal() != 0 ? interrupted_exit_code() : 0;
}

}  // namespace

// Under mpirun: a usage error (options, a batch that cannot be split) arises on
// every process alike before any collective, so each says why and exits 2
// (mpirun ends the job at the first non-zero exit, so no one process can be
// trusted to be the one that prints). Any other error may hit one process
// alone and leave the others waiting in the next collective: it ends the
// whole job (MPI_Abort) with exit 1.
int cmd_train(int argc, char** argv) {
  Distributed dist(nullptr, nullptr);
  try {
    return train(dist, argc, argv);
  } catch (const UsageError&) {
    throw;  // main prints it and exits 2
  } catch (const std::exception& e) {
    if (dist.size() == 1) throw;
    std::fprintf(stderr, "nmd train: error on process %d of %d: %s\n", dist.rank(), dist.size(),
                 e.what());
    std::fflush(stderr);
    dist.abort_job(1);
    throw;
  }
}

}  // namespace nmd::tools
