// The grounding metrics on constructed motions whose answers are known (an
// identical copy, a copy turned by a constant yaw, feet sliding or lifted on
// the content's planted frames, a whole clip raised), the joint lookup's error,
// and one real set-2 walk (its own skate, and a facing that points where it walks).
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdlib>

#include "constructed_body.hpp"
#include "nmd/core/error.hpp"
#include "nmd/eval/foot_figure.hpp"
#include "nmd/eval/grounding.hpp"
#include "nmd/eval/protocol.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/data_path.hpp"
#include "nmd/plot/image.hpp"

using namespace nmd;
using namespace nmd::eval;
using Catch::Matchers::Contains;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr Index kF = 60;  // frames, 30 fps

// The constructed body (constructed_body.hpp) with its four foot joints;
// toe_l renames the left toe.
io::Skeleton test_skeleton(const char* toe_l = "Toes_L") {
  return test::constructed_body({"Foot_L", toe_l, "Foot_R", "Toes_R"});
}

// A walk along +Z at 75 cm/s with a swaying pelvis. Each foot is still on the
// floor except in its swing (left: frames 20..39, right: 0..19 and 40..59 is
// planted again), where it moves 5 cm a frame forward over a 10 cm hump whose
// first and last frames touch the floor at full speed (150 cm/s, not planted).
// Channel columns: root rot 0..2, Hips 3..8, feet 9..20 (x, y, z each).
io::Motion walk(const io::Skeleton& s) {
  io::Motion m;
  m.skeleton = s;
  m.frame_time = 1.0 / 30.0;
  m.values.setZero(kF, s.num_channels());
  for (Index f = 0; f < kF; ++f) {
    const double t = static_cast<double>(f) / 30.0;
    m.values(f, 3) = 0;
    m.values(f, 4) = 90;
    m.values(f, 5) = 75 * t;
    m.values(f, 6) = 4 * std::sin(2 * kPi * t);  // Zrotation: side tilt
    m.values(f, 7) = 3 * std::cos(3 * kPi * t);  // Xrotation: forward tilt
    for (int side = 0; side < 2; ++side) {
      const Index s0 = side == 0 ? 20 : 0;  // swing frames s0..s0+19
      const double x = side == 0 ? 10 : -10;
      double z = 0, y = 0;
      if (f < s0) {
        z = 0;
      } else if (f < s0 + 20) {
        const double u = static_cast<double>(f - s0) / 19.0;
        z = 5.0 * static_cast<double>(f - s0);
        y = 10 * std::sin(kPi * u);
      } else {
        z = 95;
      }
      for (int toe = 0; toe < 2; ++toe) {
        const Index c = 9 + 3 * (2 * side + toe);
        m.values(f, c) = x;
        m.values(f, c + 1) = toe ? y : y + 8;  // the ankle 8 cm above the toe
        m.values(f, c + 2) = toe ? z + 12 : z;
      }
    }
  }
  return m;
}

// The frames where the content's foot joint k is planted (the metric's own
// definition applies; here: still and on the floor).
bool planted(Index f, int k) {
  const Index s0 = k < 2 ? 20 : 0;
  return f < s0 || f >= s0 + 20;  // the swing's first and last frames touch the floor moving
}

}  // namespace

TEST_CASE("grounding: an identical copy scores zero error, unit sway and pace",
          "[eval][grounding]") {
  const io::Motion m = walk(test_skeleton());
  const GroundingMetrics g = grounding_metrics(m, m, m);
  CHECK(g.heading_error == Approx(0).margin(1e-9));
  CHECK(g.pelvis_turn_error == Approx(0).margin(1e-9));
  CHECK(g.lean_side == Approx(0).margin(1e-9));
  CHECK(g.lean_forward == Approx(0).margin(1e-9));
  CHECK(g.sway_side == Approx(1));
  CHECK(g.sway_forward == Approx(1));
  CHECK(g.pace_content == Approx(1));
  CHECK(g.pace_style == Approx(1));
  CHECK(g.skate_planted == Approx(0).margin(1e-9));  // its planted feet are still
  CHECK(g.height_planted == Approx(0).margin(1e-9));
  // The facing of a body whose left up-leg is at +X points +Z, the way it walks.
  const std::vector<double> facing = facing_angles(grounding_track(m));
  for (double a : facing) REQUIRE(a == Approx(0).margin(1e-9));
  // skate_floor pools the 40 still floor frames of each joint with the swing
  // frames within 2.5 cm of the floor (hump 0 and 1.65 cm at both ends). Left:
  // frames 20, 21, 38, 39 at 75, 150, 150, 75 cm/s (|p[f+1] - p[f-1]| / (2 dt),
  // 5 cm a frame); right: 0 (one-sided, 150), 1, 18, 19 at 150, 150, 75. So
  // (2 x 450 + 2 x 525) / (4 x 44) cm/s.
  CHECK(g.skate_floor == Approx(1950.0 / 176.0).epsilon(1e-9));
}

