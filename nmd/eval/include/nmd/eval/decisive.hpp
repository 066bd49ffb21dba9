// Decisive-feature checks (issue 13): beside the content classifier, the
// movement that decides each set-2 content, read from the output motion by
// forward kinematics: a wave's hand swings back and forth (direction
// reversals), a raise's does not; a turn's pelvis turns the content's way and
// by about its amount, a walk's does not turn; a run has flight phases (both
// feet off the floor); in a wave or raise the hand(s) that the content moves
// move and the other stays down. Every threshold was chosen on the real takes
// of the training split (docs/evaluation.md "Decisive-feature checks", which
// gives the figures; `nmd eval --calibrate-checks` prints them again).
// Units: centimetres of a Bandai-Namco-sized body (over the joint map's
// unit_scale), degrees, frames at the clip's rate; Y up. F frames.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "nmd/eval/grounding.hpp"
#include "nmd/io/kinematics.hpp"
#include "nmd/io/motion.hpp"

namespace nmd::eval {

// The left and right hand joints by name: Hand_L / Hand_R (Bandai-Namco) or
// LeftHand / RightHand, also behind a namespace prefix ("mixamorig:LeftHand").
// Throws ValueError naming the missing hand and the skeleton's joints.
std::array<int, 2> find_hand_joints(const io::Skeleton& skeleton);

// What the checks read of one motion.
struct DecisiveFeatures {
  Index frames = 0;
  // Per hand (left, right): direction reversals of a palm point's path
  // relative to the pelvis in the body frame (hip line, up, facing), counted
  // per axis with a hysteresis of CheckThresholds::reversal_step, the largest
  // count of the three axes.
  std::array<int, 2> reversals{};
  // Per hand: the largest extent (max - min) over those three axes, cm.
  std::array<double, 2> hand_range{};
  // The pelvis' signed total facing change over the clip (degrees, unwrapped;
  // positive counter-clockwise seen from above, which on set 2 is a left turn).
  double turn = 0;
  // Frames with all four foot joints more than CheckThresholds::flight_height
  // above their own floor, and the number of separate such phases.
  Index flight_frames = 0;
  int flight_phases = 0;
};

// The thresholds, chosen on the original takes of the training split
// (docs/evaluation.md "Decisive-feature checks" has the figures):
// - reversals: raises' moving hands reverse at most 5 times, waves' at least
//   7, so a wave is 6 or more;
// - extent (of the palm point): the largest of a hand that does not move is
//   33.3 cm, the smallest of one that does 53.8: 40;
// - turn: walks turn at most 21.7 degrees, the walk-turns' 5% quantile is
//   77.7 (left) and 80.0 (right): 50 between them, both for a walk and a
//   turn; the tolerance, 30, is about twice the real turns' spread (their
//   5%..95% range is 78..104 degrees on the left, 80..107 on the right);
// - flight: 2.5 cm, the contact height of core/foot_contacts.hpp; walks
//   have none at the 95% quantile, the non-elderly runs 2 or more.
struct CheckThresholds {
  double hand_point = 10.0;      // cm from the wrist along the hand: the point followed
  double reversal_step = 4.0;    // cm the hand must move back to count a reversal
  int wave_reversals = 6;        // a wave's hand reverses at least this often, a raise's less
  double hand_moves = 40.0;      // cm of extent: a hand that moves (raised or waved)
  double turn_min = 50.0;        // degrees a walk-turn turns at least, its label's way
  double turn_tolerance = 30.0;  // degrees |turn(output) - turn(content)| at most
  double straight_max = 50.0;    // degrees |turn| of a walk at most
  double flight_height = 2.5;    // cm above its floor for every foot joint: in the air
  int flight_phases = 2;         // a run has at least this many flight phases
};

// Zig-zag count: a direction reversal is counted when the signal has moved
// back by more than `step` from its last extreme in the current direction
// (the first departure of more than `step` sets the direction, uncounted).
int count_reversals(const std::vector<double>& signal, double step);

// From the motion and its forward kinematics (and the grounding track of the
// same motion, for the facing and feet).
DecisiveFeatures decisive_features(const io::Motion& motion, const io::Pose& pose,
                                   const GroundingTrack& track,
                                   const CheckThresholds& thresholds = {});
DecisiveFeatures decisive_features(const io::Motion& motion,
                                   const CheckThresholds& thresholds = {});

// The checks, in report order.
enum class Check { Wave = 0, Raise, Hands, Turn, Straight, Flight };
inline constexpr int kChecks = 6;
// "wave", "raise", "hands", "turn", "straight", "flight".
const std::vector<std::string>& check_names();
// One line per check: what passes (for the report).
std::vector<std::string> check_definitions(const CheckThresholds& thresholds);

// What a content label demands, from its name (set-2 names; another name:
// no check applies).
struct ContentDemand {
  bool wave = false, raise = false;  // wave-* or raise-up-*
  std::array<bool, 2> hands{};       // the hands the content moves (left, right)
  int turn = 0;                      // walk-turn-left +1, walk-turn-right -1
  bool straight = false;             // walk
  bool run = false;                  // run
};
ContentDemand content_demand(const std::string& content);

// Per check: -1 does not apply to the content, 0 fails, 1 passes.
struct CheckResults {
  std::array<signed char, kChecks> pass{{-1, -1, -1, -1, -1, -1}};
  bool any() const;  // some check applies
  bool all() const;  // every check that applies passes (false when none applies)
};

// The checks of `output` for a content clip labelled `content` (its own
// features in `content_clip`: the turn's amount, and whether a run has flight
// to keep).
CheckResults decisive_checks(const std::string& content, const DecisiveFeatures& content_clip,
                             const DecisiveFeatures& output,
                             const CheckThresholds& thresholds = {});

// The calibration table of the checks on real takes: per content label, the
// takes, the figures every check reads (min / 5% / median / 95% / max over the
// takes) and each check's pass rate with `thresholds`, each take judged
// against itself (an output = the content clip). Markdown.
struct LabelledFeatures {
  std::string content;
  DecisiveFeatures features;
};
std::string check_calibration_markdown(const std::vector<LabelledFeatures>& takes,
                                       const CheckThresholds& thresholds = {});

}  // namespace nmd::eval
