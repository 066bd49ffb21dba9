// Tests of the BVH reader and writer: a hand-written file with odd formatting,
// exact round trips of real files, and one clear error per kind of broken file.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>

#include "io/motion_data.hpp"
#include "nmd/core/error.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/kinematics.hpp"

using namespace nmd::io;

namespace {

// Two roots' worth of odd formatting: CRLF, tabs, runs of spaces, a joint name
// with a space, a rotation-only joint, a position-only joint, End Sites.
const char* kOddFile =
    "HIERARCHY\r\n"
    "ROOT  Hips\r\n"
    "{\r\n"
    "\tOFFSET 1.5 \t 2 -3e-1\r\n"
    "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\r\n"
    "\tJOINT Left Leg\r\n"
    "\t{\r\n"
    "\t\tOFFSET 0 -10 0\r\n"
    "\t\tCHANNELS 3 Xrotation Yrotation Zrotation\r\n"
    "\t\tEnd Site\r\n"
    "\t\t{\r\n"
    "\t\t\tOFFSET 0 -5 1\r\n"
    "\t\t}\r\n"
    "\t}\r\n"
    "\tJOINT Slider\r\n"
    "\t{\r\n"
    "\t\tOFFSET 2 0 0\r\n"
    "\t\tCHANNELS 1 Yposition\r\n"
    "\t}\r\n"
    "}\r\n"
    "MOTION\r\n"
    "Frames:\t2\r\n"
    "Frame Time: 0.0333333\r\n"
    "  1 2 3 4 5 6   7 8 9 10\r\n"
    "\t-1 +2 3.25e1 0 0 0 0 0 0 -0.000000  \r\n"
    "\r\n";

// Writes `text` to a temporary file and returns the error message of reading it.
std::string error_of(const std::string& text) {
  const std::string path =
      (std::filesystem::temp_directory_path() / "nmd_bvh_test_broken.bvh").string();
  std::ofstream(path, std::ios::binary) << text;
  try {
    read_bvh(path);
  } catch (const nmd::IoError& e) {
    std::filesystem::remove(path);
    return e.what();
  }
  std::filesystem::remove(path);
  return "no error";
}

const std::string kHeader =
    "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Xposition Yposition Zposition\n"
    "  JOINT Chest\n  {\n    OFFSET 0 1 0\n    CHANNELS 2 Zrotation Xrotation\n"
    "    End Site\n    {\n      OFFSET 0 1 0\n    }\n  }\n}\n";  // 15 lines, 5 channels

void require_same(const Motion& a, const Motion& b) {
  REQUIRE(a.skeleton == b.skeleton);
  REQUIRE(a.frame_time == b.frame_time);
  REQUIRE(a.values.rows() == b.values.rows());
  REQUIRE(a.values.cols() == b.values.cols());
  CHECK((a.values.array() == b.values.array()).all());
}

// parse -> write -> parse is identical, and FK agrees to 1e-4 of the skeleton's size.
void check_round_trip(const std::string& path) {
  INFO(path);
  const Motion m = read_bvh(path);
  const Motion back = parse_bvh(format_bvh(m), "formatted " + path);
  require_same(m, back);
  const Pose pa = forward_kinematics(m), pb = forward_kinematics(back);
  CHECK((pa.positions - pb.positions).cwiseAbs().maxCoeff() <= 1e-4 * skeleton_size(m.skeleton));
  CHECK(format_bvh(back) == format_bvh(m));
}

}  // namespace

TEST_CASE("the reader takes odd whitespace, CRLF, End Sites and any channel list", "[io][bvh]") {
  const Motion m = parse_bvh(kOddFile, "odd.bvh");
  const Skeleton& sk = m.skeleton;
  REQUIRE(sk.num_joints() == 3);
  REQUIRE(sk.num_channels() == 10);
  CHECK(sk.joint(0).name == "Hips");
  CHECK(sk.joint(1).name == "Left Leg");
  CHECK(sk.joint(1).parent == 0);
  CHECK(sk.joint(2).parent == 0);
  CHECK(sk.joint(0).offset == Eigen::Vector3d(1.5, 2.0, -0.3));
  REQUIRE(sk.joint(1).end_sites.size() == 1);
  CHECK(sk.joint(1).end_sites[0] == Eigen::Vector3d(0.0, -5.0, 1.0));
  CHECK(sk.joint(1).euler_order().name() == "XYZ");
  CHECK(sk.joint(0).euler_order().name() == "ZXY");
  CHECK(sk.joint(2).num_rotations == 0);
  CHECK(sk.joint(2).position_column == std::array<int, 3>{-1, 9, -1});
  CHECK(m.frame_time == 0.0333333);
  REQUIRE(m.num_frames() == 2);
  CHECK(m.values(0, 9) == 10.0);
  CHECK(m.values(1, 1) == 2.0);
  CHECK(m.values(1, 2) == 32.5);
  CHECK(std::signbit(m.values(1, 9)));  // -0 survives
  require_same(m, parse_bvh(format_bvh(m), "formatted"));
}

