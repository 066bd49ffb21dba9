// `nmd transfer --root model` (TransferOptions::root_model): the output's root
// path integrated from the decoded root channels. A real walk passed through
// the integration with its own channels gives back its own path; one that
// decodes twice its speed walks twice as far; a tiny model with the grounded
// channels transfers with either root; a checkpoint without root channels is
// refused with a message that says so.
#include <catch2/catch.hpp>

#include <cmath>

#include "common/fixture.hpp"
#include "io/motion_data.hpp"
#include "io/xia_model_data.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/feature_convention.hpp"
#include "nmd/io/features.hpp"
#include "nmd/io/kinematics.hpp"
#include "nmd/train/checkpoint.hpp"
#include "nmd/transfer/rig.hpp"
#include "nmd/transfer/stylizer.hpp"

namespace {

using namespace nmd;

const ClipModel& shipped() {
  static const std::unique_ptr<ClipModel> m =
      load_clip_model(test::repo_dir() + "/docs/models/nmd-bandai2.safetensors");
  return *m;
}

// The shipped model's motion data with the grounded channels added: the
// layout of a model trained with --grounded-channels on set 2.
io::ModelData grounded_data() {
  io::ModelData d = shipped().data;
  d.layout.root_channels = true;
  d.layout.contact_joints = io::contact_joints(d.layout.skeleton);
  const Index Q = d.layout.rotation_dim(), D = d.layout.dim();
  d.mean.conservativeResize(D);
  d.stddev.conservativeResize(D);
  d.mean.tail(D - Q).setZero();
  d.stddev.tail(D - Q).setOnes();
  d.stddev[Q + 1] = d.stddev[Q + 2] = 50;  // cm/s, about the data's
  d.stddev[Q + 3] = 5;                     // cm
  d.mean[Q + 3] = 90;
  return d;
}

// The frames of a clip as the stylizer gives them to the session (raw
// quaternions, then the grounded channels).
MatrixD raw_frames(const io::FeatureLayout& l, const io::Motion& m) {
  MatrixD out(l.dim(), m.num_frames());
  out.topRows(l.rotation_dim()) = io::motion_to_features(m, l);
  out.bottomRows(l.dim() - l.rotation_dim()) = io::grounded_channels(m, l);
  return out;
}

}  // namespace

TEST_CASE("a real walk through --root model's integration keeps its own path and heading",
          "[transfer][root_model]") {
  const io::ModelData data = grounded_data();
  const io::FeatureLayout& l = data.layout;
  const io::Motion walk = at_model_rate(io::read_bvh(test::bandai_file(2, "walk_normal_001")));
  const Index F = walk.num_frames(), Q = l.rotation_dim(), k = 4 * l.heading_joint;
  const MatrixD frames = raw_frames(l, walk);
  MatrixD output = frames, content_q = frames.topRows(Q);
  const MatrixD shift = integrate_model_root(l, walk, content_q, output);
  REQUIRE(shift.cols() == F);
  double worst = 0, turned = 0;
  for (Index f = 0; f < F; ++f) {
    worst = std::max(worst, shift.col(f).norm());
    // q and R_y(0) q: the same quaternion.
    turned = std::max(turned, (output.col(f).segment(k, 4) - frames.col(f).segment(k, 4)).norm());
  }
  INFO("largest path change " << worst << " cm, root quaternion change " << turned);
  CHECK(worst < 1e-6);
  CHECK(turned < 1e-9);
  CHECK(content_q == frames.topRows(Q));

  // Twice the decoded planar speed: the path goes twice as far from frame 0,
  // shift = (p_f - p_0) on the ground, and the height is the decoded one.
  MatrixD fast = frames, q2 = frames.topRows(Q);
  fast.row(l.root_row() + 1) *= 2.0;
  fast.row(l.root_row() + 2) *= 2.0;
  fast.row(l.root_row() + 3).array() += 3.0;
  const MatrixD s2 = integrate_model_root(l, walk, q2, fast);
  const io::Pose pose = io::forward_kinematics(walk);
  double worst2 = 0;
  for (Index f = 0; f < F; ++f) {
    Eigen::Vector3d want = pose.position(f, l.root) - pose.position(0, l.root);
    want.y() = 3.0;
    worst2 = std::max(worst2, (s2.col(f) - want).norm());
  }
  INFO("twice the speed: largest error " << worst2 << " cm");
  CHECK(worst2 < 1e-6);
  CHECK(s2.col(F - 1).norm() > 100);  // the walk's metres, not nothing

  // A layout without root channels has nothing to integrate.
  MatrixD plain = frames.topRows(Q), pq = plain;
  REQUIRE_THROWS_AS(integrate_model_root(shipped().data.layout, walk, pq, plain), ValueError);
}

TEST_CASE("the root from the model needs root channels: the shipped model is refused, saying why",
          "[transfer][root_model]") {
  Stylizer s(shipped());
  const io::Motion walk = io::read_bvh(test::bandai_file(2, "walk_normal_001"));
  TransferOptions o;
  o.root_model = true;
  REQUIRE_THROWS_WITH(s.transfer(walk, walk, o),
                      Catch::Contains("needs a checkpoint with root channels") &&
                          Catch::Contains("--grounded-channels"));
}

