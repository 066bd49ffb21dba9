// nmd_foot_lock and nmd_foot_lock_root (the C ABI, nmd_c.h) on the shipped model and a real set-2
// walk pair: through the C calls alone (transfer, then the lock on the rig the
// checkpoint carries) the planted feet stop skating, and the result is what
// nmd transfer (nmd::Stylizer, the rig from the clip's own BVH skeleton) gives
// for the same clip; and its errors.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>

#include "checkpoint_bytes.hpp"
#include "io/motion_data.hpp"
#include "nmd/core/foot_contacts.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/features.hpp"
#include "nmd/io/kinematics.hpp"
#include "nmd/transfer/rig.hpp"
#include "nmd/transfer/stylizer.hpp"
#include "nmd_c.h"

namespace {

using namespace nmd;

std::string shipped_model() {
  return test::repo_dir() + "/docs/models/nmd-bandai2.safetensors";
}

struct CModel {
  nmd_model* m = nullptr;
  ~CModel() { nmd_model_destroy(m); }
};

// Mean horizontal speed (cm/s, central differences) of every leg's ankle and
// toe over the frames the content clip plants it, the rig FK of `q` (D x F).
double planted_speed(const RigD& rig, const MatrixD& root, const MatrixD& content, const MatrixD& q,
                     double dt) {
  const Index F = q.cols(), J = rig.joints();
  std::vector<Eigen::Quaterniond> G(static_cast<std::size_t>(J));
  std::vector<Eigen::Vector3d> P(static_cast<std::size_t>(J));
  auto track = [&](const MatrixD& x, int j) {
    MatrixD out(3, F);
    for (Index f = 0; f < F; ++f) {
      infer::detail::forward_kinematics(rig, root.col(f).data(), x.col(f).data(), G.data(),
                                        P.data());
      out.col(f) = P[static_cast<std::size_t>(j)];
    }
    return out;
  };
  double sum = 0;
  int n = 0;
  for (const auto& leg : rig.legs)
    for (int j : {leg.foot, leg.toe}) {
      const MatrixD c = track(content, j), p = track(q, j);
      std::vector<unsigned char> contact(static_cast<std::size_t>(F));
      contacts::label(c.data(), F, rig.up, dt, contacts::Thresholds{}, contact.data());
      for (Index f = 1; f + 1 < F; ++f) {
        if (!contact[static_cast<std::size_t>(f)]) continue;
        Eigen::Vector3d d = p.col(f + 1) - p.col(f - 1);
        d[rig.up] = 0;
        sum += d.norm() / (2 * dt);
        ++n;
      }
    }
  return n > 0 ? sum / n : 0;
}

// The largest difference of two D x F quaternion clips, each quaternion up to sign.
double max_quat_diff(const MatrixD& a, const MatrixD& b) {
  double worst = 0;
  for (Index f = 0; f < a.cols(); ++f)
    for (Index j = 0; j < a.rows(); j += 4) {
      const Eigen::Vector4d x = a.col(f).segment<4>(j), y = b.col(f).segment<4>(j);
      worst =
          std::max(worst, std::min((x - y).cwiseAbs().maxCoeff(), (x + y).cwiseAbs().maxCoeff()));
    }
  return worst;
}

// The root mean square of the legs' local rotation change (degrees) from a to
// b over every frame and hip, knee and ankle: how much a lock turned the legs.
double leg_turn_rms(const RigD& rig, const MatrixD& a, const MatrixD& b) {
  double sum = 0;
  int n = 0;
  for (Index f = 0; f < a.cols(); ++f)
    for (const auto& leg : rig.legs)
      for (int j : {leg.upper, leg.lower, leg.foot}) {
        const Eigen::Quaterniond qa(a(4 * j, f), a(4 * j + 1, f), a(4 * j + 2, f), a(4 * j + 3, f));
        const Eigen::Quaterniond qb(b(4 * j, f), b(4 * j + 1, f), b(4 * j + 2, f), b(4 * j + 3, f));
        const double angle = qa.normalized().angularDistance(qb.normalized());
        sum += angle * angle;
        ++n;
      }
  return std::sqrt(sum / std::max(n, 1)) * 180 / 3.14159265358979323846;
}

}  // namespace

