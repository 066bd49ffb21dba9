// nmd::infer::FootLock (infer/foot_lock.hpp): two-bone IK on constructed legs,
// the rig of a real skeleton against io's forward kinematics, the contact
// labels of a real walk at hand-checked frames, and the lock on real
// Bandai-Namco set-2 walks (unchanged when the feet are already planted;
// planted again after the legs are perturbed).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>

#include "io/motion_data.hpp"
#include "nmd/core/foot_contacts.hpp"
#include "nmd/infer/foot_lock.hpp"
#include "nmd/infer/foot_lock_stream.hpp"
#include "nmd/infer/side_lean.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/features.hpp"
#include "nmd/io/kinematics.hpp"
#include "nmd/transfer/rig.hpp"
#include "nmd/transfer/stylizer.hpp"

namespace {

using namespace nmd;
using Vec3 = Eigen::Vector3d;
using Quat = Eigen::Quaterniond;

constexpr double kPi = 3.14159265358979323846;

// A leg hanging from the origin along -Y: thigh and shin of 40 cm, the knee
// bent forward (+Z) by `bend` radians (the thigh turned forward by bend / 2,
// the shin back by bend).
struct Leg {
  Vec3 thigh{0, -40, 0}, shin{0, -40, 0};
  Quat ga, gb;
  explicit Leg(double bend)
      : ga(Eigen::AngleAxisd(-bend / 2, Vec3::UnitX())),
        gb(ga * Eigen::AngleAxisd(bend, Vec3::UnitX())) {}
  Vec3 knee() const { return ga * thigh; }
  Vec3 ankle() const { return knee() + gb * shin; }
};

void ik(Leg& leg, const Vec3& target, double eps = 1e-3) {
  infer::two_bone_ik<double>(Vec3::Zero(), leg.knee(), leg.ankle(), target, Vec3(0, 0, 1), eps,
                             leg.ga, leg.gb);
}

// The component of the knee perpendicular to the hip-ankle line, normalised.
Vec3 knee_direction(const Leg& leg) {
  const Vec3 u = leg.ankle().normalized();
  const Vec3 k = leg.knee();
  return (k - k.dot(u) * u).normalized();
}

}  // namespace

TEST_CASE("two-bone IK reaches a reachable target and keeps the knee's side",
          "[infer][foot_lock]") {
  const Vec3 targets[] = {{0, -70, 0},  {5, -60, 10}, {-8, -55, -12}, {15, -72, 5},
                          {0, -30, 20}, {-3, -79, 2}, {20, -50, 30}};
  for (double bend : {0.3, 0.8, 1.5}) {
    for (const Vec3& t : targets) {
      Leg leg(bend);
      const Vec3 side = knee_direction(leg);
      ik(leg, t);
      INFO("bend " << bend << " target " << t.transpose());
      CHECK((leg.ankle() - t).norm() < 1e-4);
      // The bones keep their lengths (rotations only).
      CHECK(std::abs(leg.knee().norm() - 40) < 1e-9);
      CHECK(std::abs((leg.ankle() - leg.knee()).norm() - 40) < 1e-9);
      // The knee bends toward its original side: forward, out of the
      // hip-target line, for targets near the original ankle.
      if (std::abs(t.x()) < 10) CHECK(knee_direction(leg).dot(side) > 0.5);
    }
  }
}

TEST_CASE("two-bone IK on an over-reach gives a straight leg pointing at the target",
          "[infer][foot_lock]") {
  for (const Vec3& t : {Vec3(0, -200, 0), Vec3(30, -100, 40), Vec3(-80, -10, 5)}) {
    Leg leg(0.6);
    ik(leg, t, 1e-3 * 80);
    const Vec3 a = leg.ankle();
    INFO("target " << t.transpose());
    CHECK(a.normalized().dot(t.normalized()) > 1 - 1e-9);  // points at the target
    CHECK(a.norm() == Approx(80 - 0.08).margin(1e-6));     // full length less epsilon
    // Knee angle within a few degrees of straight: cos >= cos(6 deg).
    CHECK(leg.knee().normalized().dot((a - leg.knee()).normalized()) > std::cos(6 * kPi / 180));
  }
}

TEST_CASE("two-bone IK bends a straight leg toward the hint", "[infer][foot_lock]") {
  Leg leg(0.0);
  infer::two_bone_ik<double>(Vec3::Zero(), leg.knee(), leg.ankle(), Vec3(0, -60, 0), Vec3(0, 0, 1),
                             1e-3, leg.ga, leg.gb);
  CHECK((leg.ankle() - Vec3(0, -60, 0)).norm() < 1e-4);
  CHECK(leg.knee().z() > 20);  // forward
}

