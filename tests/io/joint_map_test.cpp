// The joint map: the three naming schemes (Bandai-Namco, CMU/Xia, Mixamo), a
// map file for other names, the unit scale from the leg length, the errors
// (the missing role and the skeleton's joints named), and the rows that travel
// in a checkpoint.
#include <catch2/catch.hpp>
#include <fstream>

#include "io/motion_data.hpp"
#include "io/scratch.hpp"
#include "nmd/core/checkpoint_schema.hpp"
#include "nmd/core/error.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/joint_map.hpp"
#include "nmd/io/model_data.hpp"

using namespace nmd::io;
using Catch::Matchers::Contains;

namespace {

// A biped: a root, the hips, a spine of `spine` joints up to a head, and two
// legs of upper, lower, foot and toe joints; names from `n` (13 names: root,
// hips, spine..., head, then left upper..toe, right upper..toe; an empty root
// name: the hips are the root, as in Mixamo's rigs). Legs hang down
// -Y with bones of `thigh` and `shin` length units.
Skeleton biped(const std::vector<std::string>& n, double thigh, double shin) {
  using C = Channel;
  Skeleton s;
  auto add = [&](const std::string& name, int parent, Eigen::Vector3d offset) {
    Joint j;
    j.name = name;
    j.parent = parent;
    j.offset = offset;
    j.channels = {C::Zrotation, C::Xrotation, C::Yrotation};
    if (parent < 0 || (n[0].empty() && name == n[1]))
      j.channels.insert(j.channels.begin(), {C::Xposition, C::Yposition, C::Zposition});
    return s.add_joint(j);
  };
  const int root = n[0].empty() ? -1 : add(n[0], -1, {0, 0, 0});
  const int hips = add(n[1], root, {0, thigh + shin, 0});
  int p = hips;
  for (std::size_t k = 2; k < 5; ++k) p = add(n[k], p, {0, 0.2 * thigh, 0});
  for (int side = 0; side < 2; ++side) {
    const std::size_t b = 5 + 4 * static_cast<std::size_t>(side);
    const double x = side == 0 ? 0.2 * thigh : -0.2 * thigh;
    int q = add(n[b], hips, {x, 0, 0});
    q = add(n[b + 1], q, {0, -thigh, 0});
    q = add(n[b + 2], q, {0, -shin, 0});
    add(n[b + 3], q, {0, 0, 0.25 * thigh});
  }
  return s;
}

const std::vector<std::string> kBandai = {
    "joint_Root", "Hips",   "Spine",      "Chest",      "Head",   "UpperLeg_L", "LowerLeg_L",
    "Foot_L",     "Toes_L", "UpperLeg_R", "LowerLeg_R", "Foot_R", "Toes_R"};

std::vector<std::string> mixamo_names() {
  std::vector<std::string> n = {
      "",         "Hips",        "Spine",      "Spine1",   "Head",      "LeftUpLeg",   "LeftLeg",
      "LeftFoot", "LeftToeBase", "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase"};
  for (std::string& s : n)
    if (!s.empty()) s = "mixamorig:" + s;
  return n;
}

std::string write_text(const std::string& name, const std::string& text) {
  const std::string p = nmd::test::scratch_dir("joint_map_" + name) + "/map.csv";
  std::ofstream(p) << text;
  return p;
}

}  // namespace

TEST_CASE("joint map: Bandai-Namco names, the unit from the leg", "[io][joint_map]") {
  const Skeleton s = biped(kBandai, 39.0, 41.0);
  const JointMap m = find_joint_map(s);
  CHECK(m.scheme == "Bandai-Namco");
  CHECK(m.root == 0);
  CHECK(s.joint(m.hips).name == "Hips");
  REQUIRE(m.spine.size() == 3);
  CHECK(s.joint(m.spine[0]).name == "Spine");
  CHECK(s.joint(m.spine[2]).name == "Head");
  CHECK(s.joint(m.legs[0].upper).name == "UpperLeg_L");
  CHECK(s.joint(m.legs[0].lower).name == "LowerLeg_L");
  CHECK(s.joint(m.legs[1].foot).name == "Foot_R");
  CHECK(s.joint(m.legs[1].toe).name == "Toes_R");
  CHECK(m.up == 1);
  // 39 + 41 = 80 cm, the reference leg: one unit per centimetre.
  CHECK(m.unit_scale == Approx(80.0 / kReferenceLegLength));
}