TEST_CASE("nmd_foot_lock plants the feet and agrees with nmd transfer",
          "[infer][capi][foot_lock]") {
  const std::unique_ptr<ClipModel> model = load_clip_model(shipped_model());
  const io::FeatureLayout& layout = model->data.layout;
  const io::Motion content = at_model_rate(io::read_bvh(test::bandai_file(2, "walk_normal_001")));
  const io::Motion style = at_model_rate(io::read_bvh(test::bandai_file(2, "walk_elderly_001")));
  const Index F = content.num_frames(), D = layout.dim();
  // 30 fps (set 2 says 0.0333333 s; the C call assumes 1 / 30, a 1e-6 difference of speeds).
  REQUIRE(std::abs(content.frame_time - 1.0 / 30.0) < 1e-6);

  // nmd transfer's path, unlocked and locked.
  Stylizer stylizer(*model);
  TransferOptions off;
  off.foot_lock = false;
  const MatrixD unlocked = io::motion_to_features(stylizer.transfer(content, style, off), layout);
  // nmd_foot_lock keeps the root: nmd transfer --foot-lock-root content.
  TransferOptions content_root;
  content_root.foot_lock_root = false;
  const MatrixD locked =
      io::motion_to_features(stylizer.transfer(content, style, content_root), layout);

  // The C calls alone.
  CModel c;
  REQUIRE(nmd_model_create_from_file(shipped_model().c_str(), &c.m) == NMD_OK);
  REQUIRE(nmd_model_has_rig(c.m) == 1);
  nmd_session* session = nullptr;
  REQUIRE(nmd_session_create(c.m, 0, &session) == NMD_OK);
  const MatrixT<float> x = io::motion_to_features(content, layout).cast<float>();
  const MatrixT<float> s = io::motion_to_features(style, layout).cast<float>();
  std::vector<float> code(static_cast<std::size_t>(model->weights.config().style_dim));
  REQUIRE(nmd_encode_style(session, s.data(), s.cols(), code.data()) == NMD_OK);
  MatrixT<float> y(D, F);
  REQUIRE(nmd_transfer(session, x.data(), F, code.data(), y.data()) == NMD_OK);
  nmd_session_destroy(session);
  // The root's world positions, as an engine has them.
  const io::Pose pose = io::forward_kinematics(content);
  MatrixT<float> root(3, F);
  for (Index f = 0; f < F; ++f) root.col(f) = pose.position(f, layout.rotating[0]).cast<float>();
  MatrixT<float> out = y;
  const int rc = nmd_foot_lock(c.m, x.data(), root.data(), F, out.data());
  INFO(nmd_last_error());
  REQUIRE(rc == NMD_OK);

  const double to_unlocked = max_quat_diff(y.cast<double>(), unlocked);
  const double to_locked = max_quat_diff(out.cast<double>(), locked);
  const RigD rig = make_rig(layout, content.skeleton, content.frame(0));
  const MatrixD root_local = root_translations(layout, content);
  const MatrixD xd = x.cast<double>();
  const double before = planted_speed(rig, root_local, xd, y.cast<double>(), content.frame_time);
  const double after = planted_speed(rig, root_local, xd, out.cast<double>(), content.frame_time);
  std::printf(
      "nmd_foot_lock, walk_normal_001 as walk_elderly_001: planted speed %.2f -> %.2f cm/s; "
      "largest quaternion difference to nmd transfer %.2e (unlocked %.2e)\n",
      before, after, to_locked, to_unlocked);
  CHECK(to_unlocked < 1e-4);
  CHECK(to_locked < 1e-4);
  CHECK(after < 0.25 * before);

  // nmd_foot_lock_root against nmd transfer's default (--foot-lock-root
  // lowered): the same rotations, and the lowered root is the root of nmd
  // transfer's output.
  const io::Motion lowered_motion = stylizer.transfer(content, style, TransferOptions{});
  const MatrixD lowered = io::motion_to_features(lowered_motion, layout);
  const io::Pose lowered_pose = io::forward_kinematics(lowered_motion);
  MatrixT<float> out_root = y, root_out(3, F);
  const int rc_root =
      nmd_foot_lock_root(c.m, x.data(), root.data(), F, out_root.data(), root_out.data());
  INFO(nmd_last_error());
  REQUIRE(rc_root == NMD_OK);
  double root_diff = 0, drop = 0;
  for (Index f = 0; f < F; ++f) {
    const Eigen::Vector3d want = lowered_pose.position(f, layout.rotating[0]);
    root_diff = std::max(root_diff, (root_out.col(f).cast<double>() - want).cwiseAbs().maxCoeff());
    drop = std::max(drop, static_cast<double>(root(rig.up, f) - root_out(rig.up, f)));
  }
  const double to_lowered = max_quat_diff(out_root.cast<double>(), lowered);
  std::printf(
      "nmd_foot_lock_root: root lowered up to %.2f cm; to nmd transfer (root lowered): "
      "quaternions %.2e, root %.2e cm\n",
      drop, to_lowered, root_diff);
  CHECK(to_lowered < 1e-4);
  CHECK(root_diff < 1e-3);
  CHECK(drop > 0.5);
}

