// The classifiers: input preparation (the dynamics input has no posture left),
// clip windows, the file round trip, and training on a small real subset of
// Bandai-Namco set 2, which must learn well above chance.
#include <catch2/catch.hpp>
#include <filesystem>

#include "io/motion_data.hpp"
#include "io/scratch.hpp"
#include "nmd/core/error.hpp"
#include "nmd/core/random.hpp"
#include "nmd/eval/classifier_set.hpp"
#include "nmd/eval/train_classifier.hpp"
#include "nmd/io/data_path.hpp"

using namespace nmd;
using namespace nmd::eval;
namespace fs = std::filesystem;

namespace {

InputStats unit_stats(Index d) {
  InputStats s;
  s.mean = Vector::Constant(d, 0.5f);
  s.stddev = Vector::Constant(d, 2.0f);
  s.dyn_std = Vector::Constant(d, 0.25f);
  return s;
}

}  // namespace

TEST_CASE("posture input z-scores, dynamics input removes each window's mean",
          "[eval][classifier]") {
  Rng rng(1);
  const Index d = 4, t = 5, b = 3;
  Matrix raw(d, t * b);
  rng.fill_normal(raw);
  for (Index w = 0; w < b; ++w)  // a different pose offset per window
    for (Index k = 0; k < t; ++k) raw.col(k * b + w).array() += static_cast<Scalar>(10 * w);
  const InputStats s = unit_stats(d);
  const Matrix pose = prepare_input(raw, b, ClassifierInput::Posture, s);
  REQUIRE((pose - ((raw.array() - 0.5f) / 2.0f).matrix()).cwiseAbs().maxCoeff() < 1e-6);
  const Matrix dyn = prepare_input(raw, b, ClassifierInput::Dynamics, s);
  for (Index w = 0; w < b; ++w) {
    Vector sum = Vector::Zero(d);
    for (Index k = 0; k < t; ++k) sum += dyn.col(k * b + w);
    REQUIRE(sum.cwiseAbs().maxCoeff() < 1e-4);
  }
  // Shifting every frame of a window by one pose leaves its dynamics input unchanged.
  Matrix shifted = raw;
  for (Index k = 0; k < t; ++k) shifted.col(k * b + 1).array() += 3.0f;
  REQUIRE((prepare_input(shifted, b, ClassifierInput::Dynamics, s) - dyn).cwiseAbs().maxCoeff() <
          1e-4);
  REQUIRE_THROWS_AS(prepare_input(raw, 4, ClassifierInput::Posture, s), ShapeError);
}

TEST_CASE("a clip is cut into windows every hop frames", "[eval][classifier]") {
  Matrix clip(2, 45);
  for (Index f = 0; f < 45; ++f) clip.col(f).setConstant(static_cast<Scalar>(f));
  Index w = 0;
  const Matrix x = clip_windows(clip, 32, 8, &w);
  REQUIRE(w == 2);  // starts 0 and 8; 16 + 32 > 45
  REQUIRE(x.cols() == 64);
  REQUIRE(x(0, 0) == 0);            // step 0 of window 0
  REQUIRE(x(0, 1) == 8);            // step 0 of window 1
  REQUIRE(x(0, 2 * 31 + 1) == 39);  // step 31 of window 1
  REQUIRE_THROWS_AS(clip_windows(clip.leftCols(31), 32, 8, &w), ValueError);
}

