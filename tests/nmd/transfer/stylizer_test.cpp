// nmd::transfer: whole BVH clips through nmd::infer, on a tiny model saved and
// loaded as a checkpoint (the path `nmd transfer` takes).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "common/fixture.hpp"
#include "io/motion_data.hpp"
#include "io/xia_model_data.hpp"
#include "nmd/core/foot_contacts.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/features.hpp"
#include "nmd/io/kinematics.hpp"
#include "nmd/io/resample.hpp"
#include "nmd/train/checkpoint.hpp"
#include "nmd/transfer/stylizer.hpp"

namespace {

namespace fs = std::filesystem;
using namespace nmd;

std::string temp_path(const std::string& name) {
  return test::scratch_path("nmd_stylizer_test", name);
}

// Two Xia clips (120 fps) and a tiny random model of their skeleton, saved as
// a checkpoint and loaded back for clips.
struct Xia {
  io::Motion walk, kick;
  std::unique_ptr<ClipModel> model;
};

const Xia& xia() {
  static const Xia x = [] {
    const test::XiaPair pair = test::xia_pair();
    Xia out{pair.walk, pair.kick, nullptr};
    NmdConfig c;
    c.features = pair.data.layout.dim();
    c.frames = 8;
    c.hidden = 6;
    c.content_dim = 5;
    c.style_dim = 4;
    c.content_segments = 2;
    Nmd model(c, 2);
    const std::string path = temp_path("tiny.safetensors");
    save_checkpoint(path, model, pair.data);
    out.model = load_clip_model(path);
    return out;
  }();
  return x;
}

io::Motion first_frames(const io::Motion& m, Index frames) {
  io::Motion out = m;
  out.values = m.values.topRows(frames);
  return out;
}

}  // namespace

TEST_CASE("transfer keeps the content clip's length, rate, skeleton and root path", "[transfer]") {
  const Xia& x = xia();
  Stylizer s(*x.model);
  const io::Motion out = s.transfer(x.walk, x.kick, TransferOptions{});  // 120 fps: resampled
  TransferOptions content_root;
  content_root.foot_lock_root = false;
  const io::Motion kept = s.transfer(x.walk, x.kick, content_root);
  REQUIRE(out.num_frames() == x.walk.num_frames());
  REQUIRE(out.frame_time == x.walk.frame_time);
  REQUIRE(out.skeleton == x.walk.skeleton);
  const int root = x.model->data.layout.root;
  REQUIRE(root >= 0);
  for (int axis = 0; axis < 3; ++axis) {
    const int col = x.walk.skeleton.joint(root).position_column[static_cast<std::size_t>(axis)];
    // --foot-lock-root content: the content's root exactly; by default the
    // lock moves its height (Y, up) only.
    REQUIRE(kept.values.col(col) == x.walk.values.col(col));
    if (axis != 1) REQUIRE(out.values.col(col) == x.walk.values.col(col));
  }
  REQUIRE(out.values.allFinite());
  REQUIRE((out.values - x.walk.values).cwiseAbs().maxCoeff() > 1e-3);  // the model did something

  // Written and read back by the project's reader and by an independent one.
  const std::string path = temp_path("transfer.bvh");
  io::write_bvh(path, out);
  const io::Motion back = io::read_bvh(path);
  REQUIRE(back.num_frames() == out.num_frames());
  const std::string cmd =
      "/usr/bin/python3 '" + test::repo_dir() + "/tests/reference/read_bvh.py' '" + path + "'";
  REQUIRE(std::system(cmd.c_str()) == 0);
}

TEST_CASE("a clip at 30 fps and its 120 fps original give the same rotations", "[transfer]") {
  const Xia& x = xia();
  Stylizer s(*x.model);
  const Vector style = s.style_code(x.kick);
  const io::Motion walk30 = io::resample(x.walk, 30.0);
  // The model's rotations alone: the foot lock's IK corrections are sharper
  // in time than a 30 -> 120 -> 30 fps round trip keeps to 1e-3.
  TransferOptions o;
  o.foot_lock = false;
  const io::Motion at30 = s.transfer(walk30, style, o);
  const io::Motion at120 = s.transfer(x.walk, style, o);
  // Every 4th frame of the 120 fps result is a 30 fps frame of the same model output.
  const io::Motion back = io::resample(at120, 30.0);
  const Index frames = std::min(back.num_frames(), at30.num_frames());
  REQUIRE(frames > 10);
  const MatrixD a = io::motion_to_features(first_frames(at30, frames), x.model->data.layout);
  const MatrixD b = io::motion_to_features(first_frames(back, frames), x.model->data.layout);
  REQUIRE((a - b).cwiseAbs().maxCoeff() < 1e-3);
}