namespace {

struct Walk {
  io::Motion motion;
  io::FeatureLayout layout;
  RigD rig;
  MatrixD features;  // D x F
  MatrixD root;      // 3 x F
};

const io::FeatureLayout& bandai_layout() {
  static const std::unique_ptr<ClipModel> model =
      load_clip_model(test::repo_dir() + "/docs/models/nmd-bandai2.safetensors");
  return model->data.layout;
}

Walk walk(const std::string& stem) {
  Walk w;
  w.motion = at_model_rate(io::read_bvh(test::bandai_file(2, stem)));
  w.layout = bandai_layout();
  w.rig = make_rig(w.layout, w.motion.skeleton, w.motion.frame(0));
  w.features = io::motion_to_features(w.motion, w.layout);
  w.root = root_translations(w.layout, w.motion);
  return w;
}

// World positions of rig joint j over the clip (3 x F) from features.
MatrixD joint_track(const Walk& w, const MatrixD& features, int j) {
  const Index J = w.rig.joints(), F = features.cols();
  std::vector<Quat> G(static_cast<std::size_t>(J));
  std::vector<Vec3> P(static_cast<std::size_t>(J));
  MatrixD out(3, F);
  for (Index f = 0; f < F; ++f) {
    infer::detail::forward_kinematics(w.rig, w.root.col(f).data(), features.col(f).data(), G.data(),
                                      P.data());
    out.col(f) = P[static_cast<std::size_t>(j)];
  }
  return out;
}

struct Planted {
  double speed = 0;   // mean horizontal speed on content-planted frames, cm/s
  double height = 0;  // mean |height above floor - content's| there, cm
  int frames = 0;
};

// Over every leg's ankle and toe: the horizontal speed (central difference)
// and the height error of `features` on the frames the content clip plants
// that joint.
Planted planted(const Walk& w, const MatrixD& content, const MatrixD& features) {
  Planted r;
  const Index F = features.cols();
  const double dt = w.motion.frame_time;
  for (const auto& leg : w.rig.legs)
    for (int j : {leg.foot, leg.toe}) {
      const MatrixD c = joint_track(w, content, j), p = joint_track(w, features, j);
      std::vector<unsigned char> contact(static_cast<std::size_t>(F));
      contacts::label(c.data(), F, 1, dt, contacts::Thresholds{}, contact.data());
      const double cf = contacts::floor_height(c.data(), F, 1);
      const double pf = contacts::floor_height(p.data(), F, 1);
      for (Index f = 0; f < F; ++f) {
        if (!contact[static_cast<std::size_t>(f)]) continue;
        const Index a = std::max<Index>(0, f - 1), b = std::min(F - 1, f + 1);
        Vec3 d = p.col(b) - p.col(a);
        d.y() = 0;
        r.speed += d.norm() / (static_cast<double>(b - a) * dt);
        r.height += std::abs((p(1, f) - pf) - (c(1, f) - cf));
        ++r.frames;
      }
    }
  if (r.frames > 0) {
    r.speed /= r.frames;
    r.height /= r.frames;
  }
  return r;
}

MatrixD lock(const Walk& w, const MatrixD& content, const MatrixD& output) {
  infer::FootLockT<double> fl;
  REQUIRE(fl.init(w.rig, output.cols()));
  MatrixD out(output.rows(), output.cols());
  const Status s = fl.apply(w.root.data(), content.data(), output.data(), output.cols(),
                            w.motion.frame_time, out.data());
  INFO(s.message);
  REQUIRE(s);
  return out;
}

}  // namespace

TEST_CASE("the rig of a real skeleton gives io's joint positions", "[infer][foot_lock]") {
  const Walk w = walk("walk_normal_001");
  const io::Pose pose = io::forward_kinematics(w.motion);
  double worst = 0;
  for (Index k = 0; k < w.rig.joints(); ++k) {
    const MatrixD track = joint_track(w, w.features, static_cast<int>(k));
    for (Index f = 0; f < w.motion.num_frames(); ++f)
      worst = std::max(worst, (track.col(f) - pose.position(f, w.layout.rotating[k])).norm());
  }
  CHECK(worst < 1e-6);
  REQUIRE(w.rig.legs.size() == 2);
}

TEST_CASE("the lock changes nothing on real walks whose feet are already planted",
          "[infer][foot_lock]") {
  for (const char* stem : {"walk_normal_001", "walk_normal_003", "walk_elderly_001"}) {
    const Walk w = walk(stem);
    const MatrixD out = lock(w, w.features, w.features);
    double worst = 0;
    for (Index k = 0; k < w.rig.joints(); ++k) {
      const MatrixD a = joint_track(w, w.features, static_cast<int>(k));
      const MatrixD b = joint_track(w, out, static_cast<int>(k));
      worst = std::max(worst, (a - b).colwise().norm().maxCoeff());
    }
    INFO(stem << ": the largest joint move " << worst << " cm");
    std::printf("foot lock, %s through its own contacts: largest joint move %.3f cm\n", stem,
                worst);
    CHECK(worst < 0.5);
  }
}

