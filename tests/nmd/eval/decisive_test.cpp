// The decisive-feature checks: the reversal counter on signals whose count is
// known, the features of constructed motions (a waving hand, a yawing pelvis,
// feet in the air), the checks' verdicts on hand-made features, and the pass
// rate of every check on the real takes of the validation split (the
// thresholds were chosen on the training split; validation tells whether they
// hold on takes they were not chosen on).
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdlib>
#include <map>

#include "constructed_body.hpp"
#include "nmd/core/error.hpp"
#include "nmd/eval/decisive.hpp"
#include "nmd/eval/protocol.hpp"
#include "nmd/io/data_path.hpp"
#include "nmd/io/dataset.hpp"

using namespace nmd;
using namespace nmd::eval;
using Catch::Matchers::Contains;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr Index kF = 90;  // frames, 30 fps

// The constructed body (constructed_body.hpp) with its four foot joints and
// two hands; hand_l renames the left hand.
io::Skeleton test_skeleton(const char* hand_l = "Hand_L") {
  return test::constructed_body({"Foot_L", "Toes_L", "Foot_R", "Toes_R", hand_l, "Hand_R"});
}

// Channel columns: root rotation 0..2, Hips 3..8 (position, then Z, X, Y
// rotation), then x, y, z of Foot_L 9, Toes_L 12, Foot_R 15, Toes_R 18,
// Hand_L 21, Hand_R 24. Standing at the origin, hips 90 cm up, feet on the
// floor, hands hanging at the sides 60 cm below the hips' height.
io::Motion standing(const io::Skeleton& s) {
  io::Motion m;
  m.skeleton = s;
  m.frame_time = 1.0 / 30.0;
  m.values.setZero(kF, s.num_channels());
  for (Index f = 0; f < kF; ++f) {
    m.values(f, 4) = 90;
    m.values(f, 9) = 10;
    m.values(f, 14) = 15;  // Toes_L z
    m.values(f, 15) = -10;
    m.values(f, 20) = 15;
    m.values(f, 21) = 20;
    m.values(f, 22) = 30;
    m.values(f, 24) = -20;
    m.values(f, 25) = 30;
  }
  return m;
}

}  // namespace

TEST_CASE("reversals: a zig-zag with hysteresis counts the swings, not the noise",
          "[eval][decisive]") {
  std::vector<double> sine, noise, ramp;
  for (int f = 0; f < 300; ++f) {
    const double t = f / 100.0;                       // 3 whole cycles
    sine.push_back(10 * std::sin(2 * kPi * t));       // peaks and troughs of 10
    noise.push_back(((f * 7919) % 13) / 13.0 * 3.0);  // jitter of less than 3
    ramp.push_back(0.5 * f);
  }
  // Up, then 3 peaks and 3 troughs, each followed by a return of 10 > step.
  REQUIRE(count_reversals(sine, 4.0) == 6);
  REQUIRE(count_reversals(sine, 25.0) == 0);  // swings smaller than the step
  REQUIRE(count_reversals(noise, 4.0) == 0);
  REQUIRE(count_reversals(ramp, 4.0) == 0);
  REQUIRE(count_reversals({}, 4.0) == 0);
  // Once up and back down (a raise): one reversal.
  std::vector<double> raise;
  for (int f = 0; f <= 60; ++f) raise.push_back(f <= 30 ? 2.0 * f : 2.0 * (60 - f));
  REQUIRE(count_reversals(raise, 4.0) == 1);
}

