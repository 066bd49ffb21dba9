// Decisive-feature checks from forward kinematics of a motion (definitions in
// decisive.hpp and docs/evaluation.md).
#include "nmd/eval/decisive.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "nmd/core/error.hpp"
#include "nmd/core/foot_contacts.hpp"
#include "nmd/io/joint_map.hpp"

namespace nmd::eval {
namespace {

constexpr int kUp = 1;  // Y up
constexpr double kDeg = 180.0 / 3.14159265358979323846;

// True when `name` is `want` or ends with ":" + want (a namespace prefix).
bool names_joint(const std::string& name, const std::string& want) {
  if (name == want) return true;
  return name.size() > want.size() + 1 &&
         name.compare(name.size() - want.size(), want.size(), want) == 0 &&
         name[name.size() - want.size() - 1] == ':';
}

bool starts_with(const std::string& s, const char* prefix) {
  return s.rfind(prefix, 0) == 0;
}

bool contains(const std::string& s, const char* part) {
  return s.find(part) != std::string::npos;
}

}  // namespace

std::array<int, 2> find_hand_joints(const io::Skeleton& skeleton) {
  static const char* names[2][2] = {{"Hand_L", "LeftHand"}, {"Hand_R", "RightHand"}};
  std::array<int, 2> out{-1, -1};
  for (int side = 0; side < 2; ++side)
    for (int j = 0; j < skeleton.num_joints() && out[static_cast<std::size_t>(side)] < 0; ++j)
      for (const char* want : names[side])
        if (names_joint(skeleton.joint(j).name, want)) out[static_cast<std::size_t>(side)] = j;
  if (out[0] < 0 || out[1] < 0) {
    std::string joints;
    for (int j = 0; j < skeleton.num_joints(); ++j)
      joints += (j ? ", " : "") + skeleton.joint(j).name;
    throw ValueError(cat("decisive-feature checks: no ", out[0] < 0 ? "left" : "right",
                         " hand joint (Hand_L/Hand_R or LeftHand/RightHand) among ", joints));
  }
  return out;
}

int count_reversals(const std::vector<double>& s, double step) {
  if (s.empty()) return 0;
  int dir = 0, count = 0;
  double hi = s[0], lo = s[0], ext = s[0];
  for (double v : s) {
    if (dir == 0) {  // no direction yet: the first move of more than `step` sets it
      hi = std::max(hi, v);
      lo = std::min(lo, v);
      if (hi - v > step) {
        dir = -1;
        ext = v;
      } else if (v - lo > step) {
        dir = 1;
        ext = v;
      }
    } else if (dir > 0) {
      if (v > ext) {
        ext = v;
      } else if (ext - v > step) {
        ++count;
        dir = -1;
        ext = v;
      }
    } else {
      if (v < ext) {
        ext = v;
      } else if (v - ext > step) {
        ++count;
        dir = 1;
        ext = v;
      }
    }
  }
  return count;
}

DecisiveFeatures decisive_features(const io::Motion& motion, const io::Pose& pose,
                                   const GroundingTrack& track, const CheckThresholds& th) {
  if (pose.frames != track.frames || pose.frames < 1)
    throw ValueError(
        cat("decisive features: ", pose.frames, " pose frames, ", track.frames, " track frames"));
  const std::array<int, 2> hands = find_hand_joints(motion.skeleton);
  const double unit = track.unit_scale;
  const Index n = pose.frames;
  DecisiveFeatures d;
  d.frames = n;

  // The body frame of each frame: origin the pelvis, axes the horizontal hip
  // line r (to the right up-leg), up (+Y) and forward = up x r = (r.z, 0, -r.x);
  // a hand's coordinates in it do not change when the body walks or turns.
  // The point followed is on the palm, hand_point cm from the wrist along
  // the hand's bone (the direction of the Hand joint's offset from its parent,
  // turned by the hand's global rotation): a wave from the wrist swings the
  // palm while the wrist itself hardly moves.
  for (std::size_t side = 0; side < 2; ++side) {
    const Eigen::Vector3d offset = motion.skeleton.joint(hands[side]).offset;
    const Eigen::Vector3d bone =
        offset.norm() > 1e-12 ? Eigen::Vector3d(offset / offset.norm()) : Eigen::Vector3d::Zero();
    std::array<std::vector<double>, 3> axis;
    for (auto& a : axis) a.resize(static_cast<std::size_t>(n));
    for (Index f = 0; f < n; ++f) {
      Eigen::Vector3d r = track.up_leg_right.col(f) - track.up_leg_left.col(f);
      r[kUp] = 0;
      const double rn = r.norm();
      r = rn > 1e-12 ? Eigen::Vector3d(r / rn) : Eigen::Vector3d(1, 0, 0);
      const Eigen::Vector3d fwd(r.z(), 0.0, -r.x());
      const Eigen::Vector3d palm = pose.position(f, hands[side]) +
                                   pose.rotation(f, hands[side]) * (bone * (th.hand_point * unit));
      const Eigen::Vector3d rel = (palm - track.pelvis.col(f)) / unit;
      const auto k = static_cast<std::size_t>(f);
      axis[0][k] = rel.dot(r);
      axis[1][k] = rel[kUp];
      axis[2][k] = rel.dot(fwd);
    }
    int rev = 0;
    double range = 0;
    for (const auto& a : axis) {
      rev = std::max(rev, count_reversals(a, th.reversal_step));
      const auto [lo, hi] = std::minmax_element(a.begin(), a.end());
      range = std::max(range, *hi - *lo);
    }
    d.reversals[side] = rev;
    d.hand_range[side] = range;
  }

  const std::vector<double> facing = facing_angles(track);
  d.turn = kDeg * total_turn(facing, facing.size());

  // In the air: every foot joint above its own floor (its lowest height over
  // the clip, contacts::floor_height) by more than flight_height.
  std::array<double, 4> floor{};
  for (std::size_t k = 0; k < 4; ++k)
    floor[k] = contacts::floor_height(track.feet[k].data(), track.feet[k].cols(), kUp);
  bool in_air = false;
  for (Index f = 0; f < n; ++f) {
    bool air = true;
    for (std::size_t k = 0; k < 4 && air; ++k)
      air = track.feet[k](kUp, f) - floor[k] > th.flight_height * unit;
    if (air) {
      ++d.flight_frames;
      if (!in_air) ++d.flight_phases;
    }
    in_air = air;
  }
  return d;
}

DecisiveFeatures decisive_features(const io::Motion& motion, const CheckThresholds& th) {
  const io::Pose pose = io::forward_kinematics(motion);
  return decisive_features(motion, pose, grounding_track(motion, pose), th);
}

const std::vector<std::string>& check_names() {
  static const std::vector<std::string> names = {"wave", "raise",    "hands",
                                                 "turn", "straight", "flight"};
  return names;
}

std::vector<std::string> check_definitions(const CheckThresholds& th) {
  return {cat("wave (wave-*): every hand the content moves reverses direction at least ",
              th.wave_reversals, " times (a reversal: back by more than ", th.reversal_step,
              " cm along an axis of the body frame, at a palm point ", th.hand_point,
              " cm from the wrist)"),
          cat("raise (raise-up-*): every hand the content moves reverses fewer than ",
              th.wave_reversals, " times"),
          cat("hands (wave-*, raise-up-*): the hands the content moves have an extent of at least ",
              th.hand_moves, " cm about the pelvis, the other less"),
          cat("turn (walk-turn-*): the pelvis turns the label's way by at least ", th.turn_min,
              " degrees and within ", th.turn_tolerance, " degrees of the content clip's own turn"),
          cat("straight (walk): the pelvis turns by at most ", th.straight_max, " degrees"),
          cat("flight (run whose content clip has flight): at least ", th.flight_phases,
              " phases with all four foot joints more than ", th.flight_height,
              " cm above their floor")};
}

ContentDemand content_demand(const std::string& c) {
  ContentDemand d;
  const bool hand_action = starts_with(c, "wave-") || starts_with(c, "raise-up-");
  if (hand_action) {
    d.wave = starts_with(c, "wave-");
    d.raise = !d.wave;
    const bool both = contains(c, "both-hands");
    d.hands[0] = both || contains(c, "left-hand");
    d.hands[1] = both || contains(c, "right-hand");
    if (!d.hands[0] && !d.hands[1]) d.wave = d.raise = false;  // not a set-2 name
  } else if (c == "walk-turn-left") {
    d.turn = 1;
  } else if (c == "walk-turn-right") {
    d.turn = -1;
  } else if (c == "walk") {
    d.straight = true;
  } else if (c == "run") {
    d.run = true;
  }
  return d;
}

bool CheckResults::any() const {
  return std::any_of(pass.begin(), pass.end(), [](signed char p) { return p >= 0; });
}

bool CheckResults::all() const {
  return any() && std::none_of(pass.begin(), pass.end(), [](signed char p) { return p == 0; });
}

CheckResults decisive_checks(const std::string& content, const DecisiveFeatures& own,
                             const DecisiveFeatures& out, const CheckThresholds& th) {
  const ContentDemand d = content_demand(content);
  CheckResults r;
  auto set = [&](Check c, bool ok) { r.pass[static_cast<std::size_t>(c)] = ok ? 1 : 0; };
  if (d.wave || d.raise) {
    bool swings = true, still = true, hands = true;
    for (std::size_t h = 0; h < 2; ++h) {
      const bool moves = out.hand_range[h] >= th.hand_moves;
      hands = hands && moves == d.hands[h];
      if (!d.hands[h]) continue;
      swings = swings && out.reversals[h] >= th.wave_reversals;
      still = still && out.reversals[h] < th.wave_reversals;
    }
    set(d.wave ? Check::Wave : Check::Raise, d.wave ? swings : still);
    set(Check::Hands, hands);
  }
  if (d.turn != 0)
    set(Check::Turn,
        out.turn * d.turn >= th.turn_min && std::abs(out.turn - own.turn) <= th.turn_tolerance);
  if (d.straight) set(Check::Straight, std::abs(out.turn) <= th.straight_max);
  // Only a content clip that has flight phases demands them: set 2's elderly
  // runs have none (all 20 training takes), a shuffle rather than a run.
  if (d.run && own.flight_phases >= th.flight_phases)
    set(Check::Flight, out.flight_phases >= th.flight_phases);
  return r;
}

namespace {

// "min / p5 / median / p95 / max" of the values (nearest-rank quantiles).
std::string quantiles(std::vector<double> v, int digits) {
  if (v.empty()) return "–";
  std::sort(v.begin(), v.end());
  auto at = [&](double q) {
    const auto i = static_cast<std::size_t>(std::lround(q * static_cast<double>(v.size() - 1)));
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.*f", digits, v[i]);
    return std::string(buf);
  };
  return at(0) + " / " + at(0.05) + " / " + at(0.5) + " / " + at(0.95) + " / " + at(1);
}

}  // namespace

std::string check_calibration_markdown(const std::vector<LabelledFeatures>& takes,
                                       const CheckThresholds& th) {
  struct Label {
    Index takes = 0;
    std::array<std::vector<double>, 2> reversals, range;
    std::vector<double> turn, flight;
    std::array<Index, kChecks> applies{}, passed{};
  };
  std::map<std::string, Label> labels;
  for (const LabelledFeatures& t : takes) {
    Label& l = labels[t.content];
    ++l.takes;
    for (std::size_t h = 0; h < 2; ++h) {
      l.reversals[h].push_back(t.features.reversals[h]);
      l.range[h].push_back(t.features.hand_range[h]);
    }
    l.turn.push_back(t.features.turn);
    l.flight.push_back(t.features.flight_phases);
    const CheckResults r = decisive_checks(t.content, t.features, t.features, th);
    for (std::size_t c = 0; c < static_cast<std::size_t>(kChecks); ++c)
      if (r.pass[c] >= 0) {
        ++l.applies[c];
        l.passed[c] += r.pass[c];
      }
  }
  std::ostringstream out;
  out << "Figures per content label (min / 5% / median / 95% / max over the takes):\n\n"
         "| content | takes | reversals left | reversals right | extent left (cm) | extent right "
         "(cm) | turn (deg) | flight phases |\n|---|---:|---|---|---|---|---|---|\n";
  for (const auto& [name, l] : labels)
    out << "| " << name << " | " << l.takes << " | " << quantiles(l.reversals[0], 0) << " | "
        << quantiles(l.reversals[1], 0) << " | " << quantiles(l.range[0], 1) << " | "
        << quantiles(l.range[1], 1) << " | " << quantiles(l.turn, 1) << " | "
        << quantiles(l.flight, 0) << " |\n";
  out << "\nPass rates of the checks, every take judged as its own output (passed / takes):\n\n"
         "| content |";
  for (const std::string& c : check_names()) out << " " << c << " |";
  out << "\n|---|";
  for (int c = 0; c < kChecks; ++c) out << "---:|";
  out << "\n";
  for (const auto& [name, l] : labels) {
    out << "| " << name << " |";
    for (std::size_t c = 0; c < static_cast<std::size_t>(kChecks); ++c)
      out << " " << (l.applies[c] ? cat(l.passed[c], " / ", l.applies[c]) : std::string("–"))
          << " |";
    out << "\n";
  }
  out << "\nThresholds:\n\n";
  for (const std::string& d : check_definitions(th)) out << "- " << d << "\n";
  return out.str();
}

}  // namespace nmd::eval