TEST_CASE("a model with grounded channels transfers with either root", "[transfer][root_model]") {
  const io::ModelData data = grounded_data();
  NmdConfig c;
  c.features = data.layout.dim();
  c.contact_channels = data.layout.contact_dim();
  c.frames = 8;
  c.hidden = 6;
  c.content_dim = 5;
  c.style_dim = 4;
  Nmd model(c, 3);
  const std::string path = test::scratch_path("nmd_root_model_test", "grounded.safetensors");
  save_checkpoint(path, model, data);
  const std::unique_ptr<ClipModel> m = load_clip_model(path);
  REQUIRE(m->weights.config().root_channels == 4);
  REQUIRE(m->weights.config().contact_channels == 4);
  REQUIRE(m->weights.config().joints() == static_cast<Index>(data.layout.rotating.size()));
  REQUIRE(m->data.layout.root_channels);

  Stylizer s(*m);
  const io::Motion walk = io::read_bvh(test::bandai_file(2, "walk_normal_001"));
  const io::Motion style = io::read_bvh(test::bandai_file(2, "walk_elderly_001"));
  const io::Joint& root = walk.skeleton.joint(m->data.layout.root);
  for (const bool lock : {false, true}) {
    TransferOptions o;
    o.foot_lock = lock;
    const io::Motion kept = s.transfer(walk, style, o);
    o.root_model = true;
    const io::Motion moved = s.transfer(walk, style, o);
    REQUIRE(kept.values.allFinite());
    REQUIRE(moved.values.allFinite());
    REQUIRE(moved.num_frames() == walk.num_frames());
    double kept_change = 0, moved_change = 0;
    for (int axis = 0; axis < 3; ++axis) {
      const int col = root.position_column[static_cast<std::size_t>(axis)];
      // The lock lowers the root's height by default (--foot-lock-root
      // lowered): the content's path is its horizontal part then.
      if (lock && axis == 1) continue;
      kept_change = std::max(kept_change,
                             (kept.values.col(col) - walk.values.col(col)).cwiseAbs().maxCoeff());
      moved_change = std::max(moved_change,
                              (moved.values.col(col) - walk.values.col(col)).cwiseAbs().maxCoeff());
    }
    INFO("foot lock " << lock << ": root moved by up to " << moved_change
                      << " (content root: " << kept_change << ")");
    CHECK(kept_change == 0);    // --root content: the content's path, as before
    CHECK(moved_change > 1.0);  // a random decoder's root is not the walk's
  }
}

TEST_CASE("the foot lock on contact channels equal to the content's labels is the default lock",
          "[transfer][contacts_model][foot_lock]") {
  // What `--contacts model` does with a decoder that predicts the labels it
  // was trained on: on real mocap the flags of the grounded channels are the
  // foot lock's own content contacts, and the locked result is the same.
  const io::ModelData data = grounded_data();
  const io::FeatureLayout& l = data.layout;
  const io::Motion walk = at_model_rate(io::read_bvh(test::bandai_file(2, "walk_normal_001")));
  const Index F = walk.num_frames(), Q = l.rotation_dim(), K = l.contact_dim();
  const MatrixD frames = raw_frames(l, walk);
  const MatrixD xq = frames.topRows(Q);
  // An output that needs the lock: the content with its pelvis rocking.
  MatrixD yq = xq;
  const Index hip = 4 * l.heading_joint;
  for (Index f = 0; f < F; ++f) {
    Eigen::Quaterniond q(yq(hip, f), yq(hip + 1, f), yq(hip + 2, f), yq(hip + 3, f));
    q = q *
        Eigen::Quaterniond(Eigen::AngleAxisd(0.15 * std::sin(0.2 * f), Eigen::Vector3d::UnitX()));
    yq(hip, f) = q.w(), yq(hip + 1, f) = q.x(), yq(hip + 2, f) = q.y(), yq(hip + 3, f) = q.z();
  }
  const RigD rig = make_rig(l, walk.skeleton, walk.frame(0));
  REQUIRE(static_cast<Index>(2 * rig.legs.size()) == K);
  const MatrixD root = root_translations(l, walk);
  infer::FootLockT<double> lock;
  REQUIRE(lock.init(rig, F));
  MatrixD by_content(Q, F), by_labels(Q, F);
  REQUIRE(lock.apply(root.data(), xq.data(), yq.data(), F, walk.frame_time, by_content.data()));
  std::vector<unsigned char> labels(static_cast<std::size_t>(K * F));
  Index planted = 0, differ = 0;
  for (Index k = 0; k < K; ++k)
    for (Index f = 0; f < F; ++f) {
      const unsigned char v = frames(l.contact_row() + k, f) > 0.5;
      labels[static_cast<std::size_t>(k * F + f)] = v;
      planted += v;
      differ += v != lock.contacts(static_cast<std::size_t>(k / 2), static_cast<int>(k % 2))[f];
    }
  INFO(planted << " planted joint frames of " << K * F);
  CHECK(planted > K * F / 5);
  CHECK(differ == 0);  // one definition of planted
  REQUIRE(lock.apply(root.data(), xq.data(), yq.data(), F, walk.frame_time, by_labels.data(),
                     labels.data()));
  CHECK(by_labels == by_content);
  CHECK((by_content - yq).cwiseAbs().maxCoeff() > 1e-3);  // the lock did move the legs
  // Flags that differ change the result.
  std::fill(labels.begin(), labels.end(), 0);
  MatrixD unlocked(Q, F);
  REQUIRE(lock.apply(root.data(), xq.data(), yq.data(), F, walk.frame_time, unlocked.data(),
                     labels.data()));
  CHECK(unlocked != by_content);
}
