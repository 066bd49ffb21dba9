// The second content judge (issue 13): its features on a constructed turning
// walk (the values where they are known; the same features after the whole
// motion is turned about +Y or moved on the ground), a classifier file with
// and without the judge, and the CRA-2 / CRA both columns of the report.
#include <catch2/catch.hpp>
#include <cmath>

#include "constructed_body.hpp"
#include "io/motion_data.hpp"
#include "io/scratch.hpp"
#include "nmd/core/error.hpp"
#include "nmd/eval/classifier_set.hpp"
#include "nmd/eval/position_features.hpp"
#include "nmd/eval/report.hpp"

using namespace nmd;
using namespace nmd::eval;
using Catch::Matchers::Contains;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr Index kF = 40;  // frames, 30 fps
const std::vector<std::string> kJoints{"Hips", "Spine", "UpperLeg_L", "UpperLeg_R", "Hand_L"};

// The constructed body (constructed_body.hpp) walking along +Z at 75 cm/s with
// its pelvis 90 cm up, turning left (about +Y) by 1.5 degrees a frame, its left
// hand (a position-channel joint under the root, columns 21..23) held 20 cm to
// the body's left, 5 cm ahead and at 100 + f cm. The feet (columns 9..20, which
// the grounding track needs) stay at the origin.
io::Motion turning_walk() {
  io::Motion m;
  m.skeleton = test::constructed_body({"Foot_L", "Toes_L", "Foot_R", "Toes_R", "Hand_L"});
  m.frame_time = 1.0 / 30.0;
  m.values.setZero(kF, m.skeleton.num_channels());
  for (Index f = 0; f < kF; ++f) {
    const double fd = static_cast<double>(f);
    const double z = 2.5 * fd, yaw = 1.5 * fd;  // cm, degrees
    m.values(f, 3) = 0;
    m.values(f, 4) = 90;
    m.values(f, 5) = z;
    m.values(f, 8) = yaw;  // Hips Yrotation
    const double a = yaw * kPi / 180;
    // The body's left (+X at yaw 0) and forward (+Z) in the world at this yaw.
    const double left_x = std::cos(a), left_z = -std::sin(a);
    const double fwd_x = std::sin(a), fwd_z = std::cos(a);
    m.values(f, 21) = 20 * left_x + 5 * fwd_x;
    m.values(f, 22) = 100 + fd;
    m.values(f, 23) = z + 20 * left_z + 5 * fwd_z;
  }
  return m;
}

}  // namespace

TEST_CASE("position judge features: values of a constructed turning walk",
          "[eval][position_judge]") {
  const io::Motion m = turning_walk();
  const Matrix x = position_features(m, kJoints);
  REQUIRE(x.rows() == position_feature_dim(5));
  REQUIRE(x.rows() == 18);
  REQUIRE(x.cols() == kF);
  const Index v = 15;  // the velocity / turn-rate slots
  for (Index f = 0; f < kF; ++f) {
    INFO("frame " << f);
    // The pelvis: on its own ground point, 90 up.
    CHECK(x(0, f) == Approx(0).margin(1e-4));
    CHECK(x(1, f) == Approx(90).margin(1e-4));
    CHECK(x(2, f) == Approx(0).margin(1e-4));
    // The left up-leg 10 cm to the body's left (+X of the facing frame).
    CHECK(x(6, f) == Approx(10).margin(1e-3));
    CHECK(x(8, f) == Approx(0).margin(1e-3));
    // The hand: 20 left, 5 ahead, at 100 + f.
    CHECK(x(12, f) == Approx(20).margin(1e-3));
    CHECK(x(13, f) == Approx(100 + static_cast<double>(f)).margin(1e-3));
    CHECK(x(14, f) == Approx(5).margin(1e-3));
    // The turn rate: 1.5 degrees a frame at 30 fps, in radians per second.
    CHECK(x(v + 1, f) == Approx(1.5 * 30 * kPi / 180).epsilon(1e-4));
  }
  // The root moves 75 cm/s along world +Z; in a facing frame turned by yaw
  // that is (-75 sin yaw, 75 cos yaw).
  const double a = 1.5 * 10 * kPi / 180;
  CHECK(x(v, 10) == Approx(-75 * std::sin(a)).epsilon(1e-4));
  CHECK(x(v + 2, 10) == Approx(75 * std::cos(a)).epsilon(1e-4));
  // Every frame (the last repeating the difference before it) moves at 75 cm/s.
  for (Index f = 0; f < kF; ++f)
    CHECK(std::hypot(x(v, f), x(v + 2, f)) == Approx(75).epsilon(1e-4));
  REQUIRE_THROWS_AS(position_features(m, {"Hips", "Elbow_L"}), ValueError);
}

