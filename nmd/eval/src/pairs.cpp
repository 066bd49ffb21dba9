// The heterogeneous pair sampler.
#include "nmd/eval/pairs.hpp"

#include <algorithm>

#include "nmd/core/error.hpp"

namespace nmd::eval {
namespace {

bool starts_with(const std::string& s, const char* prefix) {
  return s.rfind(prefix, 0) == 0;
}

}  // namespace

std::string action_group(const std::string& content) {
  if (content == "walk" || content == "run" || starts_with(content, "walk-turn-"))
    return "locomotion";
  if (starts_with(content, "wave-")) return "wave";
  if (starts_with(content, "raise-up-")) return "raise";
  return content;
}

bool heterogeneous(const ClipLabel& a, const ClipLabel& b) {
  return a.group != b.group && a.style != b.style;
}

std::vector<int> content_groups(const std::vector<std::string>& contents,
                                std::vector<std::string>* group_names) {
  std::vector<std::string> names;
  std::vector<int> out;
  for (const std::string& c : contents) {
    const std::string g = action_group(c);
    auto it = std::find(names.begin(), names.end(), g);
    if (it == names.end()) it = names.insert(names.end(), g);
    out.push_back(static_cast<int>(it - names.begin()));
  }
  if (group_names != nullptr) *group_names = names;
  return out;
}

std::vector<ClipPair> sample_pairs(const std::vector<ClipLabel>& clips, Index n, Rng& rng) {
  if (n < 1) throw ValueError(cat("sample_pairs: ", n, " pairs asked for"));
  std::vector<ClipPair> all;
  for (std::size_t c = 0; c < clips.size(); ++c)
    for (std::size_t s = 0; s < clips.size(); ++s)
      if (heterogeneous(clips[c], clips[s]))
        all.push_back({static_cast<int>(c), static_cast<int>(s)});
  if (static_cast<Index>(all.size()) < n)
    throw ValueError(cat("sample_pairs: ", n, " pairs asked for, but the ", clips.size(),
                         " clips form only ", all.size(), " heterogeneous pairs"));
  // Partial Fisher-Yates: the first n entries become a uniform draw without repetition.
  for (Index i = 0; i < n; ++i) {
    const std::size_t j =
        static_cast<std::size_t>(i) +
        static_cast<std::size_t>(
            rng.below(static_cast<std::uint64_t>(all.size()) - static_cast<std::uint64_t>(i)));
    std::swap(all[static_cast<std::size_t>(i)], all[j]);
  }
  all.resize(static_cast<std::size_t>(n));
  return all;
}

std::vector<std::vector<ClipPair>> sample_trials(const std::vector<ClipLabel>& clips, Index n,
                                                 int trials, std::uint64_t seed) {
  if (trials < 1) throw ValueError(cat("sample_trials: ", trials, " trials asked for"));
  Rng rng(seed);
  std::vector<std::vector<ClipPair>> out;
  for (int t = 0; t < trials; ++t) out.push_back(sample_pairs(clips, n, rng));
  return out;
}

}  // namespace nmd::eval
