// Left/right mirroring of skeletons, motions and labels (see mirror.hpp for
// the reflection maths). Dimensions: F frames, J joints.
#include "nmd/io/mirror.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>

#include "nmd/core/error.hpp"
#include "nmd/io/kinematics.hpp"

namespace nmd::io {
namespace {

bool ends_with(std::string_view s, std::string_view suffix) {
  return s.size() >= suffix.size() && s.substr(s.size() - suffix.size()) == suffix;
}

// The 24 signed permutation matrices with determinant -1: the candidate local
// mirrors of axis-aligned joint frames.
const std::vector<Eigen::Matrix3d>& reflection_candidates() {
  static const std::vector<Eigen::Matrix3d> kCandidates = [] {
    std::vector<Eigen::Matrix3d> out;
    std::array<int, 3> perm{0, 1, 2};
    do {
      for (int signs = 0; signs < 8; ++signs) {
        Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
        for (int r = 0; r < 3; ++r)
          m(r, perm[static_cast<std::size_t>(r)]) = (signs >> r) & 1 ? -1.0 : 1.0;
        if (m.determinant() < 0.0) out.push_back(m);
      }
    } while (std::next_permutation(perm.begin(), perm.end()));
    return out;
  }();
  return kCandidates;
}

// A one-frame motion in the rest pose: position channels at the offsets.
Motion rest_motion(const Skeleton& sk) {
  Motion m;
  m.skeleton = sk;
  m.values = FrameMatrix::Zero(1, sk.num_channels());
  for (const Joint& j : sk.joints())
    for (int a = 0; a < 3; ++a)
      if (j.position_column[static_cast<std::size_t>(a)] >= 0)
        m.values(0, j.position_column[static_cast<std::size_t>(a)]) = j.offset[a];
  return m;
}

}  // namespace

std::string mirror_joint_name(std::string_view name) {
  std::string s(name);
  static const char* const kSuffixes[][2] = {
      {"_L", "_R"}, {"_l", "_r"}, {".L", ".R"}, {".l", ".r"}};
  for (const auto& pair : kSuffixes)
    for (int side = 0; side < 2; ++side)
      if (ends_with(s, pair[side])) return s.substr(0, s.size() - 2) + pair[1 - side];
  static const char* const kWords[][2] = {{"Left", "Right"}, {"left", "right"}, {"LEFT", "RIGHT"}};
  std::size_t best = std::string::npos;
  std::string_view from, to;
  for (const auto& pair : kWords)
    for (int side = 0; side < 2; ++side) {
      const std::size_t at = s.find(pair[side]);
      if (at < best) best = at, from = pair[side], to = pair[1 - side];
    }
  if (best != std::string::npos) return s.replace(best, from.size(), to);
  // CMU's LHipJoint / RThumb: a single L or R before an upper-case letter or digit.
  if (s.size() >= 2 && (s[0] == 'L' || s[0] == 'R') &&
      (std::isupper(static_cast<unsigned char>(s[1])) ||
       std::isdigit(static_cast<unsigned char>(s[1]))))
    s[0] = s[0] == 'L' ? 'R' : 'L';
  return s;
}

std::vector<int> mirror_pairs(const Skeleton& skeleton) {
  const int J = skeleton.num_joints();
  std::vector<int> cp(static_cast<std::size_t>(J));
  for (int j = 0; j < J; ++j) {
    const int c = skeleton.find(mirror_joint_name(skeleton.joint(j).name));
    cp[static_cast<std::size_t>(j)] = c < 0 ? j : c;
  }
  for (int j = 0; j < J; ++j) {
    const int c = cp[static_cast<std::size_t>(j)];
    const Joint& a = skeleton.joint(j);
    const Joint& b = skeleton.joint(c);
    if (cp[static_cast<std::size_t>(c)] != j)
      throw ValueError(
          cat("mirror: joints '", a.name, "' and '", b.name, "' do not pair both ways"));
    const int pa = a.parent < 0 ? -1 : cp[static_cast<std::size_t>(a.parent)];
    if (pa != b.parent)
      throw ValueError(cat("mirror: the counterpart of '", a.name, "' is '", b.name,
                           "', but their parents are not counterparts"));
  }
  return cp;
}

std::string mirror_label(std::string_view label) {
  std::string out(label);
  std::size_t i = 0;
  while (i < out.size()) {
    if (!std::isalpha(static_cast<unsigned char>(out[i]))) {
      ++i;
      continue;
    }
    std::size_t e = i;
    while (e < out.size() && std::isalnum(static_cast<unsigned char>(out[e]))) ++e;
    std::string lower = out.substr(i, e - i);
    for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (lower == "left" || lower == "right") {
      std::string rep = lower == "left" ? "right" : "left";
      const bool all_upper = std::isupper(static_cast<unsigned char>(out[i])) &&
                             std::isupper(static_cast<unsigned char>(out[e - 1]));
      for (std::size_t k = 0; k < rep.size(); ++k)
        if (all_upper || (k == 0 && std::isupper(static_cast<unsigned char>(out[i]))))
          rep[k] = static_cast<char>(std::toupper(static_cast<unsigned char>(rep[k])));
      out.replace(i, e - i, rep);
      e = i + rep.size();
    }
    i = e;
  }
  return out;
}

Eigen::Matrix3d MirrorMap::world() const {
  Eigen::Matrix3d w = Eigen::Matrix3d::Identity();
  w(lateral_axis, lateral_axis) = -1.0;
  return w;
}

MirrorMap make_mirror_map(const Skeleton& sk, const std::vector<const Motion*>& reference,
                          int lateral_axis) {
  if (lateral_axis < -1 || lateral_axis > 2)
    throw ValueError(cat("mirror: lateral axis ", lateral_axis, " is not -1 (detect), 0, 1 or 2"));
  MirrorMap map;
  map.counterpart = mirror_pairs(sk);
  const int J = sk.num_joints();
  for (int j = 0; j < J; ++j) {
    const Joint& a = sk.joint(j);
    const Joint& b = sk.joint(map.counterpart[static_cast<std::size_t>(j)]);
    if (a.channels != b.channels)
      throw ValueError(cat("mirror: '", a.name, "' and '", b.name, "' have different channels"));
    if (a.num_rotations != 0 && a.num_rotations != 3)
      throw ValueError(cat("mirror: joint '", a.name, "' has ", a.num_rotations,
                           " rotation channels; mirroring needs 0 or 3"));
  }

  // Reference poses: global rotations and the sagittal reflection of each frame
  // (normal n = the mean left - right direction of the paired joints).
  const Motion rest = rest_motion(sk);
  std::vector<const Motion*> refs = reference;
  if (refs.empty()) refs.push_back(&rest);
  std::vector<Pose> poses;
  std::vector<std::vector<Eigen::Matrix3d>> frame_mirror;
  Eigen::Vector3d axis_votes = Eigen::Vector3d::Zero();
  // At most kMaxFrames evenly spaced reference frames: plenty for choosing
  // among 24 matrices, and a whole data set as reference stays fast.
  constexpr Index kMaxFrames = 20000;
  Index total = 0;
  for (const Motion* m : refs) total += m->num_frames();
  const Index stride = std::max<Index>(1, (total + kMaxFrames - 1) / kMaxFrames);
  Index seen = 0;
  for (const Motion* m : refs) {
    if (m->skeleton.num_joints() != J || m->skeleton.num_channels() != sk.num_channels())
      throw ValueError("mirror: a reference motion has another skeleton");
    Motion picked;
    picked.skeleton = m->skeleton;
    picked.values.resize((m->num_frames() + (seen % stride)) / stride + 1, sk.num_channels());
    Index n_picked = 0;
    for (Index f = 0; f < m->num_frames(); ++f, ++seen)
      if (seen % stride == 0) picked.values.row(n_picked++) = m->values.row(f);
    picked.values.conservativeResize(n_picked, sk.num_channels());
    poses.push_back(forward_kinematics(picked));
    const Pose& pose = poses.back();
    std::vector<Eigen::Matrix3d> ms;
    for (Index f = 0; f < pose.frames; ++f) {
      Eigen::Vector3d n = Eigen::Vector3d::Zero();
      for (int j = 0; j < J; ++j) {
        const int c = map.counterpart[static_cast<std::size_t>(j)];
        if (c <= j) continue;
        const Eigen::Vector3d d = pose.position(f, j) - pose.position(f, c);
        n += n.dot(d) < 0.0 ? Eigen::Vector3d(-d) : d;
      }
      const double len = n.norm();
      if (len > 1e-9) {
        n /= len;
        axis_votes += n.cwiseAbs();
        ms.push_back(Eigen::Matrix3d::Identity() - 2.0 * n * n.transpose());
      } else {
        ms.push_back(Eigen::Matrix3d::Zero());  // no side information in this frame
      }
    }
    frame_mirror.push_back(std::move(ms));
  }
  if (lateral_axis < 0) axis_votes.maxCoeff(&lateral_axis);
  map.lateral_axis = lateral_axis;

  map.local.assign(static_cast<std::size_t>(J), Eigen::Matrix3d::Identity());
  const std::vector<Eigen::Matrix3d>& candidates = reflection_candidates();
  std::vector<bool> done(static_cast<std::size_t>(J), false);
  Index frames = 0;
  for (const Pose& pose : poses) frames += pose.frames;
  for (int j = 0; j < J; ++j) {
    if (done[static_cast<std::size_t>(j)]) continue;
    const int c = map.counterpart[static_cast<std::size_t>(j)];
    const Joint& joint = sk.joint(j);
    const Joint& other = sk.joint(c);
    // The parent's mirror (the world's for a root): rigs mirror a chain with
    // one convention, so it is the prior for the joint's own.
    const Eigen::Matrix3d prior =
        joint.parent < 0 ? map.world() : map.local[static_cast<std::size_t>(joint.parent)];
    Eigen::Matrix3d best = prior;
    if (joint.num_rotations == 3) {
      // Offsets: A o_child = o_child' (End Sites alike), as a relative error.
      std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> constraints;
      for (int ch : sk.children(j))
        constraints.emplace_back(sk.joint(ch).offset,
                                 sk.joint(map.counterpart[static_cast<std::size_t>(ch)]).offset);
      for (std::size_t e = 0; e < joint.end_sites.size() && e < other.end_sites.size(); ++e)
        constraints.emplace_back(joint.end_sites[e], other.end_sites[e]);
      double scale = 0.0;
      for (const auto& [oa, ob] : constraints) scale += 0.5 * (oa.norm() + ob.norm());
      std::vector<double> offset_error(candidates.size(), 0.0);
      double min_error = INFINITY;
      for (std::size_t k = 0; k < candidates.size(); ++k) {
        double err = 0.0;
        for (const auto& [oa, ob] : constraints) err += (candidates[k] * oa - ob).norm();
        offset_error[k] = scale > 0.0 ? err / scale : 0.0;
        // A centre joint is its own counterpart: mirroring twice needs A^2 = I.
        if (c == j && (candidates[k] * candidates[k] - Eigen::Matrix3d::Identity()).norm() > 1e-9)
          offset_error[k] = INFINITY;
        min_error = std::min(min_error, offset_error[k]);
      }
      auto allowed = [&](const Eigen::Matrix3d& a) {
        for (std::size_t k = 0; k < candidates.size(); ++k)
          if (candidates[k] == a)
            return offset_error[k] <= min_error + 0.5;  // a reversed bone costs ~2
        return false;
      };
      // Pose evidence S, with A ~ S when the poses are symmetric. A root:
      // S = sum G_j'^T M G_j (M the frame's sagittal reflection). Below it:
      // S = sum L_j'^T A_parent L_j (the counterpart's local rotation against
      // the mirrored one), so asymmetric ancestors do not disturb the estimate.
      Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
      bool moves = false;
      for (std::size_t m = 0; m < poses.size(); ++m)
        for (Index f = 0; f < poses[m].frames; ++f) {
          const Eigen::Matrix3d gj = poses[m].rotation(f, j).toRotationMatrix();
          const Eigen::Matrix3d gc = poses[m].rotation(f, c).toRotationMatrix();
          if (joint.parent < 0) {
            s += gc.transpose() * frame_mirror[m][static_cast<std::size_t>(f)] * gj;
            moves = moves || (gj - poses[m].rotation(0, j).toRotationMatrix()).norm() > 1e-9;
          } else {
            const Eigen::Matrix3d gp = poses[m].rotation(f, joint.parent).toRotationMatrix();
            const Eigen::Matrix3d gpc = poses[m].rotation(f, other.parent).toRotationMatrix();
            s += (gpc.transpose() * gc).transpose() * prior * (gp.transpose() * gj);
          }
        }
      if (frames > 0) s /= static_cast<double>(frames);
      const bool leaf = scale == 0.0;
      if (((leaf && joint.parent >= 0) || (joint.parent < 0 && !moves)) && allowed(prior)) {
        // Nothing tells the frames apart (an End Site at the joint, a dummy
        // root that never turns): keep the parent's (the world's) convention.
        best = prior;
      } else {
        double best_score = -INFINITY;
        for (std::size_t k = 0; k < candidates.size(); ++k) {
          if (!allowed(candidates[k])) continue;
          // trace(A^T S) is 3 for a perfect match; offsets and the prior weigh in.
          const double score = (candidates[k].transpose() * s).trace() - 4.0 * offset_error[k] +
                               (joint.parent >= 0 && candidates[k] == prior ? 1.0 : 0.0);
          if (score > best_score) best_score = score, best = candidates[k];
        }
      }
    }
    map.local[static_cast<std::size_t>(j)] = best;
    map.local[static_cast<std::size_t>(c)] = best.transpose();
    done[static_cast<std::size_t>(j)] = done[static_cast<std::size_t>(c)] = true;
  }
  return map;
}

Motion mirror(const Motion& motion, const MirrorMap& map) {
  const Skeleton& sk = motion.skeleton;
  const int J = sk.num_joints();
  if (static_cast<int>(map.counterpart.size()) != J || static_cast<int>(map.local.size()) != J)
    throw ValueError(
        cat("mirror: the map is for ", map.counterpart.size(), " joints, the motion has ", J));
  Motion out = motion;
  const Eigen::Matrix3d world = map.world();
  for (Index f = 0; f < motion.num_frames(); ++f) {
    const double* row = motion.frame(f);
    double* dst = out.values.data() + f * out.values.cols();
    for (int j = 0; j < J; ++j) {
      const Joint& joint = sk.joint(j);
      const Joint& other = sk.joint(map.counterpart[static_cast<std::size_t>(j)]);
      const Eigen::Matrix3d& ap =
          joint.parent < 0 ? world : map.local[static_cast<std::size_t>(joint.parent)];
      // t'_j' = A_parent t_j (position channels only; offsets mirror by symmetry).
      const Eigen::Vector3d t = ap * local_translation(joint, row);
      for (int a = 0; a < 3; ++a)
        if (other.position_column[static_cast<std::size_t>(a)] >= 0)
          dst[other.position_column[static_cast<std::size_t>(a)]] = t[a];
      if (joint.num_rotations != 3) continue;
      // L'_j' = A_parent L_j A_j^T.
      const Eigen::Matrix3d r = ap * local_rotation(joint, row).toRotationMatrix() *
                                map.local[static_cast<std::size_t>(j)].transpose();
      Eigen::Vector3d near;
      const double* hint = f == 0 ? row : dst - out.values.cols();
      for (int a = 0; a < 3; ++a)
        near[a] = hint[other.rotation_column[static_cast<std::size_t>(a)]];
      const Eigen::Vector3d e =
          quat_to_euler_near(Eigen::Quaterniond(r), other.euler_order(), near);
      for (int a = 0; a < 3; ++a) dst[other.rotation_column[static_cast<std::size_t>(a)]] = e[a];
    }
  }
  return out;
}

Motion mirror(const Motion& motion) {
  return mirror(motion, make_mirror_map(motion.skeleton, {&motion}));
}

}  // namespace nmd::io