TEST_CASE("joint map: Mixamo names in metres", "[io][joint_map]") {
  const Skeleton s = biped(mixamo_names(), 0.45, 0.43);
  const JointMap m = find_joint_map(s);
  CHECK(m.scheme == "Mixamo");
  CHECK(s.joint(m.hips).name == "mixamorig:Hips");
  CHECK(s.joint(m.spine.front()).name == "mixamorig:Spine");
  CHECK(s.joint(m.legs[0].foot).name == "mixamorig:LeftFoot");
  CHECK(s.joint(m.legs[1].toe).name == "mixamorig:RightToeBase");
  // 0.88 m of leg: 0.011 metres per centimetre of a Bandai-Namco body.
  CHECK(m.unit_scale == Approx(0.88 / kReferenceLegLength));
}

TEST_CASE("joint map: CMU names on a real Xia clip", "[io][joint_map][real]") {
  const Motion xia = read_bvh(nmd::test::data_dir() + "/xia-test/angry_01_000.bvh");
  const Skeleton& s = xia.skeleton;
  const JointMap m = find_joint_map(s);
  CHECK(m.scheme == "CMU");
  CHECK(s.joint(m.hips).name == "Hips");
  // Hips' children are LHipJoint, RHipJoint and LowerBack: the spine is the
  // path to the head, not the first child.
  REQUIRE_FALSE(m.spine.empty());
  CHECK(s.joint(m.spine.front()).name == "LowerBack");
  CHECK(s.joint(m.spine.back()).name == "Head");
  CHECK(s.joint(m.legs[0].upper).name == "LeftUpLeg");
  CHECK(s.joint(m.legs[0].toe).name == "LeftToeBase");
  CHECK(s.joint(m.legs[1].lower).name == "RightLeg");
  // The CMU skeleton's leg is about 14.6 units long: far from centimetres.
  double leg = 0;
  for (const char* j : {"LeftLeg", "LeftFoot", "RightLeg", "RightFoot"})
    leg += s.joint(s.find(j)).offset.norm() / 2;
  CHECK(m.unit_scale == Approx(leg / kReferenceLegLength));
  CHECK(m.unit_scale < 0.25);
}

TEST_CASE("joint map: other names from a map file", "[io][joint_map]") {
  const std::vector<std::string> names = {"root",    "pelvis", "spine_01", "spine_02", "head",
                                          "thigh_l", "calf_l", "foot_l",   "ball_l",   "thigh_r",
                                          "calf_r",  "foot_r", "ball_r"};
  const Skeleton s = biped(names, 18.0, 17.0);  // inches
  REQUIRE_THROWS_WITH(find_joint_map(s), Contains("follow no known scheme") &&
                                             Contains("thigh_l, calf_l") &&
                                             Contains("--joints map.csv"));
  const std::string path = write_text("ue",
                                      "# an Unreal-style rig\nrole,joint\n"
                                      "hips,pelvis\nleft_upper_leg,thigh_l\nleft_lower_leg,calf_l\n"
                                      "left_foot,foot_l\nleft_toe,ball_l\n"
                                      "right_upper_leg,thigh_r\nright_lower_leg,calf_r\n"
                                      "right_foot,foot_r\nright_toe,ball_r\nup,Y\n");
  const JointMapRows rows = read_joint_map_file(path);
  const JointMap m = resolve_joint_map(rows, s, path);
  CHECK(m.scheme == path);
  CHECK(s.joint(m.hips).name == "pelvis");
  CHECK(s.joint(m.spine.front()).name == "spine_01");  // not given: the path to the head
  CHECK(s.joint(m.legs[0].toe).name == "ball_l");
  CHECK(s.joint(m.legs[1].lower).name == "calf_r");
  CHECK(m.unit_scale == Approx(35.0 / kReferenceLegLength));

  // The rows of the resolved map give the same map again (what a checkpoint holds).
  const JointMapRows back = parse_joint_map_rows(format_joint_map_rows(joint_map_rows(m, s)), "x");
  const JointMap m2 = resolve_joint_map(back, s, "x");
  CHECK(m2.hips == m.hips);
  CHECK(m2.spine == m.spine);
  CHECK(m2.legs[1].toe == m.legs[1].toe);
  CHECK(m2.up == m.up);
}