TEST_CASE("every Xia file round-trips exactly", "[io][bvh]") {
  const std::vector<std::string> files = nmd::test::xia_files();
  REQUIRE(files.size() == 17);
  for (const std::string& f : files) check_round_trip(f);
  const Motion m = read_bvh(files[0]);
  CHECK(m.skeleton.num_joints() == 31);
  CHECK(m.skeleton.num_channels() == 6 + 30 * 3);
}

TEST_CASE("Bandai-Namco files round-trip exactly", "[io][bvh]") {
  for (const char* stem : {"walk_normal_001", "wave-left-hand_feminine_003", "run_elderly_010"})
    check_round_trip(nmd::test::bandai_file(2, stem));
  check_round_trip(nmd::test::bandai_file(1, "bow_masculinity_001"));
  const Motion m = read_bvh(nmd::test::bandai_file(2, "walk_normal_001"));
  CHECK(m.skeleton.num_joints() == 22);
  CHECK(m.skeleton.num_channels() == 22 * 6);
  CHECK(m.num_frames() == 273);
}

TEST_CASE("write_bvh writes a file that reads back identically", "[io][bvh]") {
  const Motion m = parse_bvh(kOddFile, "odd.bvh");
  const std::string path =
      (std::filesystem::temp_directory_path() / "nmd_bvh_test_write.bvh").string();
  write_bvh(path, m);
  CHECK_FALSE(std::filesystem::exists(path + ".tmp"));
  require_same(m, read_bvh(path));
  std::filesystem::remove(path);
  CHECK_THROWS_AS(write_bvh("/nonexistent-dir/x.bvh", m), nmd::IoError);
  CHECK_THROWS_WITH(read_bvh("/nonexistent-dir/x.bvh"), Catch::Contains("/nonexistent-dir/x.bvh"));
}