TEST_CASE("nmd_foot_lock's errors", "[infer][capi][foot_lock]") {
  std::ifstream in(shipped_model(), std::ios::binary);
  REQUIRE(in.good());
  const std::vector<unsigned char> bytes{std::istreambuf_iterator<char>(in),
                                         std::istreambuf_iterator<char>()};
  CModel c;
  REQUIRE(nmd_model_create_from_memory(bytes.data(), bytes.size(), &c.m) == NMD_OK);
  nmd_model_info info{};
  REQUIRE(nmd_model_get_info(c.m, &info) == NMD_OK);
  const std::vector<float> clip(static_cast<std::size_t>(info.features) * 4, 0.5f);
  const std::vector<float> root(12, 0.0f);
  std::vector<float> out = clip;
  CHECK(nmd_foot_lock(nullptr, clip.data(), root.data(), 4, out.data()) ==
        NMD_ERROR_INVALID_ARGUMENT);
  CHECK(std::string(nmd_last_error()) == "nmd_foot_lock: null argument");
  CHECK(nmd_foot_lock(c.m, nullptr, root.data(), 4, out.data()) == NMD_ERROR_INVALID_ARGUMENT);
  CHECK(nmd_foot_lock(c.m, clip.data(), nullptr, 4, out.data()) == NMD_ERROR_INVALID_ARGUMENT);
  CHECK(nmd_foot_lock(c.m, clip.data(), root.data(), 4, nullptr) == NMD_ERROR_INVALID_ARGUMENT);
  CHECK(nmd_foot_lock(c.m, clip.data(), root.data(), 0, out.data()) == NMD_ERROR_INVALID_ARGUMENT);
  CHECK(std::string(nmd_last_error()) == "nmd_foot_lock: frames must be in [1, 2^22]");
  std::vector<float> bad = clip;
  bad[3] = NAN;
  CHECK(nmd_foot_lock(c.m, bad.data(), root.data(), 4, out.data()) == NMD_ERROR_NUMERIC);
  CHECK(nmd_foot_lock(c.m, clip.data(), root.data(), 4, out.data()) == NMD_OK);
  CHECK(nmd_foot_lock_root(c.m, clip.data(), root.data(), 4, out.data(), nullptr) ==
        NMD_ERROR_INVALID_ARGUMENT);
  CHECK(std::string(nmd_last_error()) == "nmd_foot_lock_root: null argument");
  std::vector<float> root_out = root;  // root_out may be root_positions
  CHECK(nmd_foot_lock_root(c.m, clip.data(), root_out.data(), 4, out.data(), root_out.data()) ==
        NMD_OK);

  // A checkpoint written before the rig (its rig entries hidden): it loads
  // and transfers as before, and the lock says what to do.
  const std::vector<unsigned char> old = test::with_header_renamed(bytes, "\"rig.", "\"xrg.");
  REQUIRE(!old.empty());
  CModel o;
  REQUIRE(nmd_model_create_from_memory(old.data(), old.size(), &o.m) == NMD_OK);
  CHECK(nmd_model_has_rig(o.m) == 0);
  CHECK(nmd_foot_lock(o.m, clip.data(), root.data(), 4, out.data()) == NMD_ERROR_NOT_READY);
  CHECK(std::string(nmd_last_error()) ==
        "nmd_foot_lock: this checkpoint has no rig; re-save it with nmd export");

  // A rig that is present but wrong is a format error at load.
  const std::vector<unsigned char> bad_up = test::with_metadata(bytes, "rig.up", "7");
  nmd_model* m = nullptr;
  CHECK(nmd_model_create_from_memory(bad_up.data(), bad_up.size(), &m) == NMD_ERROR_FORMAT);
  CHECK(std::string(nmd_last_error()).find("rig.up") != std::string::npos);
}