namespace {

// The walk with its hip rotations perturbed: a slow drift (a few degrees over
// a second) and per-frame noise of about a degree, as a decoder's errors.
MatrixD perturb_legs(const Walk& w) {
  MatrixD out = w.features;
  std::uint64_t state = 12345;
  auto noise = [&] {  // uniform in [-1, 1], a fixed LCG so the test is reproducible
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(state >> 11) / static_cast<double>(1ULL << 52) - 1.0;
  };
  for (Index f = 0; f < out.cols(); ++f) {
    const double t = static_cast<double>(f) * w.motion.frame_time;
    for (const auto& leg : w.rig.legs) {
      const Index j = leg.upper;
      Quat q(out(4 * j, f), out(4 * j + 1, f), out(4 * j + 2, f), out(4 * j + 3, f));
      q = q *
          Eigen::AngleAxisd(0.12 * std::sin(2 * kPi * 0.7 * t) + 0.02 * noise(), Vec3::UnitX()) *
          Eigen::AngleAxisd(0.08 * std::sin(2 * kPi * 0.4 * t + 1) + 0.02 * noise(), Vec3::UnitZ());
      out(4 * j, f) = q.w();
      out(4 * j + 1, f) = q.x();
      out(4 * j + 2, f) = q.y();
      out(4 * j + 3, f) = q.z();
    }
  }
  return out;
}

}  // namespace

TEST_CASE("the lock plants the feet of a walk whose legs are perturbed", "[infer][foot_lock]") {
  for (const char* stem : {"walk_normal_001", "walk_normal_003", "walk_elderly_001"}) {
    const Walk w = walk(stem);
    const MatrixD perturbed = perturb_legs(w);
    const MatrixD out = lock(w, w.features, perturbed);
    const Planted own = planted(w, w.features, w.features);
    const Planted before = planted(w, w.features, perturbed);
    const Planted after = planted(w, w.features, out);
    std::printf(
        "foot lock, %s perturbed: planted speed %.2f -> %.2f cm/s (mocap %.2f), height error "
        "%.2f -> %.2f cm, %d frames\n",
        stem, before.speed, after.speed, own.speed, before.height, after.height, after.frames);
    CHECK(before.speed > 10);
    CHECK(after.speed < 2);
    CHECK(after.height < 0.5);
    // No foot joint below its floor (the perturbed output's).
    for (const auto& leg : w.rig.legs)
      for (int j : {leg.foot, leg.toe}) {
        const MatrixD p = joint_track(w, perturbed, j), q = joint_track(w, out, j);
        CHECK(contacts::floor_height(q.data(), q.cols(), 1) >=
              contacts::floor_height(p.data(), p.cols(), 1) - 1e-6);
      }
  }
}

TEST_CASE("contact labels of a real walk at hand-checked frames", "[infer][foot_lock][contacts]") {
  // walk_normal_001, left foot, heights above the joint's floor and speeds
  // (cm, cm/s) read off the clip:
  //   frames 53, 56, 88: ankle 0.00-0.14 cm at 0.3-4.4 cm/s, toe 0.01-0.28 cm
  //     at 0.3-1.5 cm/s: standing on the foot;
  //   frames 37, 71, 105: ankle 13.8-14.5 cm at 220-282 cm/s, toe 9.7-10.5 cm
  //     at 261-341 cm/s: mid-swing.
  const Walk w = walk("walk_normal_001");
  const Index F = w.motion.num_frames();
  const auto& leg = w.rig.legs[0];
  REQUIRE(w.motion.skeleton.joint(w.layout.rotating[static_cast<std::size_t>(leg.foot)]).name ==
          "Foot_L");
  for (int j : {leg.foot, leg.toe}) {
    const MatrixD p = joint_track(w, w.features, j);
    std::vector<unsigned char> contact(static_cast<std::size_t>(F));
    contacts::label(p.data(), F, 1, w.motion.frame_time, contacts::Thresholds{}, contact.data());
    for (Index f : {53, 56, 88}) CHECK(contact[static_cast<std::size_t>(f)] == 1);
    for (Index f : {37, 71, 105}) CHECK(contact[static_cast<std::size_t>(f)] == 0);
  }
}

