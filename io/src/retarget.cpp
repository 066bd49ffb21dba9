// A motion on another rig of the same topology (retarget.hpp: the maths).
// The data path, one way: resample to the target's rate -> forward kinematics
// of the source -> per joint G^t = G^s K, L^t = (G^t_parent)^-1 G^t -> the
// target's Euler angles and position channels.
#include "nmd/io/retarget.hpp"

#include <Eigen/SVD>
#include <cmath>

#include "nmd/core/error.hpp"
#include "nmd/io/kinematics.hpp"
#include "nmd/io/resample.hpp"

namespace nmd::io {
namespace {

// The rest translations of j's children (End Sites included), in j's frame.
std::vector<Eigen::Vector3d> child_offsets(const Skeleton& s, int j) {
  std::vector<Eigen::Vector3d> out;
  for (int c : s.children(j)) out.push_back(s.joint(c).offset);
  for (const Eigen::Vector3d& e : s.joint(j).end_sites) out.push_back(e);
  return out;
}

// The rotation K with K a_i || b_i: Kabsch on the unit directions weighted by
// |a_i| |b_i| (H = sum w a b^T = U S V^T, K = V diag(1, 1, det(V U^T)) U^T);
// one usable pair (or collinear pairs): the shortest rotation a -> b of the
// longest. Pairs of zero length carry no direction. nullopt: none usable.
bool rest_correction(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
                     Eigen::Quaterniond& k) {
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  double best = 0;
  std::size_t longest = 0;
  int usable = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double w = a[i].norm() * b[i].norm();
    if (!(w > 1e-18)) continue;
    ++usable;
    h += w * a[i].normalized() * b[i].normalized().transpose();
    if (w > best) best = w, longest = i;
  }
  if (usable == 0) return false;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d sv = svd.singularValues();
  if (usable == 1 || !(sv[1] > 1e-9 * sv[0])) {
    k = Eigen::Quaterniond::FromTwoVectors(a[longest], b[longest]);
    return true;
  }
  const Eigen::Matrix3d u = svd.matrixU(), v = svd.matrixV();
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (v * u.transpose()).determinant() < 0 ? -1.0 : 1.0;
  k = Eigen::Quaterniond(Eigen::Matrix3d(v * d * u.transpose())).normalized();
  return true;
}

// The same topology: equal joint counts and parents.
void check_topology(const Skeleton& s, const Skeleton& t) {
  if (s.num_joints() != t.num_joints())
    throw ValueError(cat("--rig: the target rig has ", t.num_joints(), " joints, the motion ",
                         s.num_joints(), " (a rig of the same topology is needed)"));
  for (int j = 0; j < s.num_joints(); ++j)
    if (s.joint(j).parent != t.joint(j).parent) {
      auto parent = [](const Skeleton& k, int i) {
        return k.joint(i).parent >= 0 ? k.joint(k.joint(i).parent).name : std::string("-");
      };
      throw ValueError(cat("--rig: joint ", j, " hangs from '", parent(t, j), "' on the target ('",
                           t.joint(j).name, "'), from '", parent(s, j), "' on the motion ('",
                           s.joint(j).name, "'): not the same topology"));
    }
}

// The two maps must give each role the same joint position.
void check_roles(const JointMap& ms, const JointMap& mt, const Skeleton& s, const Skeleton& t) {
  auto same = [&](const char* role, int js, int jt) {
    if (js != jt)
      throw ValueError(cat("--rig: the ", role, " is joint ", jt, " '",
                           jt >= 0 ? t.joint(jt).name : "-", "' on the target but joint ", js, " '",
                           js >= 0 ? s.joint(js).name : "-", "' on the motion"));
  };
  same("hips", ms.hips, mt.hips);
  const char* side[2] = {"left", "right"};
  for (std::size_t l = 0; l < 2; ++l) {
    same(cat(side[l], " upper leg").c_str(), ms.legs[l].upper, mt.legs[l].upper);
    same(cat(side[l], " lower leg").c_str(), ms.legs[l].lower, mt.legs[l].lower);
    same(cat(side[l], " foot").c_str(), ms.legs[l].foot, mt.legs[l].foot);
    same(cat(side[l], " toe").c_str(), ms.legs[l].toe, mt.legs[l].toe);
  }
  if (ms.up != mt.up)
    throw ValueError(cat("--rig: the target's up axis is ", "xyz"[mt.up], ", the motion's ",
                         "xyz"[ms.up], " (give the same up in both joint maps)"));
}

}  // namespace

