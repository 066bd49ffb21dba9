// The features of the position content judge: forward kinematics, the facing
// of grounding.hpp, and every joint turned into the pelvis' facing frame.
#include "nmd/eval/position_features.hpp"

#include <cmath>

#include "nmd/core/error.hpp"
#include "nmd/eval/grounding.hpp"

namespace nmd::eval {
namespace {

constexpr double kPi = 3.14159265358979323846;

double wrapped(double a) {
  while (a > kPi) a -= 2 * kPi;
  while (a < -kPi) a += 2 * kPi;
  return a;
}

}  // namespace

Matrix position_features(const io::Motion& motion, const std::vector<std::string>& joints) {
  return position_features(motion, io::forward_kinematics(motion), joints);
}

Matrix position_features(const io::Motion& motion, const io::Pose& pose,
                         const std::vector<std::string>& joints) {
  const io::Skeleton& skeleton = motion.skeleton;
  std::vector<int> ids;
  for (const std::string& name : joints) {
    const int id = skeleton.find(name);
    if (id < 0) throw ValueError(cat("position features: the motion has no joint '", name, "'"));
    ids.push_back(id);
  }
  const GroundingTrack track = grounding_track(motion, pose);
  const std::vector<double> facing = facing_angles(track);
  const Index f_count = track.frames, j_count = static_cast<Index>(ids.size());
  const double fps = 1.0 / track.frame_time;
  Matrix out(position_feature_dim(j_count), f_count);  // P x F
  // Ground vector v (x, z) in the facing frame of frame f: turned by -facing.
  auto turn = [&](Index f, double x, double z, Index row) {
    const double c = std::cos(facing[static_cast<std::size_t>(f)]);
    const double s = std::sin(facing[static_cast<std::size_t>(f)]);
    out(row, f) = static_cast<Scalar>(c * x - s * z);
    out(row + 2, f) = static_cast<Scalar>(s * x + c * z);
  };
  for (Index f = 0; f < f_count; ++f) {
    const Eigen::Vector3d root = track.pelvis.col(f);
    for (Index j = 0; j < j_count; ++j) {
      const Eigen::Vector3d p = pose.position(f, ids[static_cast<std::size_t>(j)]);
      turn(f, p.x() - root.x(), p.z() - root.z(), 3 * j);
      out(3 * j + 1, f) = static_cast<Scalar>(p.y());
    }
    // Velocity and turn rate from frame f to f + 1 (the last frame: from f - 1).
    const Index a = f + 1 < f_count ? f : f - 1;
    const Index v = 3 * j_count;  // rows v (x), v + 1 (turn rate), v + 2 (z)
    if (a < 0) {
      out(v, f) = out(v + 1, f) = out(v + 2, f) = 0;
      continue;
    }
    const Eigen::Vector3d d = (track.pelvis.col(a + 1) - track.pelvis.col(a)) * fps;
    turn(f, d.x(), d.z(), v);
    out(v + 1, f) = static_cast<Scalar>(
        wrapped(facing[static_cast<std::size_t>(a + 1)] - facing[static_cast<std::size_t>(a)]) *
        fps);
  }
  return out;
}

}  // namespace nmd::eval