TEST_CASE("the shipped checkpoint's rig is the rig of a set-2 clip's skeleton",
          "[infer][foot_lock][checkpoint]") {
  // The rig stored at rest (io::derive_rig(layout)) against make_rig on a
  // clip's own BVH skeleton and frame 0, the rig nmd transfer locks with:
  // set 2's position channels equal the OFFSETs to 1e-5 cm.
  infer::Model m;
  const std::string path = test::repo_dir() + "/docs/models/nmd-bandai2.safetensors";
  REQUIRE(m.load_file(path.c_str()));
  REQUIRE(m.has_rig());
  const infer::Rig& r = m.rig();
  const Walk w = walk("walk_normal_001");
  REQUIRE(r.joints() == w.rig.joints());
  CHECK(r.parents == w.rig.parents);
  CHECK(r.up == w.rig.up);
  REQUIRE(r.legs.size() == w.rig.legs.size());
  for (std::size_t l = 0; l < r.legs.size(); ++l) {
    CHECK(r.legs[l].upper == w.rig.legs[l].upper);
    CHECK(r.legs[l].toe == w.rig.legs[l].toe);
  }
  double worst = 0;
  for (std::size_t k = 1; k < r.offsets.size(); ++k) {
    worst = std::max(worst, (r.offsets[k].cast<double>() - w.rig.offsets[k]).norm());
    worst = std::max(worst, r.pre[k].cast<double>().angularDistance(w.rig.pre[k]));
  }
  CHECK(worst < 1e-3);
  CHECK((r.above_translation.cast<double>() - w.rig.above_translation).norm() < 1e-4);
  // make_rig(layout) is the same derivation at rest.
  const RigD rest = make_rig(w.layout);
  for (std::size_t k = 1; k < r.offsets.size(); ++k)
    CHECK((r.offsets[k].cast<double>() - rest.offsets[k]).norm() < 1e-4);
}

namespace {

// The stream's lock (infer/foot_lock_stream.hpp) over a clip: content frame t
// pushed with the output frame t - lookahead, as behind a Stream of that
// delay. Returns the locked frames 0 .. F - 1 - lookahead (a stream has not
// emitted the rest).
MatrixD stream_lock(const Walk& w, const MatrixD& content, const MatrixD& output, Index lookahead) {
  infer::FootLockStreamT<double> fl;
  REQUIRE(fl.init(w.rig, lookahead, w.motion.frame_time));
  const Index F = output.cols();
  MatrixD out(output.rows(), F - lookahead);
  Eigen::VectorXd frame(output.rows());
  for (Index t = 0; t < F; ++t) {
    const Index e = t - lookahead;
    bool locked = false;
    const Status s = fl.push(w.root.col(t).data(), content.col(t).data(),
                             e >= 0 ? output.col(e).data() : nullptr, frame.data(), &locked);
    INFO(s.message);
    REQUIRE(s);
    REQUIRE(locked == (e >= 0));
    if (e >= 0) out.col(e) = frame;
  }
  return out;
}

// stream_lock with the root lowered (FootLockStreamT::push's out_root): the
// locked frames, and the output roots in `roots` (3 x the same frames).
MatrixD stream_lock_lowered(const Walk& w, const MatrixD& content, const MatrixD& output,
                            Index lookahead, MatrixD& roots) {
  infer::FootLockStreamT<double> fl;
  REQUIRE(fl.init(w.rig, lookahead, w.motion.frame_time));
  const Index F = output.cols();
  MatrixD out(output.rows(), F - lookahead);
  roots.resize(3, F - lookahead);
  Eigen::VectorXd frame(output.rows());
  double root[3];
  for (Index t = 0; t < F; ++t) {
    const Index e = t - lookahead;
    bool locked = false;
    const Status s = fl.push(w.root.col(t).data(), content.col(t).data(),
                             e >= 0 ? output.col(e).data() : nullptr, frame.data(), &locked, root);
    INFO(s.message);
    REQUIRE(s);
    REQUIRE(locked == (e >= 0));
    if (e < 0) continue;
    out.col(e) = frame;
    for (int a = 0; a < 3; ++a) roots(a, e) = root[a];
  }
  return out;
}

// The first `frames` frames of a walk (the stream's emitted part).
Walk head(const Walk& w, Index frames) {
  Walk h = w;
  h.features = w.features.leftCols(frames);
  h.root = w.root.leftCols(frames);
  return h;
}

}  // namespace

TEST_CASE("the stream's lock changes nothing on real walks whose feet are already planted",
          "[infer][foot_lock][stream]") {
  for (const char* stem : {"walk_normal_001", "walk_elderly_001"})
    for (Index lookahead : {Index(15), Index(3)}) {
      const Walk w = walk(stem);
      const MatrixD out = stream_lock(w, w.features, w.features, lookahead);
      const Walk h = head(w, out.cols());
      double worst = 0;
      for (Index k = 0; k < w.rig.joints(); ++k) {
        const MatrixD a = joint_track(h, h.features, static_cast<int>(k));
        const MatrixD b = joint_track(h, out, static_cast<int>(k));
        worst = std::max(worst, (a - b).colwise().norm().maxCoeff());
      }
      std::printf(
          "stream foot lock (lookahead %lld), %s through its own contacts: largest joint "
          "move %.3f cm\n",
          static_cast<long long>(lookahead), stem, worst);
      CHECK(worst < 0.5);
    }
}