Motion retarget(const Motion& source_in, const Motion& target, const JointMapRows& source_map,
                const JointMapRows& target_map) {
  const Skeleton& ts = target.skeleton;
  const Motion source =
      std::abs(source_in.frame_time - target.frame_time) > 1e-9 * target.frame_time
          ? resample(source_in, target.fps())
          : source_in;
  const Skeleton& ss = source.skeleton;
  check_topology(ss, ts);
  const JointMap ms = joint_map_for(ss, source_map, "the motion's joint map");
  const JointMap mt = joint_map_for(ts, target_map, "the target rig's joint map");
  check_roles(ms, mt, ss, ts);
  const double u = mt.unit_scale / ms.unit_scale;  // target length units per source unit
  const int J = ss.num_joints();

  // Rest corrections, parents first (a joint without children takes its parent's).
  std::vector<Eigen::Quaterniond> k(static_cast<std::size_t>(J), Eigen::Quaterniond::Identity());
  for (int j = 0; j < J; ++j) {
    const int p = ss.joint(j).parent;
    Eigen::Quaterniond kj =
        p >= 0 ? k[static_cast<std::size_t>(p)] : Eigen::Quaterniond::Identity();
    rest_correction(child_offsets(ts, j), child_offsets(ss, j), kj);
    k[static_cast<std::size_t>(j)] = kj;
    const Joint& tj = ts.joint(j);
    if (tj.num_rotations != 0 && tj.num_rotations != 3)
      throw ValueError(cat("--rig: the target joint '", tj.name, "' has ", tj.num_rotations,
                           " rotation channels (0 or 3 are written)"));
  }
  // The hips and the joints above them carry the world position.
  std::vector<bool> carries(static_cast<std::size_t>(J), false);
  for (int j = mt.hips; j >= 0; j = ts.joint(j).parent) carries[static_cast<std::size_t>(j)] = true;

  const Pose pose = forward_kinematics(source);
  Motion out;
  out.skeleton = ts;
  out.frame_time = target.frame_time;
  out.values = FrameMatrix::Zero(source.num_frames(), ts.num_channels());
  std::vector<Eigen::Quaterniond> g(static_cast<std::size_t>(J));
  std::vector<Eigen::Vector3d> pos(static_cast<std::size_t>(J));
  std::vector<Eigen::Vector3d> previous(static_cast<std::size_t>(J), Eigen::Vector3d::Zero());
  for (Index f = 0; f < source.num_frames(); ++f) {
    double* row = out.values.data() + f * out.values.cols();
    for (int j = 0; j < J; ++j) {
      const std::size_t jj = static_cast<std::size_t>(j);
      const Joint& tj = ts.joint(j);
      const int p = tj.parent;
      const Eigen::Quaterniond gp =
          p >= 0 ? g[static_cast<std::size_t>(p)] : Eigen::Quaterniond::Identity();
      const Eigen::Vector3d pp =
          p >= 0 ? pos[static_cast<std::size_t>(p)] : Eigen::Vector3d::Zero();
      // Position channels: the world position times u where the joint
      // carries it, else the target's OFFSET.
      Eigen::Vector3d t = tj.offset;
      if (carries[jj] && tj.has_position()) t = gp.conjugate() * (u * pose.position(f, j) - pp);
      for (std::size_t a = 0; a < 3; ++a)
        if (tj.position_column[a] >= 0) row[tj.position_column[a]] = t[static_cast<Index>(a)];
      pos[jj] = pp + gp * local_translation(tj, row);
      // Rotation: L^t = (G^t_parent)^-1 G^s K.
      if (tj.num_rotations == 3) {
        const Eigen::Quaterniond local =
            (gp.conjugate() * pose.rotation(f, j) * k[jj]).normalized();
        const Eigen::Vector3d e = quat_to_euler_near(local, tj.euler_order(), previous[jj]);
        previous[jj] = e;
        for (std::size_t r = 0; r < 3; ++r) row[tj.rotation_column[r]] = e[static_cast<Index>(r)];
      }
      g[jj] = gp * local_rotation(tj, row);
    }
  }
  return out;
}

}  // namespace nmd::io
