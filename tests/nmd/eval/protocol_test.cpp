// The rows of the protocol: the posture swap construction, and the calibration
// rows wired as they should be (output = content clip has the real-mocap CRA on
// the same pairs, output = style clip its SRA), with small untrained classifiers
// over synthetic clips; the still-pose row and its fixed style-dyn answer.
#include <catch2/catch.hpp>
#include <cmath>

#include "nmd/core/error.hpp"
#include "nmd/core/random.hpp"
#include "nmd/eval/protocol.hpp"

using namespace nmd;
using namespace nmd::eval;

namespace {

// D x F unit quaternions (J = D / 4) drawn at random.
Matrix random_quaternions(Index d, Index f, Rng& rng) {
  Matrix m(d, f);
  rng.fill_normal(m);
  for (Index c = 0; c < f; ++c)
    for (Index j = 0; j < d; j += 4) m.col(c).segment<4>(j).normalize();
  return m;
}

}  // namespace

TEST_CASE("posture swap: the content clip's movement about the style clip's mean pose",
          "[eval][posture]") {
  Rng rng(3);
  const Index d = 12, f = 40;
  const Matrix style = random_quaternions(d, 25, rng);
  // A content clip that holds one pose becomes the style clip's mean pose.
  Matrix still(d, f);
  still.colwise() = random_quaternions(d, 1, rng).col(0);
  const Matrix held = posture_swap(still, style);
  Vector target = style.rowwise().mean();
  for (Index j = 0; j < d; j += 4) target.segment<4>(j).normalize();
  for (Index c = 0; c < f; ++c) REQUIRE((held.col(c) - target).norm() < 1e-5);

  // In general every frame is normalize(x_f - mean(x) + mean(style)), unit per joint.
  const Matrix content = random_quaternions(d, f, rng);
  const Matrix out = posture_swap(content, style);
  REQUIRE(out.cols() == f);
  const Vector shift = style.rowwise().mean() - content.rowwise().mean();
  for (Index c = 0; c < f; ++c) {
    for (Index j = 0; j < d; j += 4) {
      const Vector want = (content.col(c) + shift).segment<4>(j).normalized();
      REQUIRE((out.col(c).segment<4>(j) - want).norm() < 1e-5);
      REQUIRE(std::abs(out.col(c).segment<4>(j).norm() - 1) < 1e-5);
    }
  }
  // Its own posture changes nothing (up to the re-normalisation).
  REQUIRE((posture_swap(content, content) - content).cwiseAbs().maxCoeff() < 1e-5);
  REQUIRE_THROWS_AS(posture_swap(content, random_quaternions(8, 5, rng)), ShapeError);
}

TEST_CASE("calibration rows: output = content / style clip reproduce the real-mocap numbers",
          "[eval][calibration]") {
  Rng rng(7);
  const Index d = 8;
  ClassifierSet set;
  set.frames = 32;
  set.hop = 8;
  set.contents = {"raise-up-both-hands", "walk", "wave-both-hands"};
  set.styles = {"a", "b", "c"};
  set.stats.mean = Vector::Zero(d);
  set.stats.stddev = Vector::Ones(d);
  set.stats.dyn_std = Vector::Constant(d, 0.1f);
  ClassifierConfig c;
  c.features = d;
  c.frames = 32;
  c.hidden = 6;
  c.classes = 3;
  set.content = std::make_unique<MotionClassifier>("content", c, 1);
  set.style = std::make_unique<MotionClassifier>("style", c, 2);
  c.input = ClassifierInput::Dynamics;
  set.style_dyn = std::make_unique<MotionClassifier>("style_dyn", c, 3);
  for (MotionClassifier* net : {set.content.get(), set.style.get(), set.style_dyn.get()})
    net->set_num_threads(1);  // tiny batches: a second thread only adds overhead

  // Nine clips, one per (content, style) cell; each content is its own group.
  std::vector<EvalClip> clips;
  for (int content = 0; content < 3; ++content) {
    for (int style = 0; style < 3; ++style) {
      EvalClip e;
      e.label = {content, style, content};
      // Scaled so the untrained classifiers do not answer one class for all.
      e.features = 3 * random_quaternions(d, 40 + 8 * style, rng);
      clips.push_back(std::move(e));
    }
  }
  const auto trials = sample_trials(clip_labels(clips), 12, 3, 5);
  Protocol protocol(set, clips, trials);
  const RowResult real = protocol.real_mocap();
  const RowResult as_content = protocol.output_content_clip();
  const RowResult as_style = protocol.output_style_clip();
  REQUIRE(as_content.cra == real.cra);
  REQUIRE(as_style.sra == real.sra);
  REQUIRE(as_style.sra_dyn == real.sra_dyn);
  REQUIRE(as_content.content_confusion.counts() == real.content_confusion.counts());
  REQUIRE(as_style.style_confusion.counts() == real.style_confusion.counts());

  // Recomputed by hand from the classifiers: real mocap judges the content clip
  // for content, the style clip for style; output = content clip judges the
  // content clip for style too.
  for (std::size_t t = 0; t < trials.size(); ++t) {
    double cra = 0, sra = 0, content_sra = 0;
    for (const ClipPair& p : trials[t]) {
      const EvalClip& cc = clips[static_cast<std::size_t>(p.content_clip)];
      const EvalClip& sc = clips[static_cast<std::size_t>(p.style_clip)];
      cra += set.content->classify_clip(cc.features, set.stats) == cc.label.content;
      sra += set.style->classify_clip(sc.features, set.stats) == sc.label.style;
      content_sra += set.style->classify_clip(cc.features, set.stats) == sc.label.style;
    }
    const double n = static_cast<double>(trials[t].size());
    REQUIRE(real.cra[t] == cra / n);
    REQUIRE(real.sra[t] == sra / n);
    REQUIRE(as_content.sra[t] == content_sra / n);
  }
  // A posture swap row is scored on the same pairs (and counts every pair).
  REQUIRE(protocol.posture_swap_row().content_confusion.total() == 36);

  // A still output has no dynamics: the style-dyn classifier answers one class
  // for every pair, the one it gives an all-zero input.
  const RowResult still = protocol.still_pose_row();
  const int fixed = argmax(set.style_dyn->window_logits(Matrix::Zero(d, 32), 1, set.stats).col(0));
  REQUIRE(still.style_dyn_confusion.counts().col(fixed).sum() == 36);
}

TEST_CASE("still pose: the style clip's mean pose, unit quaternions, every frame",
          "[eval][posture]") {
  Rng rng(4);
  const Matrix style = random_quaternions(8, 30, rng);
  const Matrix still = still_pose(style, 50);
  REQUIRE(still.cols() == 50);
  Vector want = style.rowwise().mean();
  want.segment<4>(0).normalize();
  want.segment<4>(4).normalize();
  for (Index f = 0; f < 50; ++f) REQUIRE((still.col(f) - want).norm() < 1e-6);
  REQUIRE_THROWS_AS(still_pose(style, 0), ShapeError);
}
