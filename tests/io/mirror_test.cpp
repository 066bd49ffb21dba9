// Tests of mirroring: joint pairing by name, label mirroring, mirror twice =
// identity, FK of the mirrored motion = reflected FK, and on real takes a
// mirrored left-hand wave that looks like a right-hand wave.
#include <catch2/catch.hpp>

#include "io/motion_data.hpp"
#include "nmd/core/error.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/kinematics.hpp"
#include "nmd/io/mirror.hpp"

using namespace nmd::io;

namespace {

// Offsets of counterparts made exact mirrors (A_parent o_j) and centre joints
// made symmetric, so FK of the mirror must equal the reflection exactly.
Motion symmetrised(const Motion& m, const MirrorMap& map) {
  Motion out = m;
  for (int j = 0; j < m.skeleton.num_joints(); ++j) {
    const int c = map.counterpart[static_cast<std::size_t>(j)];
    const int p = m.skeleton.joint(j).parent;
    const Eigen::Matrix3d ap = p < 0 ? map.world() : map.local[static_cast<std::size_t>(p)];
    const Eigen::Vector3d o = m.skeleton.joint(j).offset;
    if (c == j) out.skeleton.set_offset(j, 0.5 * (o + ap * o));
    if (c > j) out.skeleton.set_offset(c, ap * o);
  }
  return out;
}

// max over frames and joints of |p'_j' - W p_j|.
double reflection_error(const Motion& m, const Motion& mirrored, const MirrorMap& map) {
  const Pose a = forward_kinematics(m), b = forward_kinematics(mirrored);
  double err = 0.0;
  for (Eigen::Index f = 0; f < a.frames; ++f)
    for (int j = 0; j < a.joints; ++j)
      err = std::max(err, (b.position(f, map.counterpart[static_cast<std::size_t>(j)]) -
                           map.world() * a.position(f, j))
                              .norm());
  return err;
}

void check_twice_is_identity(const Motion& m, const MirrorMap& map) {
  const Motion twice = mirror(mirror(m, map), map);
  for (Eigen::Index f = 0; f < m.num_frames(); ++f)
    for (const Joint& j : m.skeleton.joints()) {
      CHECK(local_rotation(j, twice.frame(f)).angularDistance(local_rotation(j, m.frame(f))) <
            1e-9);
      CHECK((local_translation(j, twice.frame(f)) - local_translation(j, m.frame(f))).norm() <
            1e-9);
    }
  // The mirrored channels are as smooth as the original ones (axis-aligned
  // mirrors only permute and negate angles; continuity picks the branch).
  const Motion once = mirror(m, map);
  const auto step = [](const Motion& x) {
    return (x.values.bottomRows(x.num_frames() - 1) - x.values.topRows(x.num_frames() - 1))
        .cwiseAbs()
        .maxCoeff();
  };
  CHECK(step(once) <= step(m) + 1e-6);
}

// Mean over joints of the angle between the time-averaged local rotations.
double mean_pose_distance(const Motion& a, const Motion& b) {
  double total = 0.0;
  for (const Joint& j : a.skeleton.joints()) {
    Eigen::Vector4d sa = Eigen::Vector4d::Zero(), sb = Eigen::Vector4d::Zero();
    const Eigen::Quaterniond ref = local_rotation(j, a.frame(0));
    for (Eigen::Index f = 0; f < a.num_frames(); ++f) {
      const Eigen::Quaterniond q = local_rotation(j, a.frame(f));
      sa += q.dot(ref) < 0 ? Eigen::Vector4d(-q.coeffs()) : Eigen::Vector4d(q.coeffs());
    }
    for (Eigen::Index f = 0; f < b.num_frames(); ++f) {
      const Eigen::Quaterniond q = local_rotation(j, b.frame(f));
      sb += q.dot(ref) < 0 ? Eigen::Vector4d(-q.coeffs()) : Eigen::Vector4d(q.coeffs());
    }
    total +=
        Eigen::Quaterniond(sa.normalized()).angularDistance(Eigen::Quaterniond(sb.normalized()));
  }
  return total / a.skeleton.num_joints();
}

}  // namespace

TEST_CASE("joint names pair by suffix, prefix and CMU's L/R", "[io][mirror]") {
  CHECK(mirror_joint_name("Hand_L") == "Hand_R");
  CHECK(mirror_joint_name("Hand_R") == "Hand_L");
  CHECK(mirror_joint_name("foot.l") == "foot.r");
  CHECK(mirror_joint_name("LeftUpLeg") == "RightUpLeg");
  CHECK(mirror_joint_name("RightHandIndex1") == "LeftHandIndex1");
  CHECK(mirror_joint_name("mixamorig:LeftArm") == "mixamorig:RightArm");
  CHECK(mirror_joint_name("left_knee") == "right_knee");
  CHECK(mirror_joint_name("LHipJoint") == "RHipJoint");
  CHECK(mirror_joint_name("RThumb") == "LThumb");
  CHECK(mirror_joint_name("LowerBack") == "LowerBack");
  CHECK(mirror_joint_name("Hips") == "Hips");
  CHECK(mirror_joint_name("R") == "R");
}

TEST_CASE("labels mirror left and right as whole words", "[io][mirror]") {
  CHECK(mirror_label("wave-left-hand") == "wave-right-hand");
  CHECK(mirror_label("wave-right-hand") == "wave-left-hand");
  CHECK(mirror_label("walk-turn-left") == "walk-turn-right");
  CHECK(mirror_label("walk-turn-right") == "walk-turn-left");
  CHECK(mirror_label("raise-up-left-hand") == "raise-up-right-hand");
  CHECK(mirror_label("raise-up-both-hands") == "raise-up-both-hands");
  CHECK(mirror_label("walk_left_Right LEFT") == "walk_right_Left RIGHT");
  CHECK(mirror_label("leftover") == "leftover");
  CHECK(mirror_label("") == "");
}

