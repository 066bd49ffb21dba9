// Tests of the quaternion features: static joints, sign continuity, and
// motion -> features -> motion on real files (compared through FK).
#include <catch2/catch.hpp>

#include "io/motion_data.hpp"
#include "nmd/core/error.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/features.hpp"
#include "nmd/io/kinematics.hpp"
#include "nmd/io/resample.hpp"

using namespace nmd::io;

namespace {

std::vector<const Motion*> pointers(const std::vector<Motion>& ms) {
  std::vector<const Motion*> out;
  for (const Motion& m : ms) out.push_back(&m);
  return out;
}

void check_features(const nmd::MatrixD& x, const FeatureLayout& layout) {
  REQUIRE(x.rows() == layout.dim());
  for (Eigen::Index k = 0; k < x.rows() / 4; ++k)
    for (Eigen::Index f = 0; f < x.cols(); ++f) {
      CHECK(x.col(f).segment(4 * k, 4).norm() == Approx(1.0).margin(1e-12));
      if (f == 0) CHECK(x(4 * k, 0) >= 0.0);
      if (f > 0) CHECK(x.col(f).segment(4 * k, 4).dot(x.col(f - 1).segment(4 * k, 4)) >= 0.0);
    }
}

// motion -> features -> motion gives the same FK and the same channel values
// up to equivalent Euler angles.
void check_round_trip(const Motion& m, const FeatureLayout& layout) {
  const nmd::MatrixD x = motion_to_features(m, layout);
  check_features(x, layout);
  const Motion back = features_to_motion(x, layout, m);
  const Pose a = forward_kinematics(m), b = forward_kinematics(back);
  CHECK((a.positions - b.positions).cwiseAbs().maxCoeff() <= 1e-9 * skeleton_size(m.skeleton));
  for (Eigen::Index f = 0; f < m.num_frames(); ++f)
    for (const Joint& j : m.skeleton.joints())
      CHECK(local_rotation(j, back.frame(f)).angularDistance(local_rotation(j, m.frame(f))) < 1e-9);
  // Constant channels outside the features come back with their value.
  std::vector<bool> feature_column(static_cast<std::size_t>(m.values.cols()), false);
  for (int j : layout.rotating)
    for (int col : m.skeleton.joint(j).rotation_column)
      feature_column[static_cast<std::size_t>(col)] = true;
  for (std::size_t i = 0; i < layout.constant_columns.size(); ++i)
    if (!feature_column[static_cast<std::size_t>(layout.constant_columns[i])])
      CHECK(
          (back.values.col(layout.constant_columns[i]).array() == layout.constant_values[i]).all());
}

}  // namespace

TEST_CASE("Bandai-Namco: joint_Root is static, Hips carries the translation, D = 84",
          "[io][features]") {
  std::vector<Motion> ms;
  for (const char* stem : {"walk_normal_001", "run_elderly_010", "wave-left-hand_feminine_003",
                           "raise-up-both-hands_exhausted_008"})
    ms.push_back(read_bvh(nmd::test::bandai_file(2, stem)));
  const FeatureLayout layout = make_feature_layout(pointers(ms));
  CHECK(layout.rotating.size() == 21);
  CHECK(layout.dim() == 84);
  REQUIRE(layout.static_joints.size() == 1);
  CHECK(layout.skeleton.joint(layout.static_joints[0]).name == "joint_Root");
  REQUIRE(layout.root >= 0);
  CHECK(layout.skeleton.joint(layout.root).name == "Hips");
  for (const Motion& m : ms) check_round_trip(m, layout);
}

TEST_CASE("Xia: joints that never rotate leave the features", "[io][features]") {
  std::vector<Motion> ms;
  for (const std::string& path : nmd::test::xia_files())
    ms.push_back(resample(read_bvh(path), 30.0));
  const FeatureLayout layout = make_feature_layout(pointers(ms));
  CHECK(layout.skeleton.joint(layout.root).name == "Hips");
  CHECK(layout.rotating.size() + layout.static_joints.size() == 31);
  CHECK(!layout.static_joints.empty());
  for (int j : layout.static_joints) {
    const Joint& joint = layout.skeleton.joint(j);
    for (const Motion& m : ms)
      for (int r = 0; r < 3; ++r) {
        const auto col = m.values.col(joint.rotation_column[static_cast<std::size_t>(r)]);
        CHECK(col.maxCoeff() - col.minCoeff() <= 1e-4);
      }
  }
  for (const Motion& m : ms) check_round_trip(m, layout);
  // With no tolerance for change every joint with rotation channels that moves
  // at all is kept; a negative tolerance keeps all of them.
  CHECK(make_feature_layout(pointers(ms), -1.0).rotating.size() == 31);
}