TEST_CASE("transfer of short clips pads and crops - strength 0 keeps the own style", "[transfer]") {
  const Xia& x = xia();
  Stylizer s(*x.model);
  const io::Motion walk30 = io::resample(x.walk, 30.0);
  const io::Motion shorter = first_frames(walk30, 5);  // shorter than T = 8
  const Vector style = s.style_code(x.kick);
  REQUIRE(std::abs(style.norm() - 1) < 1e-5);
  const io::Motion y = s.transfer(shorter, style, TransferOptions{});
  REQUIRE(y.num_frames() == 5);
  REQUIRE(y.values.allFinite());
  const Matrix codes = s.content_codes(shorter, 8);
  REQUIRE(codes.rows() == 2 * 5);
  REQUIRE(codes.cols() == 1);

  // Strength 0 is the content clip's own style: the same as a full transfer
  // with the clip's own style code.
  const Vector own = s.style_code(walk30);
  TransferOptions none;
  none.strength = 0;
  const io::Motion with_own = s.transfer(walk30, own, TransferOptions{});
  const io::Motion at_zero = s.transfer(walk30, style, none);
  REQUIRE((at_zero.values - with_own.values).cwiseAbs().maxCoeff() < 1e-3);
  const io::Motion full = s.transfer(walk30, style, TransferOptions{});
  REQUIRE((full.values - with_own.values).cwiseAbs().maxCoeff() > 1e-3);  // the code matters
}

TEST_CASE("a clip on another skeleton is refused, naming the joints", "[transfer]") {
  const Xia& x = xia();
  Stylizer s(*x.model);
  const io::Motion bandai = io::read_bvh(test::bandai_file(2, "walk_normal_001"));
  REQUIRE_THROWS_WITH(s.check_skeleton(bandai, "walk_normal_001.bvh"),
                      Catch::Contains("walk_normal_001.bvh") && Catch::Contains("joint 0"));
  REQUIRE_THROWS_WITH(s.transfer(bandai, x.kick, TransferOptions{}),
                      Catch::Contains("content clip") && Catch::Contains("skeleton"));
}

TEST_CASE("a checkpoint that is not a model is refused, naming the file", "[transfer]") {
  REQUIRE_THROWS_WITH(load_clip_model(temp_path("missing.safetensors")),
                      Catch::Contains("missing.safetensors"));
  REQUIRE_THROWS_WITH(load_clip_model(fs::temp_directory_path().string()),
                      Catch::Contains("directory"));
}

namespace {

// Content-planted frames of an output: over Foot_L, Toes_L, Foot_R, Toes_R,
// on the frames contacts::label plants that joint in the content clip, the
// output's mean horizontal speed (cm/s) and mean height above the content
// joint's floor (cm). Positions from io's forward kinematics, by name.
struct PlantedFigures {
  double speed = 0, height = 0;
  int frames = 0;
};

PlantedFigures planted_figures(const io::Motion& content, const io::Motion& out) {
  const io::Pose pc = io::forward_kinematics(content), po = io::forward_kinematics(out);
  const Index F = content.num_frames();
  PlantedFigures r;
  for (const char* name : {"Foot_L", "Toes_L", "Foot_R", "Toes_R"}) {
    const int j = content.skeleton.find(name);
    REQUIRE(j >= 0);
    MatrixD c(3, F), o(3, F);
    for (Index f = 0; f < F; ++f)
      for (int a = 0; a < 3; ++a) {  // (a column assignment trips gcc 12's -Warray-bounds)
        c(a, f) = pc.positions(a, f * pc.joints + j);
        o(a, f) = po.positions(a, f * po.joints + j);
      }
    std::vector<unsigned char> contact(static_cast<std::size_t>(F));
    contacts::label(c.data(), F, 1, content.frame_time, contacts::Thresholds{}, contact.data());
    const double floor = contacts::floor_height(c.data(), F, 1);
    for (Index f = 0; f < F; ++f) {
      if (!contact[static_cast<std::size_t>(f)]) continue;
      const Index a = std::max<Index>(0, f - 1), b = std::min(F - 1, f + 1);
      const double dx = o(0, b) - o(0, a), dz = o(2, b) - o(2, a);
      r.speed += std::sqrt(dx * dx + dz * dz) / (static_cast<double>(b - a) * content.frame_time);
      r.height += o(1, f) - floor;
      ++r.frames;
    }
  }
  r.speed /= std::max(r.frames, 1);
  r.height /= std::max(r.frames, 1);
  return r;
}

}  // namespace