TEST_CASE("pairs of the Xia and Bandai-Namco skeletons", "[io][mirror]") {
  const Motion xia = read_bvh(nmd::test::xia_files()[0]);
  std::vector<int> cp = mirror_pairs(xia.skeleton);
  int paired = 0;
  for (int j = 0; j < xia.skeleton.num_joints(); ++j)
    paired += cp[static_cast<std::size_t>(j)] != j;
  CHECK(paired == 24);
  CHECK(cp[static_cast<std::size_t>(xia.skeleton.find("LHipJoint"))] ==
        xia.skeleton.find("RHipJoint"));
  CHECK(cp[static_cast<std::size_t>(xia.skeleton.find("LowerBack"))] ==
        xia.skeleton.find("LowerBack"));
  const Motion bn = read_bvh(nmd::test::bandai_file(2, "walk_normal_001"));
  cp = mirror_pairs(bn.skeleton);
  paired = 0;
  for (int j = 0; j < bn.skeleton.num_joints(); ++j) paired += cp[static_cast<std::size_t>(j)] != j;
  CHECK(paired == 16);
  CHECK(cp[static_cast<std::size_t>(bn.skeleton.find("Toes_L"))] == bn.skeleton.find("Toes_R"));
}

TEST_CASE("pairs that do not mirror the hierarchy are an error", "[io][mirror]") {
  const Motion m = parse_bvh(
      "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n"
      " JOINT Arm_L\n {\n  OFFSET 1 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
      "  JOINT Arm_R\n  {\n   OFFSET 1 0 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n  }\n "
      "}\n}\n"
      "MOTION\nFrames: 0\nFrame Time: 0.1\n",
      "bad.bvh");
  CHECK_THROWS_WITH(mirror_pairs(m.skeleton), Catch::Contains("parents are not counterparts"));
}

TEST_CASE("local mirrors of the Bandai-Namco skeleton follow its joint frames", "[io][mirror]") {
  const Motion m = read_bvh(nmd::test::bandai_file(2, "walk_normal_001"));
  const MirrorMap map = make_mirror_map(m.skeleton, {&m});
  // Hips: Spine along +X, UpperLeg_L/R at -+Y: the offsets fix A = diag(1, -1, 1).
  CHECK((map.local[static_cast<std::size_t>(m.skeleton.find("Hips"))] -
         Eigen::Vector3d(1, -1, 1).asDiagonal().toDenseMatrix())
            .norm() == 0.0);
  // Arms: right bones point along -X where left ones point along +X.
  const Eigen::Matrix3d a = map.local[static_cast<std::size_t>(m.skeleton.find("UpperArm_L"))];
  CHECK(a(0, 0) == -1.0);
  CHECK(map.lateral_axis != 1);  // Y is up: never the lateral axis
  for (int j = 0; j < m.skeleton.num_joints(); ++j) {
    const Eigen::Matrix3d& l = map.local[static_cast<std::size_t>(j)];
    CHECK(l.determinant() == Approx(-1.0));
    CHECK((l * map.local[static_cast<std::size_t>(map.counterpart[static_cast<std::size_t>(j)])] -
           Eigen::Matrix3d::Identity())
              .norm() < 1e-12);
  }
}

TEST_CASE("mirroring twice is the identity and FK of the mirror is the reflected FK",
          "[io][mirror]") {
  struct Case {
    std::string path;
    double tolerance;  // of the real (slightly asymmetric) skeleton, fraction of its size
  };
  const std::vector<Case> cases = {
      {nmd::test::xia_files()[0], 0.03},
      {nmd::test::xia_files()[3], 0.03},
      {nmd::test::bandai_file(2, "walk-turn-left_normal_001"), 2e-3},
      {nmd::test::bandai_file(2, "wave-left-hand_feminine_003"), 2e-3}};
  for (const Case& c : cases) {
    INFO(c.path);
    const Motion m = read_bvh(c.path);
    const double size = skeleton_size(m.skeleton);
    for (int axis : {-1, 0, 2}) {
      INFO("lateral axis " << axis);
      const MirrorMap map = make_mirror_map(m.skeleton, {&m}, axis);
      if (axis >= 0) CHECK(map.lateral_axis == axis);
      check_twice_is_identity(m, map);
      CHECK(reflection_error(m, mirror(m, map), map) < c.tolerance * size);
      const Motion sym = symmetrised(m, map);
      CHECK(reflection_error(sym, mirror(sym, map), map) < 1e-9 * size);
    }
  }
}

TEST_CASE("a mirrored left-hand wave looks like a right-hand wave", "[io][mirror]") {
  const Motion left = read_bvh(nmd::test::bandai_file(2, "wave-left-hand_normal_001"));
  const Motion right = read_bvh(nmd::test::bandai_file(2, "wave-right-hand_normal_001"));
  const MirrorMap map = make_mirror_map(left.skeleton, {&left, &right});
  const Motion mirrored = mirror(left, map);
  const double before = mean_pose_distance(left, right),
               after = mean_pose_distance(mirrored, right);
  INFO("mean joint angle to the right-hand wave: original " << before << " rad, mirrored "
                                                            << after);
  CHECK(after < 0.5 * before);
  // The default map (from the motion alone) chooses the same local mirrors.
  const MirrorMap own = make_mirror_map(left.skeleton, {&left}, map.lateral_axis);
  for (std::size_t j = 0; j < map.local.size(); ++j)
    CHECK((own.local[j] - map.local[j]).norm() == 0.0);
}
