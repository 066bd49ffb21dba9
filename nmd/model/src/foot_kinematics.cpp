// Forward kinematics of the feet on the tape and the foot-speed term
// (foot_kinematics.hpp). Computed in double whatever Scalar is: a chain of five
// or six rotations, each column at a time.
// Dimensions: D features, N = T B columns, F foot joints, J chain joints.
#include "nmd/model/foot_kinematics.hpp"

#include <Eigen/Geometry>

#include "nmd/autograd/ops.hpp"
#include "nmd/core/error.hpp"

namespace nmd {
namespace {

using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;
using Vec4 = Eigen::Vector4d;

// R(q) of a unit quaternion q = (w, x, y, z).
Mat3 rotation_matrix(const Vec4& q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  Mat3 r;
  r << 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),  //
      2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),   //
      2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y);
  return r;
}

// One column's chain: the unit quaternions, their pre-normalisation norms, the
// joints' global rotations G and root-centred positions p.
struct Chain {
  std::vector<Vec4> q;
  std::vector<double> norm;
  std::vector<Mat3> pre, local, global;
  std::vector<Vec3> position;

  explicit Chain(std::size_t joints)
      : q(joints), norm(joints), pre(joints), local(joints), global(joints), position(joints) {}

  template <class Column>
  void forward(const FootSkeleton& s, const Column& x) {
    for (std::size_t j = 0; j < s.joints.size(); ++j) {
      const FootSkeleton::Joint& joint = s.joints[j];
      pre[j] = rotation_matrix(joint.pre);
      if (joint.feature >= 0) {
        const Index r = 4 * joint.feature;
        Vec4 u;
        for (int i = 0; i < 4; ++i)
          u[i] = static_cast<double>(x[r + i]) * s.stddev[r + i] + s.mean[r + i];
        norm[j] = u.norm();
        q[j] = u / norm[j];
        local[j] = pre[j] * rotation_matrix(q[j]);
      } else {
        local[j] = pre[j];
      }
      if (joint.parent < 0) {
        global[j] = local[j];
        position[j].setZero();
      } else {
        const auto p = static_cast<std::size_t>(joint.parent);
        global[j] = global[p] * local[j];
        position[j] = position[p] + global[p] * joint.offset;
      }
    }
  }
};

}  // namespace

void FootSkeleton::validate(Index features) const {
  if (joints.empty() || joints[0].parent != -1)
    throw ValueError("FootSkeleton: the first joint must be the root (parent -1)");
  for (std::size_t j = 0; j < joints.size(); ++j) {
    const Joint& joint = joints[j];
    if (j > 0 && (joint.parent < 0 || static_cast<std::size_t>(joint.parent) >= j))
      throw ValueError(cat("FootSkeleton: joint ", j, " has parent ", joint.parent,
                           " (a parent comes before its child)"));
    if (joint.feature >= 0 && 4 * static_cast<Index>(joint.feature) + 4 > features)
      throw ValueError(cat("FootSkeleton: joint ", j, " reads quaternion ", joint.feature, " of ",
                           features / 4));
  }
  for (int o : outputs)
    if (o < 0 || static_cast<std::size_t>(o) >= joints.size())
      throw ValueError(cat("FootSkeleton: output ", o, " outside the ", joints.size(), " joints"));
  if (outputs.empty()) throw ValueError("FootSkeleton: no foot joints");
  if (mean.size() != features || stddev.size() != features)
    throw ValueError(cat("FootSkeleton: mean and std of ", mean.size(), " and ", stddev.size(),
                         " channels for ", features, " features"));
}

// dE/dx from dE/d(foot positions), column by column, the chain recomputed
// (cheaper than keeping J rotations per column on the tape).
static void foot_positions_backward(ag::Tape& tape, const ag::Node& self) {
  const auto& s = *static_cast<const FootSkeleton*>(self.extra);
  const Matrix& x = tape.value(self.inputs[0]);
  Matrix& gx = tape.grad(self.inputs[0]);
  const std::size_t joints = s.joints.size();
  Chain c(joints);
  std::vector<Vec3> gp(joints);
  std::vector<Mat3> gg(joints);
  for (Index n = 0; n < x.cols(); ++n) {
    c.forward(s, x.col(n));
    for (std::size_t j = 0; j < joints; ++j) {
      gp[j].setZero();
      gg[j].setZero();
    }
    for (std::size_t f = 0; f < s.outputs.size(); ++f)
      gp[static_cast<std::size_t>(s.outputs[f])] +=
          self.grad.block<3, 1>(3 * static_cast<Index>(f), n).cast<double>();
    // Reverse order: every child has added into its parent before the parent runs.
    for (std::size_t j = joints; j-- > 0;) {
      const FootSkeleton::Joint& joint = s.joints[j];
      Mat3 gl;  // dE/d(local rotation matrix L_j)
      if (joint.parent < 0) {
        gl = gg[j];  // G_root = L_root
      } else {
        const auto p = static_cast<std::size_t>(joint.parent);
        // p_j = p_p + G_p t_j:  dE/dp_p += dE/dp_j;  dE/dG_p += dE/dp_j t_j^T.
        gp[p] += gp[j];
        gg[p] += gp[j] * joint.offset.transpose();
        // G_j = G_p L_j:  dE/dG_p += dE/dG_j L_j^T;  dE/dL_j = G_p^T dE/dG_j.
        gg[p] += gg[j] * c.local[j].transpose();
        gl = c.global[p].transpose() * gg[j];
      }
      if (joint.feature < 0) continue;  // a fixed rotation: nothing to learn
      // L = P R(q):  dE/dR(q) = P^T dE/dL.
      const Mat3 gr = c.pre[j].transpose() * gl;
      const Vec4& q = c.q[j];
      const double w = q[0], qx = q[1], y = q[2], z = q[3];
      // dE/dq_i = sum_ab dE/dR_ab dR_ab/dq_i, with R(q) as in rotation_matrix:
      //   dR/dw = 2 [[0, -z, y], [z, 0, -x], [-y, x, 0]]
      //   dR/dx = 2 [[0, y, z], [y, -2x, -w], [z, w, -2x]]
      //   dR/dy = 2 [[-2y, x, w], [x, 0, z], [-w, z, -2y]]
      //   dR/dz = 2 [[-2z, -w, x], [w, -2z, y], [x, y, 0]]
      Mat3 dw, dx, dy, dz;
      dw << 0, -z, y, z, 0, -qx, -y, qx, 0;
      dx << 0, y, z, y, -2 * qx, -w, z, w, -2 * qx;
      dy << -2 * y, qx, w, qx, 0, z, -w, z, -2 * y;
      dz << -2 * z, -w, qx, w, -2 * z, y, qx, y, 0;
      const Vec4 gq(2 * gr.cwiseProduct(dw).sum(), 2 * gr.cwiseProduct(dx).sum(),
                    2 * gr.cwiseProduct(dy).sum(), 2 * gr.cwiseProduct(dz).sum());
      // q = u / |u|:  dE/du = (dE/dq - q (q . dE/dq)) / |u|  (the tangential part).
      const Vec4 gu = (gq - q * q.dot(gq)) / c.norm[j];
      // u = x .* std + mean:  dE/dx = dE/du .* std.
      const Index r = 4 * joint.feature;
      for (int i = 0; i < 4; ++i) gx(r + i, n) += static_cast<Scalar>(gu[i] * s.stddev[r + i]);
    }
  }
}

