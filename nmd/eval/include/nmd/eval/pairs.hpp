// Heterogeneous pairs for the CRA/SRA protocol (spec "Evaluation"): a content
// clip and a style clip from different action groups and with different styles,
// drawn without repetition within a trial from a seeded generator.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "nmd/core/random.hpp"
#include "nmd/core/types.hpp"

namespace nmd::eval {

// The action group of a content label. Bandai-Namco set 2: walk, walk-turn-left,
// walk-turn-right and run are "locomotion", wave-* is "wave", raise-up-* is
// "raise". Any other content is a group of its own (its own name).
std::string action_group(const std::string& content);

// What the sampler needs to know of a clip.
struct ClipLabel {
  int content = 0;
  int style = 0;
  int group = 0;  // action group id
};

struct ClipPair {
  int content_clip = 0;  // index into the clips
  int style_clip = 0;
  bool operator==(const ClipPair& o) const {
    return content_clip == o.content_clip && style_clip == o.style_clip;
  }
};

// True when a and b may form a pair: different action groups and different styles.
bool heterogeneous(const ClipLabel& a, const ClipLabel& b);

// Group ids of contents (by action_group), and the group names in id order.
std::vector<int> content_groups(const std::vector<std::string>& contents,
                                std::vector<std::string>* group_names = nullptr);

// n distinct heterogeneous pairs, uniform over all of them (a partial
// Fisher-Yates shuffle of the list of every valid pair). Throws ValueError when
// there are fewer than n valid pairs.
std::vector<ClipPair> sample_pairs(const std::vector<ClipLabel>& clips, Index n, Rng& rng);

// `trials` independent draws of n pairs from one generator seeded with `seed`.
std::vector<std::vector<ClipPair>> sample_trials(const std::vector<ClipLabel>& clips, Index n,
                                                 int trials, std::uint64_t seed);

}  // namespace nmd::eval
