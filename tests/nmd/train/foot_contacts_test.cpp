// The foot-speed term's data (nmd/train/foot_contacts.hpp) on real Bandai-Namco
// set-2 takes: the tape's forward kinematics of a take's features against io's
// kinematics of its BVH, and the contact labels of a small data set: the
// hand-checked frames of a walk, mirrors with their legs swapped, and the
// batch layout of the training windows' contacts.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>

#include "io/motion_data.hpp"
#include "io/scratch.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/dataset.hpp"
#include "nmd/io/kinematics.hpp"
#include "nmd/io/resample.hpp"
#include "nmd/train/foot_contacts.hpp"
#include "nmd/train/run.hpp"

namespace fs = std::filesystem;
using nmd::Index;
using nmd::Matrix;

TEST_CASE("foot_positions of a real take's features is io's kinematics, root-centred",
          "[train][foot]") {
  const nmd::io::Motion m = nmd::io::read_bvh(nmd::test::bandai_file(2, "walk_normal_001"));
  const nmd::io::FeatureLayout layout = nmd::io::make_feature_layout({&m});
  const Index D = layout.dim();
  const nmd::FootSkeleton s =
      nmd::foot_skeleton(nmd::io::derive_rig(layout), nmd::Vector::Zero(D), nmd::Vector::Ones(D),
                         m.fps());  // features as they are
  const nmd::io::JointMap map = nmd::io::find_joint_map(m.skeleton);
  const Matrix x = nmd::io::motion_to_features(m, layout).cast<nmd::Scalar>();
  nmd::ag::Tape tape;
  const Matrix p = nmd::foot_positions(tape.constant(x), s).value();  // 12 x F
  const nmd::io::Pose pose = nmd::io::forward_kinematics(m);
  const int root = layout.rotating[0];
  const int joints[4] = {map.legs[0].foot, map.legs[0].toe, map.legs[1].foot, map.legs[1].toe};
  REQUIRE(m.skeleton.joint(joints[1]).name == "Toes_L");
  double worst = 0;
  for (Index f = 0; f < m.num_frames(); ++f)
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d want = pose.position(f, joints[k]) - pose.position(f, root);
      worst = std::max(worst, (p.block<3, 1>(3 * k, f).cast<double>() - want).norm());
    }
  INFO("worst foot joint error " << worst << " cm over " << m.num_frames() << " frames");
  // float features and positions about 100 cm from the root; the rest offsets
  // equal set 2's position channels to 1e-5 cm.
  CHECK(worst < 1e-3);
  CHECK(s.velocity_scale == Approx(0.3));  // 30 fps, unit_scale 1: cm per frame -> m/s

  // Canonical features: the root's quaternion without its heading, so the same
  // positions come out turned about the up axis (Y) by the frame's heading:
  // the heights and the horizontal distances from the root are io's.
  nmd::io::FeatureLayout canonical = layout;
  for (std::size_t k = 0; k < layout.rotating.size(); ++k)
    if (layout.rotating[k] == layout.root) canonical.heading_joint = static_cast<int>(k);
  REQUIRE(canonical.heading_joint == 0);
  canonical.side_axis = nmd::io::root_side_axis(canonical);
  nmd::MatrixT<float> xc = nmd::io::motion_to_features(m, layout).cast<float>();
  nmd::io::canonicalize_take(xc, canonical);
  const Matrix pc = nmd::foot_positions(tape.constant(xc.cast<nmd::Scalar>()), s).value();
  double worst_c = 0, turned = 0;
  for (Index f = 0; f < m.num_frames(); ++f)
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d want = pose.position(f, joints[k]) - pose.position(f, root);
      const Eigen::Vector3d got = pc.block<3, 1>(3 * k, f).cast<double>();
      worst_c = std::max(worst_c, std::abs(got.y() - want.y()));
      worst_c = std::max(worst_c,
                         std::abs(std::hypot(got.x(), got.z()) - std::hypot(want.x(), want.z())));
      turned = std::max(turned, (got - want).norm());
    }
  INFO("canonical: worst height or horizontal-distance error " << worst_c << " cm, largest turn "
                                                               << turned << " cm");
  CHECK(worst_c < 1e-3);
  CHECK(turned > 1);  // the heading really was taken out
}

TEST_CASE("contact labels of a data set: hand-checked frames, mirrors, batches", "[train][foot]") {
  const std::string dir = nmd::test::scratch_dir("foot_contacts_set");
  for (const char* stem : {"walk_normal_001", "walk_elderly_001"}) {
    const std::string name = std::string("dataset-2_") + stem + ".bvh";
    fs::copy_file(nmd::test::bandai_file(2, stem), dir + "/" + name,
                  fs::copy_options::overwrite_existing);
  }
  nmd::io::DatasetOptions o;
  o.use_cache = false;
  o.threads = 1;
  o.splits.validation = 0;
  o.splits.test = 0;
  const nmd::io::Dataset ds = nmd::io::Dataset::build(dir, nmd::io::data_set_by_key("bandai2"), o);
  REQUIRE(ds.takes().size() == 4);  // two sources, two mirrors
  const std::vector<nmd::MatrixT<float>> labels = nmd::take_foot_contacts(ds);
  REQUIRE(labels.size() == 4);
  int normal = -1, mirror = -1;
  for (std::size_t i = 0; i < ds.takes().size(); ++i) {
    const nmd::io::DatasetTake& t = ds.takes()[i];
    REQUIRE(labels[i].rows() == 4);
    REQUIRE(labels[i].cols() == t.frames);
    if (t.name == "dataset-2_walk_normal_001") (t.mirrored ? mirror : normal) = static_cast<int>(i);
  }
  REQUIRE(normal >= 0);
  REQUIRE(mirror >= 0);
  // The hand-checked frames of tests/nmd/infer/foot_lock_test.cpp: the left
  // ankle and toe stand on frames 53, 56, 88 and swing on 37, 71, 105.
  for (Index f : {53, 56, 88}) CHECK(labels[normal].col(f).head(2).minCoeff() == 1);
  for (Index f : {37, 71, 105}) CHECK(labels[normal].col(f).head(2).maxCoeff() == 0);
  // A walk plants each foot for part of the take, not all of it or none.
  for (Index r = 0; r < 4; ++r) {
    const double share = labels[normal].row(r).mean();
    INFO("foot joint " << r << " planted on " << share << " of the frames");
    CHECK(share > 0.2);
    CHECK(share < 0.8);
  }
  CHECK(labels[mirror].topRows(2) == labels[normal].bottomRows(2));
  CHECK(labels[mirror].bottomRows(2) == labels[normal].topRows(2));

  nmd::TrainingData data = nmd::training_data_from(ds, "bandai2");
  nmd::add_foot_contacts(data, ds);
  CHECK(data.foot.foot_joints() == 4);
  const std::vector<Index> train = ds.window_ids(nmd::io::Split::Train);
  const std::vector<int> windows = {3, 0, static_cast<int>(train.size()) - 1};
  const Matrix c = data.train_contacts(windows);
  const Index T = ds.window_length(), B = 3;
  REQUIRE(c.rows() == 4);
  REQUIRE(c.cols() == T * B);
  for (Index b = 0; b < B; ++b) {
    const nmd::io::DatasetWindow& w =
        ds.windows()[static_cast<std::size_t>(train[static_cast<std::size_t>(windows[b])])];
    for (Index t = 0; t < T; ++t)
      CHECK(c.col(t * B + b) ==
            labels[static_cast<std::size_t>(w.take)].col(w.start + t).cast<nmd::Scalar>());
  }
}