TEST_CASE("grounding: a constant yaw of 10 degrees is a heading error of 10", "[eval][grounding]") {
  const io::Motion m = walk(test_skeleton());
  io::Motion turned = m;
  turned.values.col(2).setConstant(10);  // joint_Root Yrotation
  const GroundingMetrics g = grounding_metrics(m, m, turned);
  CHECK(g.heading_error == Approx(10).epsilon(1e-9));
  CHECK(g.pelvis_turn_error == Approx(0).margin(1e-9));
  CHECK(g.lean_side == Approx(0).margin(1e-9));  // tilts are read in the body's own frame
  CHECK(g.lean_forward == Approx(0).margin(1e-9));
  CHECK(g.sway_side == Approx(1));
  CHECK(g.pace_content == Approx(1));
  CHECK(g.skate_planted == Approx(0).margin(1e-9));
}

TEST_CASE("grounding: feet sliding on the content's planted frames give that speed",
          "[eval][grounding]") {
  const io::Motion m = walk(test_skeleton());
  io::Motion sliding = m;
  // Every foot joint drifts along X at 6 cm/s on every frame: on the planted
  // frames, where the content's foot is still, the output moves at exactly 6.
  for (Index f = 0; f < kF; ++f)
    for (int k = 0; k < 4; ++k) sliding.values(f, 9 + 3 * k) += 6.0 * static_cast<double>(f) / 30.0;
  const GroundingMetrics g = grounding_metrics(m, m, sliding);
  CHECK(g.skate_planted == Approx(6).epsilon(1e-9));
  CHECK(g.height_planted == Approx(0).margin(1e-9));
  CHECK(g.heading_error == Approx(0).margin(1e-9));
}

TEST_CASE("grounding: floors are per clip - a foot lifted on planted frames floats",
          "[eval][grounding]") {
  const io::Motion m = walk(test_skeleton());
  const GroundingMetrics same = grounding_metrics(m, m, m);

  // The whole clip 3 cm higher: nothing changes.
  io::Skeleton raised_skeleton = test_skeleton();
  raised_skeleton.set_offset(0, {0, 3, 0});
  io::Motion raised = m;
  raised.skeleton = raised_skeleton;
  const std::vector<double> a = grounding_values(same),
                            b = grounding_values(grounding_metrics(m, m, raised));
  for (std::size_t i = 0; i < a.size(); ++i) {
    INFO(grounding_metric_names()[i]);
    CHECK(b[i] == Approx(a[i]).margin(1e-9));
  }

  // The feet 3 cm up on the content's planted frames only: the swing's edge
  // frames still touch the floor, so the output's floor stays and they float 3 cm.
  io::Motion lifted = m;
  for (Index f = 0; f < kF; ++f)
    for (int k = 0; k < 4; ++k)
      if (planted(f, k)) lifted.values(f, 9 + 3 * k + 1) += 3;
  const GroundingMetrics g = grounding_metrics(m, m, lifted);
  CHECK(g.height_planted == Approx(3).epsilon(1e-9));
  CHECK(g.skate_planted == Approx(0).margin(1e-9));  // the lift is vertical
}

TEST_CASE("grounding: a skeleton without a foot joint is a clear error", "[eval][grounding]") {
  const io::Motion m = walk(test_skeleton("Toe_Left"));
  REQUIRE_THROWS_AS(grounding_track(m), ValueError);
  REQUIRE_THROWS_WITH(grounding_track(m), Contains("missing left_toe (Toes_L)") &&
                                              Contains("Toe_Left") && Contains("--joints"));
}