TEST_CASE("the stream's lock plants the feet of a walk whose legs are perturbed",
          "[infer][foot_lock][stream]") {
  for (const char* stem : {"walk_normal_001", "walk_normal_003", "walk_elderly_001"}) {
    const Walk w = walk(stem);
    const MatrixD perturbed = perturb_legs(w);
    const MatrixD streamed = stream_lock(w, w.features, perturbed, 15);
    const Walk h = head(w, streamed.cols());
    const MatrixD whole = lock(h, h.features, perturbed.leftCols(streamed.cols()));
    const Planted before = planted(h, h.features, perturbed.leftCols(streamed.cols()));
    const Planted clip = planted(h, h.features, whole);
    const Planted after = planted(h, h.features, streamed);
    std::printf(
        "stream foot lock, %s perturbed: planted speed %.2f -> %.2f cm/s (whole-clip lock "
        "%.2f), height error %.2f -> %.2f cm (whole-clip %.2f)\n",
        stem, before.speed, after.speed, clip.speed, before.height, after.height, clip.height);
    CHECK(before.speed > 10);
    CHECK(after.speed < 4);
    CHECK(after.height < 0.5);
  }
}

namespace {

// A knee's hinge in its own frame, read off the walk: the axis of the
// local rotation from the frame its leg is longest (hip to ankle) to the
// frame it is shortest, so that turning the knee about it bends the leg
// further.
Vec3 knee_hinge(const Walk& w, const infer::RigT<double>::Leg& leg) {
  const MatrixD hip = joint_track(w, w.features, leg.upper);
  const MatrixD ankle = joint_track(w, w.features, leg.foot);
  const Eigen::RowVectorXd length = (ankle - hip).colwise().norm();
  Index longest = 0, shortest = 0;
  length.maxCoeff(&longest);
  length.minCoeff(&shortest);
  const Index j = leg.lower;
  const MatrixD& x = w.features;
  const Quat a(x(4 * j, longest), x(4 * j + 1, longest), x(4 * j + 2, longest),
               x(4 * j + 3, longest));
  const Quat b(x(4 * j, shortest), x(4 * j + 1, shortest), x(4 * j + 2, shortest),
               x(4 * j + 3, shortest));
  return Eigen::AngleAxisd(a.normalized().inverse() * b.normalized()).axis();
}

// The walk with both knees bent further by `radians` about their hinges on
// every frame: the feet rise toward the hips, as under a style that bends
// the legs (an elderly shuffle) at the content's root height.
MatrixD bend_knees(const Walk& w, double radians) {
  MatrixD out = w.features;
  for (const auto& leg : w.rig.legs) {
    const Quat turn(Eigen::AngleAxisd(radians, knee_hinge(w, leg)));
    const Index j = leg.lower;
    for (Index f = 0; f < out.cols(); ++f) {
      Quat q(out(4 * j, f), out(4 * j + 1, f), out(4 * j + 2, f), out(4 * j + 3, f));
      q = q * turn;
      out(4 * j, f) = q.w();
      out(4 * j + 1, f) = q.x();
      out(4 * j + 2, f) = q.y();
      out(4 * j + 3, f) = q.z();
    }
  }
  return out;
}

// The change of the legs' local rotations (angles, radians) from a to b,
// over every frame and leg joint: the largest, and the root mean square.
struct LegTurn {
  double largest = 0, rms = 0;
};

LegTurn leg_turn(const Walk& w, const MatrixD& a, const MatrixD& b) {
  LegTurn t;
  int n = 0;
  for (Index f = 0; f < a.cols(); ++f)
    for (const auto& leg : w.rig.legs)
      for (int j : {leg.upper, leg.lower, leg.foot}) {
        const Quat qa(a(4 * j, f), a(4 * j + 1, f), a(4 * j + 2, f), a(4 * j + 3, f));
        const Quat qb(b(4 * j, f), b(4 * j + 1, f), b(4 * j + 2, f), b(4 * j + 3, f));
        const double angle = qa.normalized().angularDistance(qb.normalized());
        t.largest = std::max(t.largest, angle);
        t.rms += angle * angle;
        ++n;
      }
  t.rms = std::sqrt(t.rms / std::max(n, 1));
  return t;
}

}  // namespace