TEST_CASE("position judge features: the same after turning the world by 90 degrees or moving it",
          "[eval][position_judge]") {
  const io::Motion m = turning_walk();
  const Matrix x = position_features(m, kJoints);
  io::Motion turned = m;
  turned.values.col(2).setConstant(90);  // joint_Root Yrotation: the whole world about +Y
  const Matrix xt = position_features(turned, kJoints);
  INFO("turned: largest difference " << (xt - x).cwiseAbs().maxCoeff());
  CHECK((xt - x).cwiseAbs().maxCoeff() < 1e-3);
  io::Motion moved = m;
  for (Index f = 0; f < kF; ++f) {  // the pelvis and the hand 300 cm along X, -120 along Z
    moved.values(f, 3) += 300;
    moved.values(f, 5) -= 120;
    moved.values(f, 21) += 300;
    moved.values(f, 23) -= 120;
  }
  const Matrix xm = position_features(moved, kJoints);
  INFO("moved: largest difference " << (xm - x).cwiseAbs().maxCoeff());
  CHECK((xm - x).cwiseAbs().maxCoeff() < 1e-3);
  // Not everything is invariant: raising the hand changes its height.
  io::Motion raised = m;
  raised.values.col(22).array() += 10;
  CHECK(position_features(raised, kJoints)(13, 0) == Approx(x(13, 0) + 10).margin(1e-3));
}

TEST_CASE("classifier file: the shipped set loads without the position judge",
          "[eval][position_judge]") {
  const ClassifierSet set =
      load_classifiers(test::repo_dir() + "/docs/models/classifiers-bandai2.safetensors");
  REQUIRE(set.content);
  REQUIRE(set.style);
  REQUIRE(set.style_dyn);
  CHECK_FALSE(set.content_pos);
  CHECK(set.pos_stats.mean.size() == 0);
}

TEST_CASE("classifier file: the position judge survives a round trip, absent stays absent",
          "[eval][position_judge]") {
  ClassifierSet set;
  set.contents = {"a", "b", "c"};
  set.styles = {"x", "y"};
  set.rotating_joints = {"Hips", "Spine"};
  set.data_set = "bandai2";
  set.frames = 8;
  const Index d = 8, p = position_feature_dim(2);
  set.stats = {Vector::Zero(d), Vector::Ones(d), Vector::Ones(d)};
  ClassifierConfig c;
  c.features = d;
  c.frames = 8;
  c.hidden = 5;
  c.classes = 3;
  set.content = std::make_unique<MotionClassifier>("content", c, 1);
  c.classes = 2;
  set.style = std::make_unique<MotionClassifier>("style", c, 2);
  c.input = ClassifierInput::Dynamics;
  set.style_dyn = std::make_unique<MotionClassifier>("style_dyn", c, 3);
  const std::string dir = test::scratch_dir("eval_position_judge");
  save_classifiers(dir + "/three.safetensors", set);
  CHECK_FALSE(load_classifiers(dir + "/three.safetensors").content_pos);

  ClassifierConfig q;
  q.features = p;
  q.frames = 8;
  q.hidden = 4;
  q.classes = 3;
  set.content_pos = std::make_unique<MotionClassifier>("content_pos", q, 4);
  set.pos_stats = {Vector::Constant(p, 0.5f), Vector::Constant(p, 2), Vector::Constant(p, 3)};
  save_classifiers(dir + "/four.safetensors", set);
  ClassifierSet back = load_classifiers(dir + "/four.safetensors");
  REQUIRE(back.content_pos);
  CHECK(back.pos_stats.stddev == set.pos_stats.stddev);
  Matrix clip(p, 12);
  for (Index f = 0; f < clip.cols(); ++f)
    for (Index r = 0; r < p; ++r)
      clip(r, f) = static_cast<Scalar>(std::sin(0.3 * static_cast<double>(r * 7 + f)));
  CHECK(back.content_pos->clip_logits(clip, back.pos_stats, 2) ==
        set.content_pos->clip_logits(clip, set.pos_stats, 2));
  // The first three nets are the same parameters, whether or not the judge is there.
  const std::vector<ag::Param*> a = back.content->params(), b = set.content->params();
  for (std::size_t i = 0; i < a.size(); ++i) CHECK(a[i]->value == b[i]->value);
  // Statistics of the wrong size are refused when saving.
  set.pos_stats.mean = Vector::Zero(p - 1);
  CHECK_THROWS_AS(save_classifiers(dir + "/bad.safetensors", set), ValueError);
}

