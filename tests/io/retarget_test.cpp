// Retargeting onto another rig (retarget.hpp): a clip onto its own rig is
// itself; a rig whose legs the joint maps place on the other side, or of
// another topology, is refused by name. (The round trip through a Mixamo rig
// in metres is tests/tools/rig_test.py, read back by an independent reader.)
#include <catch2/catch.hpp>
#include <cstdlib>

#include "nmd/core/error.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/kinematics.hpp"
#include "nmd/io/retarget.hpp"

using namespace nmd::io;
using Catch::Matchers::Contains;

namespace {

Motion xia(const char* stem) {
  const char* env = std::getenv("NMD_TEST_DATA");
  return read_bvh(std::string(env && *env ? env : NMD_DEFAULT_DATA_DIR) + "/xia-test/" + stem +
                  ".bvh");
}

// The skeleton of m with the names of two joints exchanged.
Motion swap_names(Motion m, const char* a, const char* b) {
  Skeleton s;
  for (Joint j : m.skeleton.joints()) {
    if (j.name == a)
      j.name = b;
    else if (j.name == b)
      j.name = a;
    s.add_joint(j);
  }
  m.skeleton = s;
  return m;
}

}  // namespace

TEST_CASE("retarget: a clip onto its own rig is itself", "[io][retarget][real]") {
  const Motion m = xia("angry_01_000");
  const Motion r = retarget(m, m);
  REQUIRE(r.skeleton == m.skeleton);
  REQUIRE(r.num_frames() == m.num_frames());
  const Pose a = forward_kinematics(m), b = forward_kinematics(r);
  CHECK((a.positions - b.positions).cwiseAbs().maxCoeff() < 1e-6);
}

TEST_CASE("retarget: rigs the joint maps do not match are refused", "[io][retarget][real]") {
  const Motion m = xia("angry_01_000");
  // Left and right upper legs named the other way round on the target.
  const Motion swapped = swap_names(m, "LeftUpLeg", "RightUpLeg");
  REQUIRE_THROWS_WITH(retarget(m, swapped), Contains("--rig: the left upper leg is joint") &&
                                                Contains("on the target but joint"));
  // A joint map that says the target is Z up.
  REQUIRE_THROWS_WITH(retarget(m, m, {},
                               {{"left_upper_leg", "LeftUpLeg"},
                                {"left_foot", "LeftFoot"},
                                {"left_toe", "LeftToeBase"},
                                {"right_upper_leg", "RightUpLeg"},
                                {"right_foot", "RightFoot"},
                                {"right_toe", "RightToeBase"},
                                {"left_lower_leg", "LeftLeg"},
                                {"right_lower_leg", "RightLeg"},
                                {"up", "z"}}),
                      Contains("the target's up axis is z, the motion's y"));
  // Fewer joints: not the same topology.
  Motion small = m;
  Skeleton s;
  for (int j = 0; j + 1 < m.skeleton.num_joints(); ++j) s.add_joint(m.skeleton.joint(j));
  small.skeleton = s;
  REQUIRE_THROWS_WITH(retarget(m, small), Contains("the target rig has 30 joints, the motion 31"));
}