TEST_CASE("grounding the root keeps a real walk's root, and lowers it under bent knees",
          "[infer][foot_lock][ground_root]") {
  const Walk w = walk("walk_elderly_001");
  const Index F = w.features.cols();
  infer::FootLockT<double> fl;
  REQUIRE(fl.init(w.rig, F));
  // Against itself: the planted feet are already at the content's height.
  MatrixD root(3, F);
  REQUIRE(fl.ground_root(w.root.data(), w.features.data(), w.features.data(), F,
                         w.motion.frame_time, root.data()));
  CHECK((root - w.root).cwiseAbs().maxCoeff() < 1e-9);

  // Knees bent by 0.25 rad: the feet float above the content's planted height.
  const MatrixD bent = bend_knees(w, 0.25);
  REQUIRE(fl.ground_root(w.root.data(), w.features.data(), bent.data(), F, w.motion.frame_time,
                         root.data()));
  const Eigen::RowVectorXd drop = w.root.row(1) - root.row(1);  // Y is up
  INFO("root lowered by " << drop.minCoeff() << " to " << drop.maxCoeff() << " cm");
  CHECK(drop.minCoeff() > 0.5);  // lowered on every frame
  CHECK(drop.maxCoeff() < 10);
  // Only the height moves.
  CHECK((root.row(0) - w.root.row(0)).cwiseAbs().maxCoeff() == 0);
  CHECK((root.row(2) - w.root.row(2)).cwiseAbs().maxCoeff() == 0);

  // The lock on the lowered root changes the bent legs less than on the content's root.
  MatrixD on_content(bent.rows(), F), on_ground(bent.rows(), F);
  REQUIRE(fl.apply(w.root.data(), w.features.data(), bent.data(), F, w.motion.frame_time,
                   on_content.data()));
  REQUIRE(fl.apply(w.root.data(), w.features.data(), bent.data(), F, w.motion.frame_time,
                   on_ground.data(), nullptr, root.data()));
  const double turn_content = leg_turn(w, bent, on_content).largest;
  const double turn_ground = leg_turn(w, bent, on_ground).largest;
  std::printf(
      "foot lock of a walk with bent knees: legs turned up to %.1f deg on the content's "
      "root, %.1f deg on the grounded root (lowered %.2f to %.2f cm)\n",
      turn_content * 180 / kPi, turn_ground * 180 / kPi, drop.minCoeff(), drop.maxCoeff());
  CHECK(turn_ground < 0.5 * turn_content);

  // Bad arguments are refused.
  CHECK_FALSE(
      fl.ground_root(nullptr, w.features.data(), bent.data(), F, w.motion.frame_time, root.data()));
  CHECK_FALSE(fl.ground_root(w.root.data(), w.features.data(), bent.data(), F + 1,
                             w.motion.frame_time, root.data()));
  CHECK_FALSE(fl.ground_root(w.root.data(), w.features.data(), bent.data(), F, 0.0, root.data()));
}

TEST_CASE("the stream's root lowering keeps a real walk's root, and lowers it under bent knees",
          "[infer][foot_lock][ground_root][stream]") {
  const Walk w = walk("walk_elderly_001");
  const Index lookahead = 15;
  MatrixD roots;
  // Against itself: nothing floats, nothing moves.
  const MatrixD self = stream_lock_lowered(w, w.features, w.features, lookahead, roots);
  const Index E = self.cols();
  CHECK((roots - w.root.leftCols(E)).cwiseAbs().maxCoeff() < 1e-9);
  CHECK((self - stream_lock(w, w.features, w.features, lookahead)).cwiseAbs().maxCoeff() < 1e-12);

  // Knees bent by 0.25 rad: lowered about as the whole clip's ground_root lowers it.
  const MatrixD bent = bend_knees(w, 0.25);
  const MatrixD on_ground = stream_lock_lowered(w, w.features, bent, lookahead, roots);
  const MatrixD on_content = stream_lock(w, w.features, bent, lookahead);
  const Index F = w.features.cols();
  infer::FootLockT<double> whole;
  REQUIRE(whole.init(w.rig, F));
  MatrixD whole_root(3, F);
  REQUIRE(whole.ground_root(w.root.data(), w.features.data(), bent.data(), F, w.motion.frame_time,
                            whole_root.data()));
  const Eigen::RowVectorXd drop = w.root.row(1).leftCols(E) - roots.row(1);  // Y is up
  const Eigen::RowVectorXd whole_drop = w.root.row(1).leftCols(E) - whole_root.row(1).leftCols(E);
  // After the average's first second (30 frames: 5 time constants) the two agree.
  const Index settled = 30;
  // The average lags the centred one by about its time constant (6 frames),
  // on a drop that varies by about 1.5 cm over a stride: about 1 cm at most.
  const Eigen::RowVectorXd gap = (drop - whole_drop).tail(E - settled).cwiseAbs();
  const double apart = gap.mean();
  CHECK((roots.row(0) - w.root.row(0).leftCols(E)).cwiseAbs().maxCoeff() == 0);
  CHECK((roots.row(2) - w.root.row(2).leftCols(E)).cwiseAbs().maxCoeff() == 0);
  CHECK(drop.tail(E - settled).minCoeff() > 0.5);
  CHECK(apart < 0.5);
  CHECK(gap.maxCoeff() < 2.0);
  // The legs turn less on the lowered root than on the content's, and the feet stay planted.
  const Walk h = head(w, E);
  const double turn_content = leg_turn(h, bent.leftCols(E), on_content).largest;
  const double turn_ground = leg_turn(h, bent.leftCols(E), on_ground).largest;
  // Horizontally the lowered root is the content's (only its height moves).
  const Planted after = planted(h, h.features, on_ground);
  std::printf(
      "stream foot lock of a walk with bent knees: root lowered %.2f to %.2f cm after the first "
      "second (whole-clip ground_root %.2f cm away on average, %.2f at most), legs turned up to "
      "%.1f deg on the content's "
      "root, %.1f deg on the lowered root; planted feet at %.2f cm/s\n",
      drop.tail(E - settled).minCoeff(), drop.tail(E - settled).maxCoeff(), apart, gap.maxCoeff(),
      turn_content * 180 / kPi, turn_ground * 180 / kPi, after.speed);
  CHECK(turn_ground < 0.5 * turn_content);
  CHECK(after.speed < 4);
}

