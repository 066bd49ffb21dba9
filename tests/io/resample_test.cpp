// Tests of frame-rate conversion: decimation of Xia's 120 fps, interpolation
// for other ratios (linear positions, slerp rotations).
#include <catch2/catch.hpp>

#include "io/motion_data.hpp"
#include "nmd/core/error.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/kinematics.hpp"
#include "nmd/io/resample.hpp"

using namespace nmd::io;

namespace {

// One root joint at 50 fps moving at constant speed and turning about Y at
// 100 degrees per second (well past 180, so the Euler channels wrap).
Motion turning_root(int frames) {
  Motion m;
  Joint j;
  j.name = "Root";
  j.channels = {Channel::Xposition, Channel::Yposition, Channel::Zposition,
                Channel::Zrotation, Channel::Yrotation, Channel::Xrotation};
  m.skeleton.add_joint(j);
  m.frame_time = 0.02;
  m.values.resize(frames, 6);
  for (int f = 0; f < frames; ++f) {
    const double t = f * m.frame_time;
    m.values.row(f) << 3.0 * t, 1.0, -2.0 * t, 0.0, 100.0 * t, 0.0;
  }
  return m;
}

}  // namespace

TEST_CASE("Xia's 120 fps decimates to every 4th frame", "[io][resample]") {
  for (const std::string& path : nmd::test::xia_files()) {
    INFO(path);
    const Motion m = read_bvh(path);
    const Motion r = resample(m, 30.0);
    CHECK(r.num_frames() == (m.num_frames() + 3) / 4);
    CHECK(r.frame_time == 1.0 / 30.0);
    CHECK(r.skeleton == m.skeleton);
    for (Eigen::Index i = 0; i < r.num_frames(); ++i)
      CHECK((r.values.row(i).array() == m.values.row(4 * i).array()).all());
  }
}

TEST_CASE("a motion already at the target rate is unchanged", "[io][resample]") {
  const Motion m = read_bvh(nmd::test::bandai_file(2, "walk_normal_001"));  // Frame Time 0.0333333
  const Motion r = resample(m, 30.0);
  CHECK(r.frame_time == m.frame_time);
  CHECK((r.values.array() == m.values.array()).all());
}

TEST_CASE("a non-integer ratio interpolates positions linearly and rotations by slerp",
          "[io][resample]") {
  const Motion m = turning_root(101);  // 2 s at 50 fps
  const Motion r = resample(m, 30.0);
  REQUIRE(r.num_frames() == 61);
  CHECK(r.frame_time == 1.0 / 30.0);
  for (Eigen::Index i = 0; i < r.num_frames(); ++i) {
    const double t = static_cast<double>(i) / 30.0;
    CHECK(r.values(i, 0) == Approx(3.0 * t).margin(1e-9));
    CHECK(r.values(i, 2) == Approx(-2.0 * t).margin(1e-9));
    const Eigen::Quaterniond q = local_rotation(r.skeleton.joint(0), r.frame(i));
    CHECK(q.angularDistance(axis_rotation(1, 100.0 * t)) < 1e-9);
    CHECK(r.values(i, 4) ==
          Approx(100.0 * t).margin(1e-9));  // continuous, not wrapped to (-180, 180]
  }
  // Up-sampling works the same way.
  const Motion up = resample(m, 120.0);
  CHECK(up.num_frames() == 241);
  CHECK(up.values(3, 0) == Approx(3.0 * 3.0 / 120.0).margin(1e-9));
}

TEST_CASE("interpolated Bandai-Namco frames lie on the slerp between source frames",
          "[io][resample]") {
  const Motion m = read_bvh(nmd::test::bandai_file(2, "run_elderly_010"));
  const Motion r = resample(m, 24.0);
  const double duration = (m.num_frames() - 1) * m.frame_time;
  CHECK(r.num_frames() == static_cast<Eigen::Index>(std::floor(duration * 24.0 + 1e-9)) + 1);
  for (Eigen::Index i = 1; i < r.num_frames(); i += 7) {
    const double s = i / 24.0 / m.frame_time;
    const Eigen::Index f0 = static_cast<Eigen::Index>(std::floor(s));
    const double u = s - f0;
    for (int j = 0; j < m.skeleton.num_joints(); ++j) {
      const Joint& joint = m.skeleton.joint(j);
      const Eigen::Quaterniond expect =
          slerp(local_rotation(joint, m.frame(f0)), local_rotation(joint, m.frame(f0 + 1)), u);
      CHECK(local_rotation(joint, r.frame(i)).angularDistance(expect) < 1e-9);
      const Eigen::Vector3d t = (1 - u) * local_translation(joint, m.frame(f0)) +
                                u * local_translation(joint, m.frame(f0 + 1));
      CHECK((local_translation(joint, r.frame(i)) - t).norm() < 1e-9);
    }
  }
}

TEST_CASE("resampling rejects a bad frame rate", "[io][resample]") {
  const Motion m = turning_root(3);
  CHECK_THROWS_AS(resample(m, 0.0), nmd::ValueError);
  CHECK_THROWS_AS(resample(m, -30.0), nmd::ValueError);
  CHECK_THROWS_AS(resample(m, NAN), nmd::ValueError);
  CHECK_THROWS_AS(resample(m, 1e300), nmd::ValueError);  // was an undefined double -> int
  CHECK_THROWS_AS(resample(m, kMaxFps * 1.01), nmd::ValueError);
  // A long clip resampled up past the output bound is refused with the counts.
  Motion slow = turning_root(3);
  slow.frame_time = 1.0;  // 2 s at 1 fps -> 20,001 frames at 10,000 fps: allowed
  CHECK(resample(slow, kMaxFps).num_frames() == 20001);
  Motion long_slow = turning_root(500);
  long_slow.frame_time = 1.0;  // 499 s -> 4,990,001 frames at 10,000 fps
  CHECK_THROWS_WITH(resample(long_slow, kMaxFps),
                    Catch::Matchers::Contains("would give 4990001 frames"));
  CHECK(resample(turning_root(1), 30.0).num_frames() == 1);
  CHECK(resample(turning_root(0), 30.0).num_frames() == 0);
}

TEST_CASE("resampling rejects a source rate above the bound and decimates past the clip's end",
          "[io][resample]") {
  // Frame Time 1e-95 (fuzz_transfer): the decimation step was a double of
  // about 4e96 converted to an integer, undefined behaviour.
  Motion fast = turning_root(5);
  fast.frame_time = 1e-95;
  CHECK_THROWS_WITH(resample(fast, 30.0), Catch::Contains("source frame rate"));
  fast.frame_time = 1.0 / (kMaxFps * 1.5);
  CHECK_THROWS_AS(resample(fast, 30.0), nmd::ValueError);
  // A target rate so low that the integer step passes the last frame keeps
  // the first frame alone.
  Motion slow = turning_root(5);
  slow.frame_time = 1.0 / 30.0;
  const Motion one = resample(slow, 30.0 / 1e12);
  REQUIRE(one.num_frames() == 1);
  CHECK(one.values.row(0) == slow.values.row(0));
}
