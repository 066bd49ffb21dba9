// The batch path of `nmd transfer --pairs`: one Stylizer reused over many
// pairs (its Session, its foot lock re-initialised only when the rig, the
// options or a longer clip need it) with each style code computed once, against
// a fresh Stylizer per pair that encodes its own style: the BVH text must be
// the same, byte for byte.
#include <catch2/catch.hpp>

#include <string>
#include <vector>

#include "io/motion_data.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/transfer/rig.hpp"
#include "nmd/transfer/stylizer.hpp"

namespace {

using namespace nmd;

// The clip with one leg bone made longer (the constant position channel of
// LowerLeg_L over every frame): another performer's rig for the foot lock.
io::Motion longer_shin(io::Motion m) {
  const int j = m.skeleton.find("LowerLeg_L");
  REQUIRE(j >= 0);
  const int col = m.skeleton.joint(j).position_column[0];
  REQUIRE(col >= 0);
  m.values.col(col).array() += 2.0;
  return m;
}

}  // namespace

TEST_CASE("a reused Stylizer and cached style codes give the bytes of one Stylizer per pair",
          "[transfer][batch][slow]") {
  const std::unique_ptr<ClipModel> model =
      load_clip_model(test::repo_dir() + "/docs/models/nmd-bandai2.safetensors");
  const io::Motion walk = io::read_bvh(test::bandai_file(2, "walk_normal_001"));  // 273 frames
  const io::Motion run = io::read_bvh(test::bandai_file(2, "run_active_002"));    // 65 frames
  const io::Motion wave = io::read_bvh(test::bandai_file(2, "wave-left-hand_elderly_002"));
  const io::Motion raise = io::read_bvh(test::bandai_file(2, "raise-up-right-hand_feminine_001"));
  const io::Motion turn = io::read_bvh(test::bandai_file(2, "walk-turn-left_masculine_001"));
  const io::Motion other = longer_shin(turn);
  // The rig changes between pairs, so a lock kept for the wrong rig would show.
  const io::FeatureLayout& layout = model->data.layout;
  const RigD a = make_rig(layout, turn.skeleton, turn.frame(0));
  const RigD b = make_rig(layout, other.skeleton, other.frame(0));
  REQUIRE((a.offsets != b.offsets));

  TransferOptions planar;
  planar.foot_lock_height = false;
  TransferOptions unlocked;
  unlocked.foot_lock = false;
  TransferOptions half;
  half.strength = 0.5;
  struct Case {
    const io::Motion* content;
    const io::Motion* style;
    TransferOptions options;
  };
  // A short clip after a long one (the lock's buffers reused), another rig and
  // back, other options and back, and styles that repeat.
  const std::vector<Case> cases = {
      {&walk, &raise, {}},  {&run, &raise, {}},    {&turn, &wave, {}}, {&other, &wave, {}},
      {&turn, &raise, {}},  {&wave, &run, planar}, {&run, &wave, {}},  {&raise, &walk, unlocked},
      {&walk, &wave, half}, {&other, &raise, {}},
  };

  Stylizer reused(*model);
  std::vector<std::pair<const io::Motion*, Vector>> codes;  // each style encoded once
  auto code_of = [&](const io::Motion* style) {
    for (const auto& c : codes)
      if (c.first == style) return c.second;
    codes.emplace_back(style, reused.style_code(*style, 8, "style"));
    return codes.back().second;
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const Case& c = cases[i];
    const std::string batch =
        io::format_bvh(reused.transfer(*c.content, code_of(c.style), c.options));
    Stylizer fresh(*model);
    const std::string alone = io::format_bvh(
        fresh.transfer(*c.content, fresh.style_code(*c.style, 8, "style"), c.options));
    INFO("pair " << i);
    REQUIRE(batch.size() == alone.size());
    REQUIRE(batch == alone);
  }
  REQUIRE(codes.size() == 4);
}