TEST_CASE("the mean anchor turns a drifting standing take's legs less than the landing anchor",
          "[infer][foot_lock][anchor]") {
  // A standing take: each foot is one contact run over the whole clip. The
  // perturbed hips make the decoded feet drift over it, as a decoder's do.
  const Walk w = walk("raise-up-left-hand_normal_002");
  const MatrixD drifting = perturb_legs(w);
  const Index F = w.features.cols();
  MatrixD out_mean(drifting.rows(), F), out_landing(drifting.rows(), F);
  for (const bool mean : {true, false}) {
    infer::FootLockOptions o;
    o.anchor_mean = mean;
    infer::FootLockT<double> fl;
    REQUIRE(fl.init(w.rig, F, o));
    REQUIRE(fl.apply(w.root.data(), w.features.data(), drifting.data(), F, w.motion.frame_time,
                     (mean ? out_mean : out_landing).data()));
  }
  const double turn_mean = leg_turn(w, drifting, out_mean).rms;
  const double turn_landing = leg_turn(w, drifting, out_landing).rms;
  const Planted pm = planted(w, w.features, out_mean), pl = planted(w, w.features, out_landing);
  std::printf(
      "foot lock of a drifting standing take: legs turned %.2f deg rms with the mean "
      "anchor, %.2f with the landing anchor; planted %.2f / %.2f cm/s\n",
      turn_mean * 180 / kPi, turn_landing * 180 / kPi, pm.speed, pl.speed);
  CHECK(turn_mean < 0.8 * turn_landing);
  CHECK(pm.speed < 2);
  CHECK(pl.speed < 2);
}

namespace {

// The pelvis' side and forward tilt per frame (radians) as nmd eval reads
// them, from the joints' world positions: u = Spine - Hips, r the ground hip
// line UpperLeg_R - UpperLeg_L (either order: the lean's sign only), fwd = Y x r.
void pelvis_tilts(const Walk& w, const MatrixD& features, Eigen::RowVectorXd& side,
                  Eigen::RowVectorXd& forward) {
  int spine = -1;
  for (int j = 1; j < static_cast<int>(w.rig.joints()); ++j)
    if (w.rig.parents[static_cast<std::size_t>(j)] == 0 && j != w.rig.legs[0].upper &&
        j != w.rig.legs[1].upper && spine < 0)
      spine = j;
  REQUIRE(spine > 0);
  const MatrixD hips = joint_track(w, features, 0), top = joint_track(w, features, spine);
  const MatrixD left = joint_track(w, features, w.rig.legs[0].upper);
  const MatrixD right = joint_track(w, features, w.rig.legs[1].upper);
  const Index F = features.cols();
  side.resize(F);
  forward.resize(F);
  for (Index f = 0; f < F; ++f) {
    const Vec3 u = top.col(f) - hips.col(f);
    Vec3 r = right.col(f) - left.col(f);
    r.y() = 0;
    r.normalize();
    const Vec3 fwd = Vec3::UnitY().cross(r);
    side(f) = std::atan2(u.dot(r), u.y());
    forward(f) = std::atan2(u.dot(fwd), u.y());
  }
}

}  // namespace

