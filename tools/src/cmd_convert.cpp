// `nmd convert IN.bvh OUT.bvh [--fps F] [--mirror]`: reads a BVH file,
// optionally resamples and mirrors it, and writes it back. Without options it
// is an exact round trip of every channel value, so anyone can check the
// reader and writer from outside.
#include <cmath>
#include <cstdio>
#include <string>

#include <cxxopts.hpp>
#include "cli.hpp"
#include "commands.hpp"
#include "nmd/core/error.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/joint_map.hpp"
#include "nmd/io/mirror.hpp"
#include "nmd/io/resample.hpp"
#include "nmd/io/retarget.hpp"

namespace nmd::tools {

namespace {

struct ConvertConfig {
  std::string input, output;
  double fps = 0.0;  // 0: keep the input's rate
  bool mirror = false;
  int lateral_axis = -1;  // world axis of the mirror reflection, -1: detect
  // --rig: the result on this file's rig (io/retarget.hpp), with joint maps
  // from --joints (the input's) and --rig-joints (the target's) when names are not found.
  std::string rig, joints, rig_joints;
};

bool parse_args(int argc, char** argv, ConvertConfig& c) {
  cxxopts::Options o("nmd convert",
                     "Read a BVH file, optionally resample and mirror it, write it back.\n"
                     "  nmd convert IN.bvh OUT.bvh [--fps F] [--mirror [--lateral-axis x|y|z]]\n"
                     "  nmd convert IN.bvh OUT.bvh --rig TARGET.bvh   (onto another rig)");
  o.add_options()("h,help", "print this help")("fps", "resample to this frame rate (e.g. 30)",
                                               cxxopts::value<double>())(
      "mirror", "swap left and right (joints paired by name, reflected across the sagittal plane)")(
      "lateral-axis", "world axis the mirror reflects: x, y, z or auto (from the paired joints)",
      cxxopts::value<std::string>()->default_value("auto"))(
      "rig",
      "write the result on this BVH file's rig (hierarchy, names, offsets, channel order, frame "
      "time; the same topology as IN)",
      cxxopts::value<std::string>()->default_value(""))(
      "joints", "joint map file (columns role,joint) of IN",
      cxxopts::value<std::string>()->default_value(""))(
      "rig-joints", "joint map file (columns role,joint) of the --rig file",
      cxxopts::value<std::string>()->default_value(""))("files", "input and output",
                                                        cxxopts::value<std::vector<std::string>>());
  o.parse_positional({"files"});
  o.positional_help("IN.bvh OUT.bvh");
  cxxopts::ParseResult a;
  if (!parse_or_help(o, argc, argv, a)) return false;
  const std::vector<std::string> files =
      a.count("files") ? a["files"].as<std::vector<std::string>>() : std::vector<std::string>{};
  if (files.size() != 2) throw UsageError("expected IN.bvh and OUT.bvh (see --help)");
  c.input = files[0];
  c.output = files[1];
  if (a.count("fps")) {
    c.fps = a["fps"].as<double>();
    if (!(c.fps > 0.0) || !(c.fps <= io::kMaxFps))
      throw UsageError(cat("--fps ", c.fps, ": expected a rate in (0, ", io::kMaxFps, "]"));
  }
  c.mirror = a.count("mirror") > 0;
  c.rig = a["rig"].as<std::string>();
  c.joints = a["joints"].as<std::string>();
  c.rig_joints = a["rig-joints"].as<std::string>();
  if ((!c.joints.empty() || !c.rig_joints.empty()) && c.rig.empty())
    throw UsageError("--joints and --rig-joints need --rig");
  if (!c.rig.empty() && c.fps > 0.0)
    throw UsageError("--rig writes the target file's frame time; leave out --fps");
  const std::string axis = a["lateral-axis"].as<std::string>();
  if (axis == "x" || axis == "X")
    c.lateral_axis = 0;
  else if (axis == "y" || axis == "Y")
    c.lateral_axis = 1;
  else if (axis == "z" || axis == "Z")
    c.lateral_axis = 2;
  else if (axis != "auto")
    throw UsageError("--lateral-axis '" + axis + "': expected x, y, z or auto");
  if (a.count("lateral-axis") && !c.mirror) throw UsageError("--lateral-axis needs --mirror");
  return true;
}

}  // namespace

int cmd_convert(int argc, char** argv) {
  ConvertConfig c;
  if (!parse_args(argc, argv, c)) return 0;
  io::Motion m = io::read_bvh(c.input);
  const Index frames_in = m.num_frames();
  const double fps_in = m.fps();
  if (c.fps > 0.0) m = io::resample(m, c.fps);
  int axis = -1;
  if (c.mirror) {
    const io::MirrorMap map = io::make_mirror_map(m.skeleton, {&m}, c.lateral_axis);
    axis = map.lateral_axis;
    m = io::mirror(m, map);
  }
  if (!c.rig.empty()) {
    const io::Motion rig = io::read_bvh(c.rig);
    m = io::retarget(
        m, rig, c.joints.empty() ? io::JointMapRows{} : io::read_joint_map_file(c.joints),
        c.rig_joints.empty() ? io::JointMapRows{} : io::read_joint_map_file(c.rig_joints));
  }
  io::write_bvh(c.output, m);
  std::printf("%s: %lld frames at %.6g fps -> %s: %lld frames at %.6g fps%s%s\n", c.input.c_str(),
              static_cast<long long>(frames_in), fps_in, c.output.c_str(),
              static_cast<long long>(m.num_frames()), m.fps(),
              c.mirror ? ", mirrored across the plane normal to " : "",
              c.mirror ? (axis == 0   ? "x"
                          : axis == 1 ? "y"
                                      : "z")
                       : "");
  return 0;
}

}  // namespace nmd::tools