TEST_CASE("joint map: errors name the role, the row and the joints", "[io][joint_map]") {
  std::vector<std::string> n = kBandai;
  n[8] = "Toe_Left";
  const Skeleton s = biped(n, 39.0, 41.0);
  // Seven of the eight Bandai-Namco leg joints: the missing one is named.
  REQUIRE_THROWS_WITH(find_joint_map(s), Contains("Bandai-Namco names are incomplete") &&
                                             Contains("missing left_toe (Toes_L)") &&
                                             Contains("Toe_Left") && Contains("--joints"));
  const JointMapRows partial = {{"left_upper_leg", "UpperLeg_L"},
                                {"left_foot", "Foot_L"},
                                {"right_upper_leg", "UpperLeg_R"},
                                {"right_foot", "Foot_R"},
                                {"right_toe", "Toes_R"}};
  REQUIRE_THROWS_WITH(
      resolve_joint_map(partial, s, "map.csv"),
      Contains("map.csv") && Contains("no joint for the roles left_toe") && Contains("Toe_Left"));
  JointMapRows wrong = partial;
  wrong.emplace_back("left_toe", "Toes_L");
  REQUIRE_THROWS_WITH(
      resolve_joint_map(wrong, s, "map.csv"),
      Contains("left_toe 'Toes_L' is not a joint of the skeleton") && Contains("Toe_Left"));
  JointMapRows swapped = partial;
  swapped.emplace_back("left_toe", "Hips");
  REQUIRE_THROWS_WITH(resolve_joint_map(swapped, s, "map.csv"),
                      Contains("left_toe 'Hips' is not below left_foot 'Foot_L'"));

  // The file's own errors name the line.
  CHECK_THROWS_WITH(
      read_joint_map_file(write_text("role", "role,joint\nhips,Hips\nknee,LowerLeg_L\n")),
      Contains("map.csv:3: unknown role 'knee'") && Contains("left_lower_leg"));
  CHECK_THROWS_WITH(read_joint_map_file(write_text("twice", "role,joint\nhips,Hips\nhips,Spine\n")),
                    Contains("map.csv:3: the role 'hips' is given twice"));
  CHECK_THROWS_WITH(read_joint_map_file(write_text("header", "name,joint\nhips,Hips\n")),
                    Contains("map.csv:1: expected a header with the columns role,joint"));
  CHECK_THROWS_WITH(read_joint_map_file(write_text("short", "role,joint\nhips\n")),
                    Contains("map.csv:2: expected 2 columns, got 1"));
  const Skeleton ok = biped(kBandai, 39.0, 41.0);
  CHECK_THROWS_WITH(resolve_joint_map({{"up", "w"}}, ok, "map.csv"),
                    Contains("up is 'w', expected x, y or z"));
}

TEST_CASE("joint map: a checkpoint carries the map file's rows", "[io][joint_map]") {
  const Motion xia = read_bvh(nmd::test::data_dir() + "/xia-test/angry_01_000.bvh");
  ModelData data;
  FeatureLayout& l = data.layout;
  l.skeleton = xia.skeleton;
  for (int j = 0; j < xia.skeleton.num_joints(); ++j)
    if (xia.skeleton.joint(j).num_rotations == 3) l.rotating.push_back(j);
  l.root = 0;
  // A map that differs from the automatic one (the spine starts higher up):
  // the checkpoint must give it back, not find the automatic one.
  l.joint_map = {{"hips", "Hips"},
                 {"spine", "Spine"},
                 {"left_upper_leg", "LeftUpLeg"},
                 {"left_lower_leg", "LeftLeg"},
                 {"left_foot", "LeftFoot"},
                 {"left_toe", "LeftToeBase"},
                 {"right_upper_leg", "RightUpLeg"},
                 {"right_lower_leg", "RightLeg"},
                 {"right_foot", "RightFoot"},
                 {"right_toe", "RightToeBase"}};
  const nmd::Index D = l.dim();
  data.mean = nmd::Vector::Zero(D);
  data.stddev = nmd::Vector::Ones(D);
  data.styles = {"angry"};
  data.contents = {"walk"};
  SafetensorsWriter w;
  write_model_data(w, data, D);
  const Checkpoint c = Checkpoint::from_bytes(w.serialise(), "map.safetensors");
  REQUIRE(c.has_metadata(nmd::schema::kJointMap));
  REQUIRE(c.has_metadata(nmd::schema::kRigUnitScale));
  const ModelData back = read_model_data(c, D);
  const JointMap m = joint_map_for(back.layout.skeleton, back.layout.joint_map);
  CHECK(xia.skeleton.joint(m.spine.front()).name == "Spine");
  CHECK(m.unit_scale == Approx(find_joint_map(xia.skeleton).unit_scale));
}