TEST_CASE("keeping the content's side lean takes a constant lean out and keeps the sway",
          "[infer][side_lean]") {
  const Walk w = walk("walk_normal_001");
  const Index F = w.features.cols(), D = w.features.rows();
  // Against itself nothing moves.
  MatrixD out(D, F);
  double delta = 1;
  REQUIRE(
      infer::keep_side_lean(w.rig, w.features.data(), w.features.data(), F, out.data(), &delta));
  CHECK(std::abs(delta) < 1e-12);
  CHECK((out - w.features).cwiseAbs().maxCoeff() < 1e-12);

  // The walk leaned 3 degrees to one side, with a sway of 1 degree on top:
  // the root turned about each frame's forward axis, in the world.
  Eigen::RowVectorXd side, forward, side_leaned, forward_leaned, side_out, forward_out;
  pelvis_tilts(w, w.features, side, forward);
  MatrixD leaned = w.features;
  const Quat base = w.rig.above_rotation * w.rig.pre[0];
  const MatrixD left = joint_track(w, w.features, w.rig.legs[0].upper);
  const MatrixD right = joint_track(w, w.features, w.rig.legs[1].upper);
  for (Index f = 0; f < F; ++f) {
    Vec3 r = right.col(f) - left.col(f);
    r.y() = 0;
    const Vec3 fwd = Vec3::UnitY().cross(r.normalized());
    const double angle = (3.0 + std::sin(0.3 * static_cast<double>(f))) * kPi / 180;
    const Quat q0(leaned(0, f), leaned(1, f), leaned(2, f), leaned(3, f));
    const Quat q = base.conjugate() * Quat(Eigen::AngleAxisd(angle, fwd)) * base * q0;
    leaned.col(f).head<4>() << q.w(), q.x(), q.y(), q.z();
  }
  pelvis_tilts(w, leaned, side_leaned, forward_leaned);
  const double lean_before = (side_leaned - side).mean() * 180 / kPi;
  REQUIRE(std::abs(lean_before) > 2.5);  // the construction leans (either way)

  REQUIRE(infer::keep_side_lean(w.rig, w.features.data(), leaned.data(), F, out.data(), &delta));
  pelvis_tilts(w, out, side_out, forward_out);
  const double lean_after = (side_out - side).mean() * 180 / kPi;
  const Eigen::RowVectorXd sway_leaned = side_leaned - side, sway_out = side_out - side;
  const double sway_change =
      ((sway_out.array() - sway_out.mean()) - (sway_leaned.array() - sway_leaned.mean()))
          .abs()
          .maxCoeff() *
      180 / kPi;
  const double forward_change = (forward_out - forward_leaned).cwiseAbs().maxCoeff() * 180 / kPi;
  std::printf(
      "side lean kept from the content: a walk leaned %.2f deg comes out at %.4f deg (removed "
      "%.2f), its sway about the mean changed by %.4f deg at most, its forward tilt by %.4f\n",
      lean_before, lean_after, delta * 180 / kPi, sway_change, forward_change);
  CHECK(std::abs(lean_after) < 1e-3);
  CHECK(sway_change < 0.01);
  CHECK(forward_change < 0.05);
  // Only the root's rotation changes.
  CHECK((out.bottomRows(D - 4) - leaned.bottomRows(D - 4)).cwiseAbs().maxCoeff() == 0);

  // Pelvis only: the same lean taken out, and the root's children (spine,
  // upper legs) keep their world rotations.
  MatrixD pelvis(D, F);
  REQUIRE(infer::keep_side_lean(w.rig, w.features.data(), leaned.data(), F, pelvis.data(), &delta,
                                true));
  Eigen::RowVectorXd side_pelvis, forward_pelvis;
  pelvis_tilts(w, pelvis, side_pelvis, forward_pelvis);
  CHECK(std::abs((side_pelvis - side).mean()) * 180 / kPi < 1e-3);
  double turned = 0;  // the largest change of a root child's world rotation, radians
  std::vector<Quat> Ga(static_cast<std::size_t>(w.rig.joints())), Gb(Ga.size());
  std::vector<Vec3> Pa(Ga.size()), Pb(Ga.size());
  for (Index f = 0; f < F; ++f) {
    infer::detail::forward_kinematics(w.rig, w.root.col(f).data(), leaned.col(f).data(), Ga.data(),
                                      Pa.data());
    infer::detail::forward_kinematics(w.rig, w.root.col(f).data(), pelvis.col(f).data(), Gb.data(),
                                      Pb.data());
    for (Index c = 1; c < w.rig.joints(); ++c)
      if (w.rig.parents[static_cast<std::size_t>(c)] == 0)
        turned = std::max(turned, Ga[static_cast<std::size_t>(c)].angularDistance(
                                      Gb[static_cast<std::size_t>(c)]));
  }
  CHECK(turned < 1e-9);

  // Bad arguments are refused.
  CHECK_FALSE(infer::keep_side_lean(w.rig, w.features.data(), leaned.data(), 0, out.data()));
  CHECK_FALSE(infer::keep_side_lean<double>(w.rig, nullptr, leaned.data(), F, out.data()));
  MatrixD bad = leaned;
  bad(5, 3) = std::nan("");
  CHECK(infer::keep_side_lean(w.rig, w.features.data(), bad.data(), F, out.data()).code ==
        Code::kNumericError);
}