TEST_CASE("decisive features: a waving left hand, a still right hand", "[eval][decisive]") {
  const io::Skeleton s = test_skeleton();
  io::Motion m = standing(s);
  // The left hand raised 60 cm above the hips and swung 25 cm to each side,
  // 4 cycles over the 90 frames.
  for (Index f = 0; f < kF; ++f) {
    const double t = static_cast<double>(f) / static_cast<double>(kF);
    m.values(f, 21) = 20 + 25 * std::sin(2 * kPi * 4 * t);
    m.values(f, 22) = 150;
  }
  const DecisiveFeatures d = decisive_features(m);
  REQUIRE(d.frames == kF);
  // 4 cycles from 0: up first, then 4 peaks and 4 troughs, the last trough
  // followed by a rise of 18 cm (to sin(-0.28) at the last frame).
  CHECK(d.reversals[0] == 8);  // a wave: 6 or more
  CHECK(d.reversals[1] == 0);
  // The left hand's largest extent: 50 cm side to side (the frames nearest
  // sin's extremes reach 0.994 of them), above the 40 of a hand that moves.
  CHECK(d.hand_range[0] == Approx(50).margin(0.4));
  CHECK(d.hand_range[1] == Approx(0).margin(1e-9));
  CHECK(d.turn == Approx(0).margin(1e-9));
  CHECK(d.flight_frames == 0);

  const CheckResults wave = decisive_checks("wave-left-hand", d, d);
  CHECK(wave.pass[static_cast<std::size_t>(Check::Wave)] == 1);
  CHECK(wave.pass[static_cast<std::size_t>(Check::Hands)] == 1);
  CHECK(wave.all());
  // The same motion judged as a wave of the right hand: the wrong hand moves.
  const CheckResults wrong = decisive_checks("wave-right-hand", d, d);
  CHECK(wrong.pass[static_cast<std::size_t>(Check::Wave)] == 0);
  CHECK(wrong.pass[static_cast<std::size_t>(Check::Hands)] == 0);
  // ... and as a raise of the left hand: it swings.
  const CheckResults raise = decisive_checks("raise-up-left-hand", d, d);
  CHECK(raise.pass[static_cast<std::size_t>(Check::Raise)] == 0);
  CHECK(raise.pass[static_cast<std::size_t>(Check::Wave)] == -1);
  CHECK_FALSE(raise.all());
}

TEST_CASE("decisive features: a pelvis yawing 90 degrees is a left turn of 90",
          "[eval][decisive]") {
  const io::Skeleton s = test_skeleton();
  io::Motion m = standing(s);
  // Yrotation of the hips from 0 to 90 degrees: counter-clockwise seen from
  // above, the body facing +Z turns toward +X, its left.
  for (Index f = 0; f < kF; ++f)
    m.values(f, 8) = 90.0 * static_cast<double>(f) / static_cast<double>(kF - 1);
  const DecisiveFeatures d = decisive_features(m);
  CHECK(d.turn == Approx(90).margin(1e-6));
  // The hands are set in the world, so in the turning body frame they move
  // (that is why a walk is not judged by its hands).
  DecisiveFeatures out = d;
  CHECK(decisive_checks("walk-turn-left", d, out).all());
  CHECK_FALSE(decisive_checks("walk-turn-right", d, out).all());
  CHECK_FALSE(decisive_checks("walk", d, out).all());
  out.turn = 65;  // the label's way, 25 degrees short of the content's own: within 30
  CHECK(decisive_checks("walk-turn-left", d, out).all());
  out.turn = 55;  // 35 short
  CHECK_FALSE(decisive_checks("walk-turn-left", d, out).all());
  out.turn = 40;  // as much as the content, but under the 50 degrees a turn turns at least
  DecisiveFeatures own = d;
  own.turn = 40;
  CHECK_FALSE(decisive_checks("walk-turn-left", own, out).all());
  out.turn = 45;
  CHECK(decisive_checks("walk", d, out).all());
  out.turn = -51;
  CHECK_FALSE(decisive_checks("walk", d, out).all());
}

TEST_CASE("decisive features: flight phases are frames with all four foot joints in the air",
          "[eval][decisive]") {
  const io::Skeleton s = test_skeleton();
  io::Motion m = standing(s);
  // Both feet up by 10 cm on frames 10..14 and 40..44; on frames 60..64 only
  // the left foot (the right one stays down: no flight).
  for (Index f = 0; f < kF; ++f) {
    const bool both = (f >= 10 && f < 15) || (f >= 40 && f < 45);
    const bool left = both || (f >= 60 && f < 65);
    for (int c : {10, 13})
      if (left) m.values(f, c) += 10;
    for (int c : {16, 19})
      if (both) m.values(f, c) += 10;
  }
  const DecisiveFeatures d = decisive_features(m);
  CHECK(d.flight_frames == 10);
  CHECK(d.flight_phases == 2);
  CHECK(decisive_checks("run", d, d).all());
  DecisiveFeatures one = d;
  one.flight_phases = 1;
  CHECK_FALSE(decisive_checks("run", d, one).all());
  // A content clip without flight (set 2's elderly runs) demands none.
  CHECK_FALSE(decisive_checks("run", one, one).any());
}

