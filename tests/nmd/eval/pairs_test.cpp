// The heterogeneous pair sampler: action groups of set 2, the rules hold for
// every pair, no pair twice in a trial, seeded draws.
#include <catch2/catch.hpp>
#include <set>

#include "nmd/core/error.hpp"
#include "nmd/eval/pairs.hpp"

using namespace nmd::eval;
using nmd::Index;

namespace {

const std::vector<std::string> kContents = {"raise-up-both-hands",
                                            "raise-up-left-hand",
                                            "raise-up-right-hand",
                                            "run",
                                            "walk",
                                            "walk-turn-left",
                                            "walk-turn-right",
                                            "wave-both-hands",
                                            "wave-left-hand",
                                            "wave-right-hand"};

// Every (content, style) cell with `per_cell` clips.
std::vector<ClipLabel> grid(int styles, int per_cell) {
  const std::vector<int> groups = content_groups(kContents);
  std::vector<ClipLabel> clips;
  for (int c = 0; c < static_cast<int>(kContents.size()); ++c)
    for (int s = 0; s < styles; ++s)
      for (int k = 0; k < per_cell; ++k)
        clips.push_back({c, s, groups[static_cast<std::size_t>(c)]});
  return clips;
}

}  // namespace

TEST_CASE("set 2 contents fall into locomotion, wave and raise", "[eval][pairs]") {
  std::vector<std::string> names;
  const std::vector<int> g = content_groups(kContents, &names);
  REQUIRE(names == std::vector<std::string>{"raise", "locomotion", "wave"});
  REQUIRE(g == std::vector<int>{0, 0, 0, 1, 1, 1, 1, 2, 2, 2});
  REQUIRE(action_group("walk-turn-left") == "locomotion");
  REQUIRE(action_group("kick") == "kick");             // unknown contents are groups of their own
  REQUIRE_FALSE(heterogeneous({0, 1, 0}, {1, 2, 0}));  // same group
  REQUIRE_FALSE(heterogeneous({0, 1, 0}, {4, 1, 1}));  // same style
  REQUIRE(heterogeneous({0, 1, 0}, {4, 2, 1}));
}

TEST_CASE("every pair is heterogeneous and appears once per trial", "[eval][pairs]") {
  const std::vector<ClipLabel> clips = grid(7, 2);
  const auto trials = sample_trials(clips, 300, 5, 11);
  REQUIRE(trials.size() == 5);
  for (const auto& trial : trials) {
    REQUIRE(trial.size() == 300);
    std::set<std::pair<int, int>> seen;
    for (const ClipPair& p : trial) {
      const ClipLabel& c = clips[static_cast<std::size_t>(p.content_clip)];
      const ClipLabel& s = clips[static_cast<std::size_t>(p.style_clip)];
      REQUIRE(c.group != s.group);
      REQUIRE(c.style != s.style);
      REQUIRE(seen.insert({p.content_clip, p.style_clip}).second);
    }
  }
  REQUIRE(trials[0] != trials[1]);  // trials are independent draws
}

TEST_CASE("the same seed draws the same pairs, another seed others", "[eval][pairs]") {
  const std::vector<ClipLabel> clips = grid(3, 1);
  REQUIRE(sample_trials(clips, 20, 2, 5) == sample_trials(clips, 20, 2, 5));
  REQUIRE(sample_trials(clips, 20, 2, 5) != sample_trials(clips, 20, 2, 6));
}

TEST_CASE("all valid pairs can be drawn, and no more", "[eval][pairs]") {
  // Two styles, one clip per cell: a content clip pairs with the 2 contents
  // (raise) + 4 (locomotion) + 3 (wave) outside its group, in the other style.
  const std::vector<ClipLabel> clips = grid(2, 1);
  Index valid = 0;
  for (const ClipLabel& a : clips)
    for (const ClipLabel& b : clips) valid += heterogeneous(a, b) ? 1 : 0;
  REQUIRE(valid == 2 * (3 * 7 + 4 * 6 + 3 * 7));
  nmd::Rng rng(1);
  const std::vector<ClipPair> all = sample_pairs(clips, valid, rng);
  std::set<std::pair<int, int>> distinct;
  for (const ClipPair& p : all) distinct.insert({p.content_clip, p.style_clip});
  REQUIRE(distinct.size() == static_cast<std::size_t>(valid));
  REQUIRE_THROWS_AS(sample_pairs(clips, valid + 1, rng), nmd::ValueError);
  REQUIRE_THROWS_AS(sample_pairs(clips, 0, rng), nmd::ValueError);
  REQUIRE_THROWS_AS(sample_trials(clips, 1, 0, 1), nmd::ValueError);
}
