// Motion <-> quaternion features. Dimensions: F frames, J rotating joints,
// D = 4 J features, C channels.
#include "nmd/io/features.hpp"

#include <cmath>

#include <Eigen/Eigenvalues>

#include "nmd/core/error.hpp"
#include "nmd/core/foot_contacts.hpp"
#include "nmd/io/feature_convention.hpp"
#include "nmd/io/kinematics.hpp"
#include "nmd/io/mirror.hpp"

namespace nmd::io {
namespace {

// Names, parents and channels agree (offsets may differ: one hierarchy, several actors).
void check_hierarchy(const Skeleton& expected, const Skeleton& got, const char* what) {
  bool same = expected.num_joints() == got.num_joints();
  for (int j = 0; same && j < expected.num_joints(); ++j)
    same = expected.joint(j).name == got.joint(j).name &&
           expected.joint(j).parent == got.joint(j).parent &&
           expected.joint(j).channels == got.joint(j).channels;
  if (!same)
    throw ValueError(cat(what, ": the motion's hierarchy (", got.num_joints(), " joints, ",
                         got.num_channels(), " channels) differs from the layout's (",
                         expected.num_joints(), " joints, ", expected.num_channels(),
                         " channels)"));
}

}  // namespace

FeatureLayout make_feature_layout(const std::vector<const Motion*>& motions, double tolerance) {
  if (motions.empty()) throw ValueError("make_feature_layout: no motions");
  FeatureLayout layout;
  layout.skeleton = motions[0]->skeleton;
  const Skeleton& sk = layout.skeleton;
  const Index C = sk.num_channels();
  Eigen::RowVectorXd lo = Eigen::RowVectorXd::Constant(C, INFINITY), hi = -lo;
  Eigen::RowVectorXd first = Eigen::RowVectorXd::Zero(C);
  bool have_first = false;
  for (const Motion* m : motions) {
    check_hierarchy(sk, m->skeleton, "make_feature_layout");
    if (m->num_frames() == 0) continue;
    if (!have_first) first = m->values.row(0), have_first = true;
    lo = lo.cwiseMin(m->values.colwise().minCoeff());
    hi = hi.cwiseMax(m->values.colwise().maxCoeff());
  }
  if (!have_first) throw ValueError("make_feature_layout: every motion is empty");
  std::vector<bool> constant(static_cast<std::size_t>(C));
  for (Index c = 0; c < C; ++c) {
    constant[static_cast<std::size_t>(c)] = hi[c] - lo[c] <= tolerance;
    if (constant[static_cast<std::size_t>(c)]) {
      layout.constant_columns.push_back(static_cast<int>(c));
      layout.constant_values.push_back(first[c]);
    }
  }
  for (int j = 0; j < sk.num_joints(); ++j) {
    const Joint& joint = sk.joint(j);
    bool moves = false;
    for (int r = 0; r < joint.num_rotations; ++r)
      moves =
          moves ||
          !constant[static_cast<std::size_t>(joint.rotation_column[static_cast<std::size_t>(r)])];
    if (joint.num_rotations > 0 && !moves) layout.static_joints.push_back(j);
    if (moves) {
      if (joint.num_rotations != 3)
        throw ValueError(cat("make_feature_layout: joint '", joint.name, "' moves with ",
                             joint.num_rotations, " rotation channels; features need three"));
      layout.rotating.push_back(j);
    }
    bool translates = false;
    for (int col : joint.position_column)
      translates = translates || (col >= 0 && !constant[static_cast<std::size_t>(col)]);
    if (translates && layout.root < 0) layout.root = j;
  }
  return layout;
}

MatrixD motion_to_features(const Motion& motion, const FeatureLayout& layout) {
  check_hierarchy(layout.skeleton, motion.skeleton, "motion_to_features");
  const Index F = motion.num_frames();
  MatrixD out(layout.rotation_dim(), F);
  std::vector<Eigen::Quaterniond> seq(static_cast<std::size_t>(F));
  for (std::size_t k = 0; k < layout.rotating.size(); ++k) {
    const Joint& joint = motion.skeleton.joint(layout.rotating[k]);
    for (Index f = 0; f < F; ++f)
      seq[static_cast<std::size_t>(f)] = local_rotation(joint, motion.frame(f));
    make_sign_continuous(seq);
    const Index r = 4 * static_cast<Index>(k);
    for (Index f = 0; f < F; ++f) {
      const Eigen::Quaterniond& q = seq[static_cast<std::size_t>(f)];
      out(r, f) = q.w();
      out(r + 1, f) = q.x();
      out(r + 2, f) = q.y();
      out(r + 3, f) = q.z();
    }
  }
  return out;
}

namespace {

// The rest position of joint j in the frame of its ancestor `root`, composing
// the local transforms between them (x -> R_a x + t_a up the chain) at the
// values of `row`; false when j is not below root.
bool position_in(const Skeleton& s, int root, int j, const double* row, Eigen::Vector3d& p) {
  p = local_translation(s.joint(j), row);
  for (int a = s.joint(j).parent; a >= 0; a = s.joint(a).parent) {
    if (a == root) return true;
    p = local_rotation(s.joint(a), row) * p + local_translation(s.joint(a), row);
  }
  return false;
}

}  // namespace

Eigen::Vector3d root_side_axis(const Skeleton& skeleton, int root, const double* row,
                               const JointMapRows& map) {
  // The joint map's upper legs, left minus right, in the root's frame: on
  // Bandai-Namco (UpperLeg_L before UpperLeg_R, both children of Hips) this
  // is the pair of children below; on CMU it reaches through the zero-length
  // LHipJoint / RHipJoint, whose own offsets give no direction.
  try {
    const JointMap m = joint_map_for(skeleton, map);
    Eigen::Vector3d l, r;
    if (position_in(skeleton, root, m.legs[0].upper, row, l) &&
        position_in(skeleton, root, m.legs[1].upper, row, r) && (l - r).norm() > 0)
      return (l - r).normalized();
  } catch (const ValueError&) {
    if (!map.empty()) throw;  // a map file that does not fit is an error, not a fallback
  }
  std::vector<int> children;
  for (int j = 0; j < skeleton.num_joints(); ++j)
    if (skeleton.joint(j).parent == root) children.push_back(j);
  for (std::size_t a = 0; a < children.size(); ++a) {
    const Joint& first = skeleton.joint(children[a]);
    const std::string other = mirror_joint_name(first.name);
    if (other == first.name) continue;
    for (std::size_t b = a + 1; b < children.size(); ++b) {
      const Joint& second = skeleton.joint(children[b]);
      if (second.name != other) continue;
      const Eigen::Vector3d side = local_translation(first, row) - local_translation(second, row);
      if (side.norm() > 0) return side.normalized();
    }
  }
  throw ValueError(cat("root_side_axis: the root joint '", skeleton.joint(root).name,
                       "' has no left/right pair of children (such as UpperLeg_L / UpperLeg_R) "
                       "to define its facing"));
}

Eigen::Vector3d root_side_axis(const FeatureLayout& layout) {
  Eigen::VectorXd row = Eigen::VectorXd::Zero(layout.skeleton.num_channels());
  for (std::size_t i = 0; i < layout.constant_columns.size(); ++i)
    row[layout.constant_columns[i]] = layout.constant_values[i];
  return root_side_axis(layout.skeleton, layout.root, row.data(), layout.joint_map);
}

std::vector<double> sign_references(const MatrixT<float>& frames) {
  const Index J = frames.rows() / 4;
  std::vector<double> out(static_cast<std::size_t>(4 * J));
  for (Index k = 0; k < J; ++k) {
    // M = sum_f q_f q_f^T is unchanged by q -> -q; its top eigenvector
    // maximises sum_f (q_f . r)^2 over unit r, the rotation nearest to all.
    const Eigen::Matrix4d m = (frames.middleRows(4 * k, 4).cast<double>() *
                               frames.middleRows(4 * k, 4).cast<double>().transpose());
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(m);
    Eigen::Vector4d r = eig.eigenvectors().col(3);  // eigenvalues ascending
    if (r[0] < 0) r = -r;
    for (int i = 0; i < 4; ++i) out[static_cast<std::size_t>(4 * k + i)] = r[i];
  }
  return out;
}

void canonicalize_take(Eigen::Ref<MatrixT<float>> take, const FeatureLayout& layout) {
  const Index F = take.cols(), D = take.rows();
  if (layout.heading_joint >= 0) {
    const Index r = 4 * layout.heading_joint;
    const float side[3] = {static_cast<float>(layout.side_axis[0]),
                           static_cast<float>(layout.side_axis[1]),
                           static_cast<float>(layout.side_axis[2])};
    for (Index f = 0; f < F; ++f) convention::remove_heading(&take(r, f), side);
    // The yaw wraps at +-180 degrees, where R_y(-psi) changes sign: continuity again.
    for (Index f = 1; f < F; ++f)
      if (take.col(f).segment<4>(r).dot(take.col(f - 1).segment<4>(r)) < 0)
        take.col(f).segment<4>(r) *= -1.0f;
  }
  if (layout.sign_reference.empty() || F == 0) return;
  if (static_cast<Index>(layout.sign_reference.size()) != D)
    throw ShapeError(cat("canonicalize_take: ", layout.sign_reference.size(),
                         " reference entries for ", D, " features"));
  for (Index j = 0; j + 3 < D; j += 4) {
    float ref[4];
    for (int i = 0; i < 4; ++i)
      ref[i] = static_cast<float>(layout.sign_reference[static_cast<std::size_t>(j + i)]);
    if (convention::reference_sign(&take(j, 0), ref) < 0) take.middleRows(j, 4) *= -1.0f;
  }
}

std::vector<int> contact_joints(const Skeleton& skeleton, const JointMapRows& map) {
  const JointMap m = joint_map_for(skeleton, map);
  std::vector<int> out;
  for (const LegJoints& leg : m.legs) {
    out.push_back(leg.foot);
    if (leg.toe >= 0) out.push_back(leg.toe);
  }
  return out;
}

MatrixD grounded_channels(const Motion& motion, const FeatureLayout& layout) {
  check_hierarchy(layout.skeleton, motion.skeleton, "grounded_channels");
  const Index F = motion.num_frames(), R = layout.root_channels ? FeatureLayout::kRootChannels : 0;
  MatrixD out = MatrixD::Zero(layout.dim() - layout.rotation_dim(), F);
  if (out.rows() == 0 || F == 0) return out;
  if (layout.root_channels && (layout.heading_joint < 0 || layout.root < 0))
    throw ValueError(
        "grounded_channels: root channels need the heading-free root (canonical "
        "features of a skeleton whose root moves)");
  const Pose pose = forward_kinematics(motion);
  const double dt = motion.frame_time;
  if (layout.root_channels) {
    std::vector<double> psi(static_cast<std::size_t>(F));
    for (Index f = 0; f < F; ++f) {
      const Eigen::Quaterniond& q = pose.rotation(f, layout.root);
      const double qa[4] = {q.w(), q.x(), q.y(), q.z()};
      psi[static_cast<std::size_t>(f)] = convention::facing_yaw(qa, layout.side_axis.data());
    }
    for (Index f = 0; f + 1 < F; ++f) {
      const double a = psi[static_cast<std::size_t>(f)];
      // wrap(d) into (-pi, pi]: the heading crosses +-180 degrees between frames.
      const double d = std::remainder(psi[static_cast<std::size_t>(f) + 1] - a, 2 * M_PI);
      const Eigen::Vector3d step =
          pose.position(f + 1, layout.root) - pose.position(f, layout.root);
      // R_y(-a) (x, z) = (x cos a - z sin a, x sin a + z cos a): integrate_root's inverse.
      out(0, f) = d / dt;
      out(1, f) = (step.x() * std::cos(a) - step.z() * std::sin(a)) / dt;
      out(2, f) = (step.x() * std::sin(a) + step.z() * std::cos(a)) / dt;
    }
    if (F > 1) out.block(0, F - 1, 3, 1) = out.block(0, F - 2, 3, 1);
    for (Index f = 0; f < F; ++f) out(3, f) = pose.position(f, layout.root).y();
  }
  if (!layout.contact_joints.empty()) {
    const JointMap m = joint_map_for(layout.skeleton, layout.joint_map);
    contacts::Thresholds th;
    th.height *= m.unit_scale, th.speed *= m.unit_scale;
    std::vector<double> p(static_cast<std::size_t>(3 * F));
    std::vector<unsigned char> planted(static_cast<std::size_t>(F));
    for (std::size_t c = 0; c < layout.contact_joints.size(); ++c) {
      for (Index f = 0; f < F; ++f)
        for (int k = 0; k < 3; ++k)
          p[static_cast<std::size_t>(3 * f + k)] = pose.position(f, layout.contact_joints[c])[k];
      contacts::label(p.data(), F, m.up, dt, th, planted.data());
      for (Index f = 0; f < F; ++f)
        out(R + static_cast<Index>(c), f) = planted[static_cast<std::size_t>(f)];
    }
  }
  return out;
}

Motion features_to_motion(const MatrixD& features, const FeatureLayout& layout,
                          const Motion& trajectory) {
  check_hierarchy(layout.skeleton, trajectory.skeleton, "features_to_motion");
  if (features.rows() != layout.rotation_dim() && features.rows() != layout.dim())
    throw ShapeError(cat("features_to_motion: features are ", shape_str(features), ", expected ",
                         layout.rotation_dim(), " rows (4 x ", layout.rotating.size(),
                         " rotating joints) or ", layout.dim(), " (with the grounded channels)"));
  const Index F = features.cols();
  if (trajectory.num_frames() < F)
    throw ShapeError(cat("features_to_motion: ", F,
                         " frames of features but the trajectory motion has only ",
                         trajectory.num_frames()));
  Motion out;
  out.skeleton = trajectory.skeleton;
  out.frame_time = trajectory.frame_time;
  out.values = trajectory.values.topRows(F);
  for (std::size_t i = 0; i < layout.constant_columns.size(); ++i)
    out.values.col(layout.constant_columns[i]).setConstant(layout.constant_values[i]);
  for (std::size_t k = 0; k < layout.rotating.size(); ++k) {
    const Joint& joint = out.skeleton.joint(layout.rotating[k]);
    const Index r = 4 * static_cast<Index>(k);
    Eigen::Vector3d near;
    for (int a = 0; a < 3; ++a)
      near[a] = F > 0 ? out.values(0, joint.rotation_column[static_cast<std::size_t>(a)]) : 0.0;
    for (Index f = 0; f < F; ++f) {
      const Eigen::Quaterniond q = normalized(Eigen::Quaterniond(
          features(r, f), features(r + 1, f), features(r + 2, f), features(r + 3, f)));
      near = quat_to_euler_near(q, joint.euler_order(), near);
      for (int a = 0; a < 3; ++a)
        out.values(f, joint.rotation_column[static_cast<std::size_t>(a)]) = near[a];
    }
  }
  return out;
}

}  // namespace nmd::io