TEST_CASE("grounding: a real set-2 walk", "[eval][grounding][data]") {
  const char* env = std::getenv("NMD_TEST_DATA");
  const std::string dir =
      io::find_set_dir(env && *env ? env : NMD_DEFAULT_DATA_DIR, io::data_set_by_key("bandai2"));
  const io::Motion m = io::read_bvh(dir + "/dataset-2_walk_normal_001.bvh");
  REQUIRE(std::abs(m.fps() - 30) < 1e-3);  // "Frame Time: 0.0333333"
  const GroundingTrack t = grounding_track(m);
  const GroundingMetrics g = grounding_metrics(t, t, t);
  INFO("skate on its own planted frames " << g.skate_planted << " cm/s, height "
                                          << g.height_planted);
  // The mocap's own planted feet: slower than the 15 cm/s threshold, a few cm/s.
  CHECK(g.skate_planted > 0.5);
  CHECK(g.skate_planted < 10);
  CHECK(g.height_planted < 1.5);
  CHECK(g.heading_error == 0);
  // The facing points the way the pelvis travels: mean cosine with the
  // horizontal pelvis displacement over 10 frames.
  const std::vector<double> facing = facing_angles(t);
  double cos_sum = 0;
  int n = 0;
  for (Index f = 0; f + 10 < t.frames; ++f) {
    Eigen::Vector3d d = t.pelvis.col(f + 10) - t.pelvis.col(f);
    d.y() = 0;
    if (d.norm() < 5) continue;
    d.normalize();
    cos_sum += d.x() * std::sin(facing[static_cast<std::size_t>(f)]) +
               d.z() * std::cos(facing[static_cast<std::size_t>(f)]);
    ++n;
  }
  REQUIRE(n > 20);
  CHECK(cos_sum / n > 0.9);
}

TEST_CASE("grounding summary: means over pairs, walk/run subset, turn max, NaN left out",
          "[eval][grounding]") {
  const std::vector<std::string> contents = {"walk", "walk-turn-left", "wave-left-hand"};
  const std::vector<ClipLabel> clips = {{0, 0, 0}, {1, 1, 0}, {2, 2, 1}};
  auto record = [](int content_clip, double skate, double turn, double lean) {
    PairRecord r;
    r.pair = {content_clip, 2};
    GroundingMetrics g;
    g.skate_planted = skate;
    g.pelvis_turn_error = turn;
    g.lean_side = lean;
    r.judgement.grounding = g;
    return r;
  };
  std::vector<PairRecord> pairs = {record(0, 4, 1, -2), record(1, 8, 30, 1),
                                   record(2, std::nan(""), 5, 3), record(1, 6, 50, -1)};
  pairs.push_back(PairRecord{});  // no grounding: not counted
  const GroundingSummary s = summarise_grounding(pairs, clips, contents);
  REQUIRE(s.pairs == 4);
  REQUIRE(s.locomotion_pairs == 3);
  REQUIRE(s.mean[0] == Approx(6));  // (4 + 8 + 6) / 3, the NaN left out
  REQUIRE(s.locomotion[0] == Approx(6));
  REQUIRE(s.mean[4] == Approx(86.0 / 4));  // pelvis_turn_error over all four
  REQUIRE(s.locomotion[4] == Approx(27));
  REQUIRE(s.turn_pairs == 2);
  REQUIRE(s.turn_error_max == 50);
  REQUIRE(s.turn_error_mean == Approx(40));
  REQUIRE(s.mean[5] == Approx(0.25));  // signed lean
  REQUIRE(s.lean_side_abs == Approx(1.75));
}

TEST_CASE("the foot-height figure draws every clip and refuses bad arguments",
          "[eval][grounding][data]") {
  const char* env = std::getenv("NMD_TEST_DATA");
  const std::string dir =
      io::find_set_dir(env && *env ? env : NMD_DEFAULT_DATA_DIR, io::data_set_by_key("bandai2"));
  const io::Motion walk = io::read_bvh(dir + "/dataset-2_walk_normal_001.bvh");
  io::Motion raised = walk;  // the same walk 3 cm higher: its own curve
  const int hips = walk.skeleton.find("Hips");
  REQUIRE(hips >= 0);
  const int y = walk.skeleton.joint(hips).position_column[1];
  raised.values.col(y).array() += 3.0;
  const plot::Image img =
      foot_height_figure({{"content", &walk}, {"raised", &raised}}, 1, "left toe");
  CHECK(img.width > 0);
  int first = 0, second = 0;
  for (int py = 0; py < img.height; ++py)
    for (int px = 0; px < img.width; ++px) {
      first += img.at(px, py) == plot::palette(0);
      second += img.at(px, py) == plot::palette(1);
    }
  CHECK(first > 200);
  CHECK(second > 200);
  CHECK_THROWS_AS(foot_height_figure({}, 1, "x"), ValueError);
  CHECK_THROWS_AS(foot_height_figure({{"content", &walk}}, 4, "x"), ValueError);
}