TEST_CASE("nmd_stream_push_locked plants a stream's feet, as nmd_foot_lock does a clip's",
          "[infer][capi][foot_lock][stream]") {
  const std::unique_ptr<ClipModel> model = load_clip_model(shipped_model());
  const io::FeatureLayout& layout = model->data.layout;
  const io::Motion content = at_model_rate(io::read_bvh(test::bandai_file(2, "walk_normal_001")));
  const io::Motion style = at_model_rate(io::read_bvh(test::bandai_file(2, "walk_elderly_001")));
  const Index F = content.num_frames(), D = layout.dim();
  CModel c;
  REQUIRE(nmd_model_create_from_file(shipped_model().c_str(), &c.m) == NMD_OK);
  nmd_session* session = nullptr;
  REQUIRE(nmd_session_create(c.m, 0, &session) == NMD_OK);
  const MatrixT<float> x = io::motion_to_features(content, layout).cast<float>();
  const MatrixT<float> s = io::motion_to_features(style, layout).cast<float>();
  std::vector<float> code(static_cast<std::size_t>(model->weights.config().style_dim));
  REQUIRE(nmd_encode_style(session, s.data(), s.cols(), code.data()) == NMD_OK);
  nmd_session_destroy(session);
  const io::Pose pose = io::forward_kinematics(content);
  MatrixT<float> root(3, F);
  for (Index f = 0; f < F; ++f) root.col(f) = pose.position(f, layout.rotating[0]).cast<float>();

  // The same stream pushed plainly, locked, and locked on the lowered root.
  nmd_stream *plain = nullptr, *locked = nullptr, *grounded = nullptr;
  REQUIRE(nmd_stream_create(c.m, 0, -1, &plain) == NMD_OK);
  REQUIRE(nmd_stream_create(c.m, 0, -1, &locked) == NMD_OK);
  REQUIRE(nmd_stream_create(c.m, 0, -1, &grounded) == NMD_OK);
  REQUIRE(nmd_stream_set_style(plain, code.data()) == NMD_OK);
  REQUIRE(nmd_stream_set_style(locked, code.data()) == NMD_OK);
  REQUIRE(nmd_stream_set_style(grounded, code.data()) == NMD_OK);
  const Index delay = nmd_stream_delay(locked);
  MatrixT<float> a(D, F - delay), b(D, F - delay), g(D, F - delay), g_root(3, F - delay);
  Index first = -1;  // the first stylised output frame
  for (Index t = 0; t < F; ++t) {
    int32_t sa = 0, sb = 0, sg = 0;
    std::vector<float> fa(static_cast<std::size_t>(D)), fb(fa.size()), fg(fa.size());
    float root_out[3] = {-1, -1, -1};
    REQUIRE(nmd_stream_push(plain, x.col(t).data(), fa.data(), &sa) == NMD_OK);
    const int rc =
        nmd_stream_push_locked(locked, x.col(t).data(), root.col(t).data(), fb.data(), &sb);
    INFO(nmd_last_error());
    REQUIRE(rc == NMD_OK);
    REQUIRE(nmd_stream_push_locked_root(grounded, x.col(t).data(), root.col(t).data(), fg.data(),
                                        root_out, &sg) == NMD_OK);
    REQUIRE(sa == sb);
    REQUIRE(sa == sg);
    if (t < delay) {
      CHECK(root_out[0] == -1);  // no output frame yet: left as it was
      continue;
    }
    if (sa && first < 0) first = t - delay;
    a.col(t - delay) = Eigen::Map<const Eigen::VectorXf>(fa.data(), D);
    b.col(t - delay) = Eigen::Map<const Eigen::VectorXf>(fb.data(), D);
    g.col(t - delay) = Eigen::Map<const Eigen::VectorXf>(fg.data(), D);
    for (int k = 0; k < 3; ++k) g_root(k, t - delay) = root_out[k];
  }
  REQUIRE(first >= 0);
  const Index n = F - delay - first;
  const RigD rig = make_rig(layout, content.skeleton, content.frame(0));
  const MatrixD root_local = root_translations(layout, content).middleCols(first, n);
  const MatrixD xd = x.cast<double>().middleCols(first, n);
  const double before =
      planted_speed(rig, root_local, xd, a.cast<double>().middleCols(first, n), content.frame_time);
  const double after =
      planted_speed(rig, root_local, xd, b.cast<double>().middleCols(first, n), content.frame_time);
  std::printf(
      "nmd_stream_push_locked, walk_normal_001 as walk_elderly_001 (delay %lld, %lld "
      "stylised frames): planted speed %.2f -> %.2f cm/s\n",
      static_cast<long long>(delay), static_cast<long long>(n), before, after);
  CHECK(after < 0.25 * before);

  // On the lowered root: only the root's height moves (world Y is up), the
  // feet are as planted, and the decoded legs are turned less to plant them.
  const MatrixT<float> content_root = root.leftCols(F - delay);
  CHECK((g_root.row(0) - content_root.row(0)).cwiseAbs().maxCoeff() < 1e-3f);
  CHECK((g_root.row(2) - content_root.row(2)).cwiseAbs().maxCoeff() < 1e-3f);
  const Eigen::RowVectorXf drop = (content_root.row(1) - g_root.row(1)).segment(first, n);
  const double grounded_speed =
      planted_speed(rig, root_local, xd, g.cast<double>().middleCols(first, n), content.frame_time);
  const double turn_content = leg_turn_rms(rig, a.cast<double>().middleCols(first, n),
                                           b.cast<double>().middleCols(first, n));
  const double turn_ground = leg_turn_rms(rig, a.cast<double>().middleCols(first, n),
                                          g.cast<double>().middleCols(first, n));
  std::printf(
      "nmd_stream_push_locked_root, the same stream: root lowered %.2f to %.2f cm, planted speed "
      "%.2f cm/s, legs turned %.1f deg rms (on the content's root: %.1f)\n",
      drop.minCoeff(), drop.maxCoeff(), grounded_speed, turn_ground, turn_content);
  CHECK(drop.maxCoeff() < 10);
  CHECK(drop.minCoeff() > -10);
  CHECK(grounded_speed < 0.25 * before);
  CHECK(turn_ground < turn_content);
  std::vector<float> unused(static_cast<std::size_t>(D));
  CHECK(nmd_stream_push_locked_root(grounded, x.col(0).data(), root.col(0).data(), unused.data(),
                                    nullptr, nullptr) == NMD_ERROR_INVALID_ARGUMENT);
  nmd_stream_destroy(grounded);

  // Plain pushes and locked ones do not mix until a reset.
  int32_t st = 0;
  std::vector<float> f(static_cast<std::size_t>(D));
  REQUIRE(nmd_stream_push(locked, x.col(0).data(), f.data(), &st) == NMD_OK);
  CHECK(nmd_stream_push_locked(locked, x.col(1).data(), root.col(1).data(), f.data(), &st) ==
        NMD_ERROR_NOT_READY);
  CHECK(std::string(nmd_last_error()).find("nmd_stream_reset first") != std::string::npos);
  REQUIRE(nmd_stream_reset(locked) == NMD_OK);
  CHECK(nmd_stream_push_locked(locked, x.col(0).data(), root.col(0).data(), f.data(), &st) ==
        NMD_OK);
  CHECK(nmd_stream_push_locked(locked, x.col(1).data(), nullptr, f.data(), &st) ==
        NMD_ERROR_INVALID_ARGUMENT);
  nmd_stream_destroy(plain);
  nmd_stream_destroy(locked);
}