TEST_CASE("decisive checks: which check each content gets, and none for another name",
          "[eval][decisive]") {
  DecisiveFeatures f;
  f.frames = 100;
  f.reversals = {0, 7};
  f.hand_range = {10, 50};
  const CheckResults r = decisive_checks("wave-right-hand", f, f);
  CHECK(r.pass[static_cast<std::size_t>(Check::Wave)] == 1);
  CHECK(r.pass[static_cast<std::size_t>(Check::Hands)] == 1);
  for (Check c : {Check::Raise, Check::Turn, Check::Straight, Check::Flight})
    CHECK(r.pass[static_cast<std::size_t>(c)] == -1);
  // Both hands demanded: the still left hand fails both the wave and the hands.
  const CheckResults both = decisive_checks("wave-both-hands", f, f);
  CHECK(both.pass[static_cast<std::size_t>(Check::Wave)] == 0);
  CHECK(both.pass[static_cast<std::size_t>(Check::Hands)] == 0);
  const CheckResults other = decisive_checks("jump", f, f);
  CHECK_FALSE(other.any());
  CHECK_FALSE(other.all());
  const ContentDemand d = content_demand("raise-up-both-hands");
  CHECK(d.raise);
  CHECK(d.hands[0]);
  CHECK(d.hands[1]);
  CHECK(content_demand("walk-turn-right").turn == -1);
  REQUIRE(check_names().size() == static_cast<std::size_t>(kChecks));
  REQUIRE(check_definitions(CheckThresholds{}).size() == static_cast<std::size_t>(kChecks));
}

TEST_CASE("decisive features: a skeleton without hands is a clear error", "[eval][decisive]") {
  const io::Motion m = standing(test_skeleton("Paw_L"));
  REQUIRE_THROWS_AS(decisive_features(m), ValueError);
  REQUIRE_THROWS_WITH(decisive_features(m), Contains("no left hand joint") && Contains("Paw_L"));
  // Mixamo-style names behind a namespace prefix are found.
  const std::array<int, 2> h = find_hand_joints(test_skeleton("mixamorig:LeftHand"));
  CHECK(h[0] == 9);  // joint_Root, Hips, Spine, two up-legs, four foot joints, then the hands
  CHECK(h[1] == 10);
}

TEST_CASE("decisive checks: real validation takes pass them", "[eval][decisive][data][real]") {
  // Every original validation take judged as its own output: the "real
  // mocap" row's checks. The thresholds come from the training takes
  // (docs/evaluation.md), so these takes were not used to choose them.
  const char* env = std::getenv("NMD_TEST_DATA");
  const io::DataSetName& set = io::data_set_by_key("bandai2");
  const std::string dir = io::find_set_dir(env && *env ? env : NMD_DEFAULT_DATA_DIR, set);
  const io::Dataset ds = io::Dataset::build(dir, set, io::DatasetOptions{});
  const std::vector<EvalClip> clips = split_clips(ds, io::Split::Validation, dir, true);
  std::map<std::string, std::pair<int, int>> per_check;  // passed, applies
  int takes = 0, all = 0;
  for (const EvalClip& c : clips) {
    const std::string& content = ds.contents()[static_cast<std::size_t>(c.label.content)];
    const DecisiveFeatures d = decisive_features(c.motion);
    const CheckResults r = decisive_checks(content, d, d);
    if (!r.any()) {  // only a run without flight (set 2's elderly runs) demands nothing
      CHECK(content == "run");
      CHECK(d.flight_phases < CheckThresholds{}.flight_phases);
      continue;
    }
    ++takes;
    all += r.all();
    for (std::size_t k = 0; k < static_cast<std::size_t>(kChecks); ++k)
      if (r.pass[k] >= 0) {
        per_check[check_names()[k]].first += r.pass[k];
        ++per_check[check_names()[k]].second;
      }
  }
  REQUIRE(takes >= static_cast<int>(clips.size()) - 30);
  for (const auto& [name, n] : per_check) {
    INFO(name << ": " << n.first << " of " << n.second);
    CHECK(n.second > 0);
    CHECK(static_cast<double>(n.first) >= 0.9 * static_cast<double>(n.second));
  }
  INFO("all checks: " << all << " of " << takes);
  CHECK(static_cast<double>(all) >= 0.9 * static_cast<double>(takes));
}