TEST_CASE("trained on a few real takes, the classifiers learn and survive a file round trip",
          "[eval][classifier][real][slow]") {
  // Two takes of every (content, style) cell of four contents (two action
  // groups, both hands, so the mirrors keep their labels) and two styles.
  const std::string src = test::bandai_dir(2);
  const std::string dir = test::scratch_dir("eval_subset");
  for (const char* content : {"walk", "run", "wave-both-hands", "raise-up-both-hands"}) {
    for (const char* style : {"normal", "active"}) {
      int taken = 0;
      for (const std::string& f : io::list_bvh_files(src)) {
        const std::string stem = fs::path(f).stem().string();
        if (stem.rfind(std::string("dataset-2_") + content + "_" + style + "_", 0) != 0) continue;
        fs::create_symlink(f, fs::path(dir) / fs::path(f).filename());
        if (++taken == 2) break;
      }
      REQUIRE(taken == 2);
    }
  }
  io::DatasetOptions o;
  o.use_cache = false;
  o.splits.validation = 0;
  o.splits.test = 0;
  const io::Dataset ds = io::Dataset::build(dir, io::data_set_by_key("bandai2"), o);
  REQUIRE(ds.contents().size() == 4);
  REQUIRE(ds.styles().size() == 2);
  const std::vector<Index> train = ds.window_ids(io::Split::Train);
  const InputStats stats = input_stats(ds, train);
  REQUIRE((stats.dyn_std.array() > 0).all());
  // Movement within a window is a fraction of all the variation (posture included).
  REQUIRE((stats.dyn_std.array() / stats.stddev.array()).mean() < 0.8);

  ClassifierTrainOptions t;
  t.epochs = 3;
  t.batch = 32;
  t.hidden = 24;
  t.lr = 5e-3;
  t.seed = 2;
  TrainedClassifier content = train_classifier(ds, "content", Target::Content,
                                               ClassifierInput::Posture, stats, train, {}, t);
  TrainedClassifier style_dyn = train_classifier(ds, "style_dyn", Target::Style,
                                                 ClassifierInput::Dynamics, stats, train, {}, t);
  REQUIRE(content.history.size() == 3);
  REQUIRE(content.best_epoch == 2);  // no validation windows: the last epoch
  REQUIRE(content.history.back().loss < content.history.front().loss);
  // Chance is 1/4 for content and 1/2 for style.
  const double content_acc = window_accuracy(*content.net, ds, train, Target::Content, stats);
  const double style_acc = window_accuracy(*style_dyn.net, ds, train, Target::Style, stats);
  INFO("content " << content_acc << ", style from dynamics " << style_acc);
  REQUIRE(content_acc > 0.7);
  REQUIRE(style_acc > 0.7);
  const std::vector<int> takes = split_takes(ds, io::Split::Train, true);
  REQUIRE(take_accuracy(*content.net, ds, takes, Target::Content, stats) > 0.7);

  // The position judge on the same windows, read from the BVH files.
  const std::vector<Matrix> pos_takes = position_takes(ds, dir, rotating_joint_names(ds.layout()));
  REQUIRE(pos_takes.size() == ds.takes().size());
  REQUIRE(pos_takes.front().rows() == 66);
  REQUIRE(pos_takes.back().cols() == ds.takes().back().frames);  // a mirror
  const InputStats pos_stats = position_stats(ds, pos_takes, train);
  REQUIRE((pos_stats.stddev.array() > 0).all());
  const WindowSource pos_source = position_source(ds, pos_takes, Target::Content);
  REQUIRE(pos_source.batch({train.front()}).cols() == ds.window_length());
  TrainedClassifier content_pos = train_classifier(
      pos_source, "content_pos", ClassifierInput::Posture, pos_stats, train, {}, t);
  const double pos_acc = window_accuracy(*content_pos.net, pos_source, train, pos_stats);
  INFO("content from positions " << pos_acc);
  REQUIRE(pos_acc > 0.7);

  // The three in one file and back: the same logits.
  ClassifierSet set;
  set.stats = stats;
  set.contents = ds.contents();
  set.styles = ds.styles();
  set.rotating_joints = rotating_joint_names(ds.layout());
  set.data_set = "bandai2";
  set.notes["purpose"] = "test";
  const Matrix clip = take_features(ds, takes.front());
  const Vector content_logits = content.net->clip_logits(clip, stats);
  const Vector dyn_logits = style_dyn.net->clip_logits(clip, stats);
  set.content = std::move(content.net);
  set.style_dyn = std::move(style_dyn.net);
  ClassifierConfig c = set.style_dyn->config();
  c.input = ClassifierInput::Posture;
  set.style = std::make_unique<MotionClassifier>("style", c, 9);
  const std::string path = test::scratch_dir("eval_classifiers") + "/c.safetensors";
  save_classifiers(path, set);
  ClassifierSet back = load_classifiers(path);
  REQUIRE(back.contents == set.contents);
  REQUIRE(back.styles == set.styles);
  REQUIRE(back.notes.at("purpose") == "test");
  REQUIRE(back.style_dyn->config().input == ClassifierInput::Dynamics);
  REQUIRE(back.stats.dyn_std == set.stats.dyn_std);
  REQUIRE(back.content->clip_logits(clip, back.stats) == content_logits);
  REQUIRE(back.style_dyn->clip_logits(clip, back.stats) == dyn_logits);
  check_layout(back, ds.layout(), "the subset");
  io::FeatureLayout other = ds.layout();
  other.rotating.pop_back();
  REQUIRE_THROWS_AS(check_layout(back, other, "a smaller layout"), ValueError);
}
