// The numbers of the protocol on hand-made cases: confusion matrices, the
// sample standard deviation, and CRA / SRA / SRA-dyn of a row with known
// predictions, trial by trial.
#include <catch2/catch.hpp>
#include <cmath>

#include "nmd/core/error.hpp"
#include "nmd/eval/metrics.hpp"
#include "nmd/eval/protocol.hpp"

using namespace nmd::eval;

TEST_CASE("a confusion matrix counts true x predicted", "[eval][metrics]") {
  Confusion c(3);
  c.add(0, 0);
  c.add(0, 2);
  c.add(1, 1);
  c.add(2, 0);
  REQUIRE(c.total() == 4);
  REQUIRE(c.correct() == 2);
  REQUIRE(c.accuracy() == 0.5);
  REQUIRE(c.count(0, 2) == 1);
  REQUIRE(c.count(2, 0) == 1);
  REQUIRE(c.count(2, 2) == 0);
  Confusion d(3);
  d.add(2, 2);
  c.merge(d);
  REQUIRE(c.accuracy() == 0.6);
  REQUIRE_THROWS_AS(c.add(3, 0), nmd::ValueError);
  REQUIRE_THROWS_AS(c.add(0, -1), nmd::ValueError);
  REQUIRE_THROWS_AS(c.merge(Confusion(2)), nmd::ValueError);
  REQUIRE(Confusion(4).accuracy() == 0.0);
}

TEST_CASE("mean and sample standard deviation over trials", "[eval][metrics]") {
  const MeanStd s = mean_std({0.5, 0.7, 0.9});
  REQUIRE(s.mean == Approx(0.7));
  REQUIRE(s.std == Approx(0.2));  // sqrt((0.04 + 0 + 0.04) / 2), not / 3
  REQUIRE(mean_std({0.25}).std == 0.0);
  REQUIRE_THROWS_AS(mean_std({}), nmd::ValueError);
}

TEST_CASE("a row scores CRA, SRA and SRA-dyn per trial from known predictions", "[eval][metrics]") {
  // Four clips: (content, style, group).
  const std::vector<ClipLabel> clips = {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {0, 1, 0}};
  const std::vector<std::vector<ClipPair>> trials = {{{0, 1}, {1, 2}, {2, 3}, {3, 2}},
                                                     {{0, 2}, {1, 0}}};
  // The "model" keeps the content of clips 0 and 1 (and calls clip 2's
  // content 1), gives the style clip's style unless the style clip is 2, and
  // its dynamics classifier always answers style 1.
  auto judge = [&](const ClipPair& p) {
    Prediction q;
    const int c = clips[static_cast<std::size_t>(p.content_clip)].content;
    q.content = c == 2 ? 1 : c;
    q.style = p.style_clip == 2 ? 0 : clips[static_cast<std::size_t>(p.style_clip)].style;
    q.style_dyn = 1;
    return PairJudgement{q, q, {}, {}};
  };
  const RowResult r = score_row("hand-made", trials, clips, 3, 3, judge);
  // Trial 1: contents 0,1,2,0 -> predicted 0,1,1,0: 3/4. Styles wanted 1,2,1,2 ->
  // predicted 1,0,1,0: 2/4. Dynamics 1,1,1,1: 2/4.
  // Trial 2: contents 0,1 -> 0,1: 1. Styles wanted 2,0 -> 0,0: 1/2. Dynamics: 0.
  REQUIRE(r.cra == std::vector<double>{0.75, 1.0});
  REQUIRE(r.sra == std::vector<double>{0.5, 0.5});
  REQUIRE(r.sra_dyn == std::vector<double>{0.5, 0.0});
  // Own style: the content clip's style (clips 0..3: 0, 1, 2, 1). Trial 1
  // predicts styles 1, 0, 1, 0 for own 0, 1, 2, 1: none; dynamics 1 for all:
  // the pairs of content clips 1 and 3. Trial 2: styles 0, 0 for own 0, 1:
  // one; dynamics: content clip 1.
  REQUIRE(r.own_style == std::vector<double>{0.0, 0.5});
  REQUIRE(r.own_style_dyn == std::vector<double>{0.5, 0.5});
  REQUIRE(r.own_style_stat.mean == Approx(0.25));
  REQUIRE(r.cra_stat.mean == Approx(0.875));
  REQUIRE(r.cra_stat.std == Approx(std::sqrt(2 * 0.125 * 0.125)));
  REQUIRE(r.sra_stat.std == 0.0);
  REQUIRE(r.sra_dyn_stat.mean == Approx(0.25));
  // Pooled confusion: content 2 predicted as 1 once, style 2 predicted as 0 three times.
  REQUIRE(r.content_confusion.total() == 6);
  REQUIRE(r.content_confusion.count(2, 1) == 1);
  REQUIRE(r.content_confusion.count(0, 0) == 3);
  REQUIRE(r.style_confusion.count(2, 0) == 3);
  REQUIRE(r.style_confusion.count(1, 1) == 2);
  REQUIRE(r.style_confusion.count(0, 0) == 1);
  REQUIRE(r.style_dyn_confusion.count(2, 1) == 3);
  // Every pair is kept, in order, with its trial and position (pairs.csv's lines).
  REQUIRE(r.pairs.size() == 6);
  REQUIRE(r.pairs[4].trial == 1);
  REQUIRE(r.pairs[4].index == 0);
  REQUIRE(r.pairs[4].pair == ClipPair{0, 2});
  REQUIRE(r.pairs[2].judgement.content.content == 1);  // clip 2's content called 1
  REQUIRE(!r.pairs[0].judgement.grounding);
}
