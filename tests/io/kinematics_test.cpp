// Tests of forward kinematics: a hand-made chain with known answers, the
// rotation convention checked on real files, position channels as translation.
#include <catch2/catch.hpp>

#include "io/motion_data.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/kinematics.hpp"

using namespace nmd::io;

namespace {

// Reorders every joint's rotation channels (values follow their channels): the
// same numbers read with the opposite composition order.
Motion reversed_rotation_order(const Motion& m) {
  Motion out;
  out.frame_time = m.frame_time;
  for (const Joint& src : m.skeleton.joints()) {
    Joint j = src;
    std::vector<Channel> rot;
    j.channels.clear();
    for (Channel c : src.channels) (is_rotation(c) ? rot : j.channels).push_back(c);
    j.channels.insert(j.channels.end(), rot.rbegin(), rot.rend());
    out.skeleton.add_joint(j);
  }
  out.values = m.values;
  for (int ji = 0; ji < m.skeleton.num_joints(); ++ji) {
    const Joint& a = m.skeleton.joint(ji);
    const Joint& b = out.skeleton.joint(ji);
    for (int r = 0; r < a.num_rotations; ++r)
      for (int s = 0; s < b.num_rotations; ++s)
        if (b.rotation_axis[static_cast<std::size_t>(s)] ==
            a.rotation_axis[static_cast<std::size_t>(r)])
          out.values.col(b.rotation_column[static_cast<std::size_t>(s)]) =
              m.values.col(a.rotation_column[static_cast<std::size_t>(r)]);
  }
  return out;
}

// Over the frames, the spread of the lowest non-root joint's height: feet on
// the floor keep it small when the rotations compose the right way.
double floor_spread(const Motion& m) {
  const Pose p = forward_kinematics(m);
  double lo = INFINITY, hi = -INFINITY;
  for (Eigen::Index f = 0; f < p.frames; ++f) {
    double low = INFINITY;
    for (int j = 0; j < p.joints; ++j)
      if (m.skeleton.joint(j).parent >= 0) low = std::min(low, p.position(f, j)[1]);
    lo = std::min(lo, low);
    hi = std::max(hi, low);
  }
  return hi - lo;
}

}  // namespace

TEST_CASE("FK of a hand-made chain", "[io][kinematics]") {
  const Motion m = parse_bvh(
      "HIERARCHY\nROOT A\n{\n OFFSET 1 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation "
      "Xrotation Yrotation\n"
      " JOINT B\n {\n  OFFSET 2 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
      "  JOINT C\n  {\n   OFFSET 0 3 0\n   CHANNELS 0\n  }\n }\n}\n"
      "MOTION\nFrames: 2\nFrame Time: 0.5\n0 0 0 0 0 0 0 0 0\n10 20 30 90 0 0 0 90 0\n",
      "chain.bvh");
  const Pose p = forward_kinematics(m);
  // Frame 0: rest. The root's position channels replace its OFFSET.
  CHECK((p.position(0, 0) - Eigen::Vector3d(0, 0, 0)).norm() < 1e-12);
  CHECK((p.position(0, 1) - Eigen::Vector3d(2, 0, 0)).norm() < 1e-12);
  CHECK((p.position(0, 2) - Eigen::Vector3d(2, 3, 0)).norm() < 1e-12);
  // Frame 1: root at (10,20,30) turned 90 about Z (x -> y); B turned 90 about X (y -> z).
  CHECK((p.position(1, 1) - Eigen::Vector3d(10, 22, 30)).norm() < 1e-12);
  CHECK((p.position(1, 2) - Eigen::Vector3d(10, 22, 33)).norm() < 1e-12);
  CHECK(p.rotation(1, 2).angularDistance(axis_rotation(2, 90.0) * axis_rotation(0, 90.0)) < 1e-12);
  CHECK(skeleton_size(m.skeleton) ==
        Approx(3.0));  // B at (3,0,0), C at (3,3,0); the root is left out
}

TEST_CASE("the BVH rotation convention keeps real feet on the floor", "[io][kinematics]") {
  // Xia (ZYX) and Bandai-Namco (ZXY): read as R = R_first * R_second * R_third,
  // the lowest point stays within a few percent of the body size; composed the
  // other way round it wanders by far more.
  for (const std::string& path :
       {nmd::test::xia_files()[0], nmd::test::bandai_file(2, "walk_normal_001"),
        nmd::test::bandai_file(2, "walk_active_002"),
        nmd::test::bandai_file(1, "walk_normal_001")}) {
    INFO(path);
    const Motion m = read_bvh(path);
    const double size = skeleton_size(m.skeleton);
    const double right = floor_spread(m), wrong = floor_spread(reversed_rotation_order(m));
    CHECK(right < 0.05 * size);
    CHECK(wrong > 3.0 * right);
  }
}

TEST_CASE("position channels below the root keep Bandai-Namco bone lengths", "[io][kinematics]") {
  const Motion m = read_bvh(nmd::test::bandai_file(2, "walk_normal_001"));
  const Pose p = forward_kinematics(m);
  for (int j = 2; j < m.skeleton.num_joints(); ++j) {
    const int parent = m.skeleton.joint(j).parent;
    const double rest = m.skeleton.joint(j).offset.norm();
    for (Eigen::Index f = 0; f < p.frames; f += 17)
      CHECK((p.position(f, j) - p.position(f, parent)).norm() == Approx(rest).margin(1e-3));
  }
}