TEST_CASE("the foot lock plants the shipped model's outputs on the content clip's contacts",
          "[transfer][foot_lock][slow]") {
  const std::unique_ptr<ClipModel> model =
      load_clip_model(test::repo_dir() + "/docs/models/nmd-bandai2.safetensors");
  Stylizer s(*model);
  const std::pair<const char*, const char*> pairs[] = {
      {"walk_normal_001", "raise-up-both-hands_active_001"},
      {"walk_normal_001", "walk_elderly_001"},
      {"walk-turn-left_normal_001", "walk_feminine_001"},
      {"run_normal_001", "raise-up-left-hand_exhausted_001"},
  };
  for (const auto& [content_stem, style_stem] : pairs) {
    const io::Motion content = io::read_bvh(test::bandai_file(2, content_stem));
    const io::Motion style = io::read_bvh(test::bandai_file(2, style_stem));
    TransferOptions off;
    off.foot_lock = false;
    const io::Motion free = s.transfer(content, style, off);
    const io::Motion locked = s.transfer(content, style, TransferOptions{});
    const PlantedFigures m = planted_figures(content, content);
    const PlantedFigures a = planted_figures(content, free);
    const PlantedFigures b = planted_figures(content, locked);
    std::printf(
        "%s as %s: content-planted frames %d; speed %.2f cm/s unlocked, %.2f locked (mocap %.2f); "
        "height %.2f cm unlocked, %.2f locked (mocap %.2f)\n",
        content_stem, style_stem, b.frames, a.speed, b.speed, m.speed, a.height, b.height,
        m.height);
    INFO(content_stem << " as " << style_stem);
    CHECK(a.speed > 10);
    // Not yet the < 2 cm/s of a clip locked against its own contacts
    // (tests/nmd/infer/foot_lock_test.cpp): on decoded pairs 6-14 cm/s
    // remain (pins the decoded leg cannot reach, toe-only frames); the lock
    // removes most of the skate.
    CHECK(b.speed < 0.25 * a.speed);
    // On the ground: the content's own planted height (within 1 cm).
    CHECK(std::abs(b.height - m.height) < 1.0);
    // Planar: the sliding goes as well, the decoded height stays (off the ground only).
    TransferOptions planar;
    planar.foot_lock_height = false;
    const PlantedFigures p = planted_figures(content, s.transfer(content, style, planar));
    CHECK(p.speed < 0.25 * a.speed);
    CHECK(p.height >= std::max(0.0, std::min(a.height, 0.0)) - 1e-6);
    // The default lock moves the root up or down only (--foot-lock-root
    // lowered), by at most a few centimetres; with the content's root
    // (--foot-lock-root content) the feet are as planted and the root is the
    // content's.
    REQUIRE(locked.values.rows() == free.values.rows());
    const io::Joint& hips = content.skeleton.joint(model->data.layout.root);
    const int x = hips.position_column[0], y = hips.position_column[1], z = hips.position_column[2];
    CHECK(locked.values.col(x) == content.values.col(x));
    CHECK(locked.values.col(z) == content.values.col(z));
    const double moved = (locked.values.col(y) - content.values.col(y)).cwiseAbs().maxCoeff();
    TransferOptions content_root;
    content_root.foot_lock_root = false;
    const io::Motion kept = s.transfer(content, style, content_root);
    const PlantedFigures k = planted_figures(content, kept);
    std::printf(
        "  root lowered up to %.2f cm; with the content's root: speed %.2f cm/s, height "
        "%.2f cm\n",
        moved, k.speed, k.height);
    CHECK(moved > 0);
    CHECK(moved < 10);
    CHECK(k.speed < 0.25 * a.speed);
    CHECK(std::abs(k.height - m.height) < 1.0);
    CHECK(kept.values.col(y) == content.values.col(y));
    // The stream's lock (TransferOptions::foot_lock_stream) at the shipped
    // stream's delay: frame by frame, the root lowered causally, each stance
    // anchored from the content's hip path, so not the whole-clip result.
    TransferOptions stream;
    stream.foot_lock_stream = 15;
    const io::Motion streamed = s.transfer(content, style, stream);
    const PlantedFigures q = planted_figures(content, streamed);
    std::printf("  the stream's lock (lookahead 15): speed %.2f cm/s, height %.2f cm\n", q.speed,
                q.height);
    CHECK(q.speed < 0.35 * a.speed);
    CHECK(std::abs(q.height - m.height) < 1.0);
    CHECK(streamed.values.col(x) == content.values.col(x));
    CHECK(streamed.values.col(z) == content.values.col(z));
    const double lowered = (streamed.values.col(y) - content.values.col(y)).cwiseAbs().maxCoeff();
    CHECK(lowered > 0);
    CHECK(lowered < 10);
    CHECK((streamed.values - locked.values).cwiseAbs().maxCoeff() > 1e-3);
    // It needs the lock, on the content's contacts, and a lookahead >= 0.
    TransferOptions bad = stream;
    bad.foot_lock = false;
    CHECK_THROWS_AS(s.transfer(content, style, bad), UsageError);
    bad = stream;
    bad.foot_lock_stream = -1;
    CHECK_THROWS_AS(s.transfer(content, style, bad), UsageError);
  }
}