TEST_CASE("report: CRA-2 and CRA both columns when a row has the position judge",
          "[eval][position_judge]") {
  EvalReport r;
  r.trials = 2;
  r.pairs = 2;
  r.contents = {"walk", "run"};
  r.styles = {"normal", "active"};
  r.clip_names = {"c0", "c1"};
  r.clip_labels = {{0, 0, 0}, {1, 1, 0}};
  const std::vector<std::vector<ClipPair>> trials = {{{0, 1}, {1, 0}}, {{0, 1}, {1, 0}}};
  auto judge = [&](bool pos) {
    return [pos](const ClipPair& p) {
      PairJudgement j;
      j.content.content = 0;  // walk: clip 1 (run) judged wrong by the first judge
      j.content.content_pos = pos ? (p.content_clip == 0 ? 0 : 1) : -1;
      j.style.style = 0;
      return j;
    };
  };
  r.rows.push_back(score_row("with judge", trials, r.clip_labels, 2, 2, judge(true)));
  r.rows.push_back(score_row("without", trials, r.clip_labels, 2, 2, judge(false)));
  REQUIRE(r.rows[0].has_cra_pos());
  CHECK(r.rows[0].cra_stat.mean == Approx(0.5));
  CHECK(r.rows[0].cra_pos_stat.mean == Approx(1.0));
  CHECK(r.rows[0].cra_both_stat.mean == Approx(0.5));
  CHECK_FALSE(r.rows[1].has_cra_pos());
  const std::string md = report_markdown(r);
  CHECK_THAT(md, Contains("| row | CRA | CRA-2 | CRA both | SRA |"));
  CHECK_THAT(md, Contains("| with judge | 50.0 ± 0.0 | 100.0 ± 0.0 | 50.0 ± 0.0 |"));
  CHECK_THAT(md, Contains("| without | 50.0 ± 0.0 | – | – |"));
  const std::string json = report_json(r);
  CHECK_THAT(json, Contains("\"cra_pos\": {\"mean\": 1"));
  CHECK_THAT(json, Contains("\"cra_both\": {\"mean\": 0.5"));
  const std::string csv = pairs_csv(r);
  CHECK_THAT(csv, Contains(",checks_all,predicted_content_pos\n"));
  CHECK_THAT(csv, Contains(",run\n"));  // with judge, content clip 1: the judge says run

  // Without any row of the judge: the table of before.
  r.rows.erase(r.rows.begin());
  CHECK_THAT(report_markdown(r), !Contains("CRA-2"));
  CHECK_THAT(report_json(r), !Contains("cra_pos"));
  CHECK_THAT(pairs_csv(r), !Contains("predicted_content_pos"));
}