TEST_CASE("broken files give one error naming the file, the line and what was expected",
          "[io][bvh]") {
  struct Case {
    std::string text;
    std::string expect;  // a substring of the message, after "file:line:"
    int line;
  };
  const std::string motion = "MOTION\nFrames: 2\nFrame Time: 0.1\n";  // lines 16-18
  const std::vector<Case> cases = {
      {kHeader + motion + "1 2 3 4 5\n1 2 3 4\n", "frame 2 has 4 values, the hierarchy declares 5",
       20},
      {kHeader + motion + "1 2 3 4 5 6\n1 2 3 4 5\n", "more than the 5 values", 19},
      {kHeader + motion + "1 2 3 4 5\n1 2 x 4 5\n",
       "expected a number (value 3 of frame 2), found 'x'", 20},
      {kHeader + motion + "1 2 3 4 5\n1 2 3.5.1 4 5\n", "found '3.5.1'", 20},
      {kHeader + motion + "1 2 3 4 nan\n1 2 3 4 5\n", "found 'nan'", 19},
      {kHeader + motion + "1 2 3 4 5\n", "truncated: Frames: 2 but the file holds 1 frames", 20},
      {kHeader + motion + "1 2 3 4 5\n1 2 3 4 5\n1 2 3 4 5\n", "Frames: 2 but frame data continues",
       21},
      {kHeader + "MOTION\nFrames: 2\nFrame Time: 0.1\n1 2 3 4 5\n\n",
       "truncated: Frames: 2 but the file holds 1", 21},
      {kHeader, "truncated: expected ROOT or MOTION, found end of file", 16},
      {kHeader + "MOTION\n", "expected 'Frames:', found end of file", 17},
      {kHeader + "MOTION\nFrames: -3\n", "expected the frame count", 17},
      {kHeader + "MOTION\nFrames: 1\nFrame Tme: 0.1\n", "expected 'Frame Time:'", 18},
      {kHeader + "MOTION\nFrames: 1\nFrame Time: 0\n1 2 3 4 5\n",
       "the frame time must be in (0, 1] seconds", 18},
      {kHeader + "MOTION\nFrames: 2\nFrame Time: 1000\n1 2 3 4 5\n1 2 3 4 5\n",
       "the frame time must be in (0, 1] seconds, found '1000'", 18},
      {kHeader + "MOTION\nFrames: 1\nFrame Time: 0.1 7\n1 2 3 4 5\n", "after the frame time", 18},
      {"HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Xposition Yposition Zrot\n}\n",
       "expected a channel name (Xposition ... Zrotation) for joint 'Hips', found 'Zrot'", 5},
      {"HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 2 Xposition Xposition\n}\n",
       "channel Xposition repeated", 5},
      {"HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 7\n}\n", "declares 7 channels", 5},
      {"HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS three\n}\n", "expected a channel count",
       5},
      {"HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n  CHANNELS 0\n}\n",
       "expected an OFFSET value (a number), found 'CHANNELS'", 5},
      {"HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  JOINT\n  {\n",
       "expected a joint name after 'JOINT'", 5},
      {"HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  JOINT {\n", "expected a joint name", 5},
      {"HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  JOINT Hips\n  {\n  OFFSET 0 0 0\n  "
       "}\n}\nMOTION\n",
       "joint name 'Hips' already used on line 2", 5},
      {"HIERARCHY\nROOT Hips\n{\n  CHANNELS 0\n}\nMOTION\n", "joint 'Hips' (line 2) has no OFFSET",
       5},
      {"HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  JOINT Chest\n  {\n    OFFSET 0 1 0\n",
       "truncated: end of file inside joint 'Chest' opened on line 5", 8},
      {"HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\nMOTION\nFrames: 0\n", "MOTION inside joint 'Hips'",
       5},
      {"HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  End Site\n  {\n    OFFSET 1 2\n  }\n}\n",
       "expected an OFFSET value (a number), found '}'", 8},
      {"HIERARCHY\nROOT Hips\n  OFFSET 0 0 0\n", "expected '{' after 'ROOT'", 3},
      {"HIERARCHY\nMOTION\n", "MOTION before any ROOT", 2},
      {"HIERARCHY\n}\n", "'}' without an open joint", 2},
      {"HIERARCHY\nJOINT A\n", "JOINT outside of a ROOT", 2},
      {"HIERACHY\n", "expected HIERARCHY, found 'HIERACHY'", 1},
      {"", "expected HIERARCHY, found end of file", 1},
      {"HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  FOO\n",
       "expected ROOT, JOINT, End Site, OFFSET, CHANNELS", 5},
      {"HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n\n",
       "the hierarchy has no channels, but Frames: 1", 7},
  };
  const std::string path =
      (std::filesystem::temp_directory_path() / "nmd_bvh_test_broken.bvh").string();
  for (const Case& c : cases) {
    INFO(c.text);
    const std::string msg = error_of(c.text);
    CHECK_THAT(msg, Catch::Contains(c.expect));
    CHECK_THAT(msg, Catch::StartsWith(path + ":" + std::to_string(c.line) + ": "));
  }
  // A file cut anywhere is an error, never a partial motion.
  const std::string good = kHeader + motion + "1 2 3 4 5\n1 2 3 4 5\n";
  for (std::size_t cut = 0; cut + 1 < good.size(); ++cut) {
    const std::string text = good.substr(0, cut);
    INFO(cut);
    CHECK_THROWS_AS(parse_bvh(text, "cut.bvh"), nmd::IoError);
  }
  CHECK_NOTHROW(parse_bvh(good, "good.bvh"));
}

TEST_CASE("hierarchies past the limits are refused: joints, nesting - many siblings are fine",
          "[io][bvh]") {
  // 10,000 nested joints (the writer would indent each line by its depth).
  std::string deep = "HIERARCHY\nROOT J0\n{\nOFFSET 0 0 0\n";
  for (int i = 1; i < 10000; ++i) deep += "JOINT J" + std::to_string(i) + "\n{\nOFFSET 0 1 0\n";
  REQUIRE_THROWS_WITH(parse_bvh(deep, "deep.bvh"),
                      Catch::Matchers::Contains("joints nested more than 256 deep"));
  // 100,000 siblings: refused at the joint limit, after one hash lookup each.
  std::string wide = "HIERARCHY\nROOT R\n{\nOFFSET 0 0 0\n";
  for (int i = 0; i < 100000; ++i) wide += "JOINT S" + std::to_string(i) + "\n{\nOFFSET 0 1 0\n}\n";
  REQUIRE_THROWS_WITH(parse_bvh(wide, "wide.bvh"),
                      Catch::Matchers::Contains("more than 4096 joints"));
  // At the limits a file reads: 4,096 joints, 256 deep.
  std::string ok =
      "HIERARCHY\nROOT J0\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n";
  for (int i = 256; i < 4096; ++i) ok += "JOINT S" + std::to_string(i) + "\n{\nOFFSET 0 1 0\n}\n";
  for (int i = 1; i < 256; ++i) ok += "JOINT J" + std::to_string(i) + "\n{\nOFFSET 0 1 0\n";
  for (int i = 1; i < 256; ++i) ok += "}\n";
  ok += "}\nMOTION\nFrames: 1\nFrame Time: 0.0333333\n0 0 0\n";
  CHECK(parse_bvh(ok, "ok.bvh").skeleton.num_joints() == 4096);
}