TEST_CASE("features of a rotation past 180 degrees stay sign-continuous", "[io][features]") {
  Motion m;
  Joint j;
  j.name = "Root";
  j.channels = {Channel::Yrotation, Channel::Xrotation, Channel::Zrotation};
  m.skeleton.add_joint(j);
  m.values.resize(50, 3);
  for (int f = 0; f < 50; ++f)
    m.values.row(f) << -170.0 + 20.0 * f, 0.0, 0.0;  // turns through 360 several times
  const FeatureLayout layout = make_feature_layout({&m});
  const nmd::MatrixD x = motion_to_features(m, layout);
  check_features(x, layout);
  check_round_trip(m, layout);
  // Back conversion keeps the channel continuous (nearest the previous frame).
  const Motion back = features_to_motion(x, layout, m);
  for (int f = 1; f < 50; ++f)
    CHECK(std::abs(back.values(f, 0) - back.values(f - 1, 0) - 20.0) < 1e-9);
}

TEST_CASE("features_to_motion re-normalises and checks its inputs", "[io][features]") {
  const Motion m = read_bvh(nmd::test::bandai_file(2, "walk_normal_001"));
  const FeatureLayout layout = make_feature_layout({&m});
  nmd::MatrixD x = motion_to_features(m, layout);
  const Motion ref = features_to_motion(x, layout, m);
  const Motion scaled = features_to_motion(3.0 * x, layout, m);
  CHECK((scaled.values - ref.values).cwiseAbs().maxCoeff() < 1e-9);
  CHECK_THROWS_AS(features_to_motion(x.topRows(80), layout, m), nmd::ShapeError);
  const Motion shorter = features_to_motion(x.leftCols(10), layout, m);
  CHECK(shorter.num_frames() == 10);
  Motion cut = m;
  cut.values = m.values.topRows(5);
  CHECK_THROWS_WITH(features_to_motion(x, layout, cut), Catch::Contains("has only 5"));
  const Motion xia = read_bvh(nmd::test::xia_files()[0]);
  CHECK_THROWS_AS(motion_to_features(xia, layout), nmd::ValueError);
  CHECK_THROWS_AS(make_feature_layout({}), nmd::ValueError);
  CHECK_THROWS_AS(make_feature_layout({&m, &xia}), nmd::ValueError);
  x(0, 3) = x(1, 3) = x(2, 3) = x(3, 3) = 0.0;
  CHECK_THROWS_AS(features_to_motion(x, layout, m), nmd::ValueError);
}

TEST_CASE("every take of Bandai-Namco set 2 reads and converts to features",
          "[io][features][slow]") {
  const std::vector<std::string> files = nmd::test::bvh_files(nmd::test::bandai_dir(2));
  REQUIRE(files.size() == 2471);
  std::vector<Motion> ms;
  ms.reserve(files.size());
  Eigen::Index frames = 0;
  for (const std::string& f : files) {
    ms.push_back(read_bvh(f));
    const Eigen::Index n = ms.back().num_frames();
    CHECK(n >= 19);  // the data README: files of 19 to 466 frames
    CHECK(n <= 466);
    frames += n;
  }
  CHECK(frames > 320000);  // "about 330,000 frames"
  CHECK(frames < 340000);
  const FeatureLayout layout = make_feature_layout(pointers(ms));
  CHECK(layout.dim() == 84);
  for (const Motion& m : ms) {
    const nmd::MatrixD x = motion_to_features(m, layout);
    CHECK(x.cols() == m.num_frames());
    CHECK((x.colwise().squaredNorm().array() - static_cast<double>(layout.rotating.size()))
              .abs()
              .maxCoeff() < 1e-9);
  }
}