ag::Var foot_positions(ag::Var x, const FootSkeleton& skeleton) {
  if (!x.valid()) throw ValueError("foot_positions: empty input handle");
  ag::Tape& tape = *x.tape;
  tape.check(x, "foot_positions");
  if (x.rows() != skeleton.mean.size())
    throw ShapeError(cat("foot_positions: features ", shape_str(x.rows(), x.cols()),
                         ", the skeleton's statistics have ", skeleton.mean.size(), " channels"));
  const Index cols = x.cols();
  const ag::Var out =
      tape.push("foot_positions", 3 * skeleton.foot_joints(), cols, {x}, &foot_positions_backward);
  tape.mutable_node(out).extra = &skeleton;
  // Values are read only after the push: it may move the tape's node storage.
  const Matrix& xv = tape.value(x.id);
  Matrix& ov = tape.mutable_value(out);
  Chain c(skeleton.joints.size());
  for (Index n = 0; n < cols; ++n) {
    c.forward(skeleton, xv.col(n));
    for (std::size_t f = 0; f < skeleton.outputs.size(); ++f)
      ov.block<3, 1>(3 * static_cast<Index>(f), n) =
          c.position[static_cast<std::size_t>(skeleton.outputs[f])].cast<Scalar>();
  }
  return out;
}

double planted_pairs(const Matrix& contacts, Index batch) {
  double count = 0;
  for (Index f = 0; f < contacts.rows(); ++f)
    for (Index c = 0; c + batch < contacts.cols(); ++c)
      count += contacts(f, c) > 0 && contacts(f, c + batch) > 0 ? 1 : 0;
  return count;
}

ag::Var foot_velocity_loss(ag::Var decoded, ag::Var target, const Matrix& contacts, Index batch,
                           const FootSkeleton& skeleton, double pairs) {
  const Index cols = decoded.cols(), feet = skeleton.foot_joints();
  if (batch < 1 || cols % batch != 0 || cols / batch < 2 || target.cols() != cols ||
      target.rows() != decoded.rows() || contacts.rows() != feet || contacts.cols() != cols)
    throw ShapeError(cat("foot_velocity_loss: ", shape_str(decoded.rows(), cols), " against ",
                         shape_str(target.rows(), target.cols()), ", contacts ",
                         shape_str(contacts), ", batch ", batch, " (needs ", feet,
                         " x (T B) contacts, T >= 2)"));
  const Index n = cols - batch;  // (T - 1) B velocities
  // W(3f + a, c) = s^2 / count where joint f is planted on both ends of pair c:
  // the loss is then sum(W .* e^2) = mean over those pairs of |s e_pair|^2.
  Matrix weight = Matrix::Zero(3 * feet, n);
  double count = 0;
  for (Index f = 0; f < feet; ++f)
    for (Index c = 0; c < n; ++c)
      if (contacts(f, c) > 0 && contacts(f, c + batch) > 0) {
        weight.block(3 * f, c, 3, 1).setOnes();
        ++count;
      }
  ag::Tape& tape = *decoded.tape;
  if (count == 0) return tape.constant(Matrix::Zero(1, 1));
  const double divisor = pairs > 0 ? pairs : count;
  weight *= static_cast<Scalar>(skeleton.velocity_scale * skeleton.velocity_scale / divisor);
  auto velocity = [&](ag::Var p) {
    return ag::sub(ag::slice_cols(p, batch, n), ag::slice_cols(p, 0, n));
  };
  const ag::Var e = ag::sub(velocity(foot_positions(decoded, skeleton)),
                            velocity(foot_positions(target, skeleton)));
  return ag::dot(ag::square(e), tape.constant(weight));
}

}  // namespace nmd
