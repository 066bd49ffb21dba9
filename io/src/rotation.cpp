// Euler <-> quaternion conversions for the six Tait-Bryan orders, and the
// quaternion helpers of the motion representation.
#include "nmd/io/rotation.hpp"

#include <cmath>

#include "nmd/core/error.hpp"

namespace nmd::io {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// +1 when (i, j, k) is a cyclic (even) permutation of (X, Y, Z), else -1.
double parity(const EulerOrder& o) {
  return ((o.axes[1] - o.axes[0] + 3) % 3 == 1) ? 1.0 : -1.0;
}

// a + 360 n nearest to `near`.
double wrap_near(double a, double near) {
  return a + 360.0 * std::round((near - a) / 360.0);
}

}  // namespace

EulerOrder EulerOrder::parse(std::string_view name) {
  EulerOrder o;
  if (name.size() != 3)
    throw ValueError(cat("Euler order '", name, "': expected three axes such as ZXY"));
  for (int i = 0; i < 3; ++i) {
    const char c = name[static_cast<std::size_t>(i)];
    if (c < 'X' || c > 'Z') throw ValueError(cat("Euler order '", name, "': axes are X, Y, Z"));
    o.axes[static_cast<std::size_t>(i)] = c - 'X';
  }
  if (o.axes[0] == o.axes[1] || o.axes[1] == o.axes[2] || o.axes[0] == o.axes[2])
    throw ValueError(cat("Euler order '", name, "': the three axes must differ"));
  return o;
}

std::string EulerOrder::name() const {
  std::string s(3, 'X');
  for (std::size_t i = 0; i < 3; ++i) s[i] = static_cast<char>('X' + axes[i]);
  return s;
}

const std::array<EulerOrder, 6>& all_euler_orders() {
  static const std::array<EulerOrder, 6> kOrders = {EulerOrder{{0, 1, 2}}, EulerOrder{{0, 2, 1}},
                                                    EulerOrder{{1, 0, 2}}, EulerOrder{{1, 2, 0}},
                                                    EulerOrder{{2, 0, 1}}, EulerOrder{{2, 1, 0}}};
  return kOrders;
}

Eigen::Quaterniond axis_rotation(int axis, double degrees) {
  const double h = 0.5 * degrees * kDeg;
  Eigen::Quaterniond q(std::cos(h), 0.0, 0.0, 0.0);
  q.coeffs()[axis] = std::sin(h);  // coeffs() is (x, y, z, w)
  return q;
}

Eigen::Quaterniond euler_to_quat(const Eigen::Vector3d& degrees, EulerOrder order) {
  return axis_rotation(order.axes[0], degrees[0]) * axis_rotation(order.axes[1], degrees[1]) *
         axis_rotation(order.axes[2], degrees[2]);
}

Eigen::Vector3d quat_to_euler(const Eigen::Quaterniond& q, EulerOrder order) {
  // R = R_i(a) R_j(b) R_k(c): R(i,k) = s sin b, and away from gimbal lock
  // tan a = -s R(j,k) / R(k,k), tan c = -s R(i,j) / R(i,i) (s = order parity).
  const Eigen::Matrix3d r = q.normalized().toRotationMatrix();
  const int i = order.axes[0], j = order.axes[1], k = order.axes[2];
  const double s = parity(order);
  const double cb = std::hypot(r(i, i), r(i, j));
  const double b = std::atan2(s * r(i, k), cb);
  double a, c;
  if (cb > 1e-9) {
    a = std::atan2(-s * r(j, k), r(k, k));
    c = std::atan2(-s * r(i, j), r(i, i));
  } else {
    // Gimbal lock: only a +- c is defined; take c = 0, then R = R_i(a) R_j(b)
    // and column j of R is R_i(a) e_j: tan a = s R(k,j) / R(j,j).
    a = std::atan2(s * r(k, j), r(j, j));
    c = 0.0;
  }
  return Eigen::Vector3d(a, b, c) / kDeg;
}

Eigen::Vector3d quat_to_euler_near(const Eigen::Quaterniond& q, EulerOrder order,
                                   const Eigen::Vector3d& near) {
  const Eigen::Vector3d e = quat_to_euler(q, order);
  // The other branch of the same rotation: (a + 180, 180 - b, c + 180).
  const Eigen::Vector3d candidates[2] = {e,
                                         Eigen::Vector3d(e[0] + 180.0, 180.0 - e[1], e[2] + 180.0)};
  Eigen::Vector3d best = e;
  double best_d = INFINITY;
  for (const Eigen::Vector3d& cand : candidates) {
    Eigen::Vector3d w;
    for (int n = 0; n < 3; ++n) w[n] = wrap_near(cand[n], near[n]);
    const double d = (w - near).squaredNorm();
    if (d < best_d) {
      best_d = d;
      best = w;
    }
  }
  return best;
}

Eigen::Quaterniond normalized(const Eigen::Quaterniond& q) {
  const double n = q.norm();
  if (!(n > 0.0) || !std::isfinite(n))
    throw ValueError(cat("quaternion (", q.w(), ", ", q.x(), ", ", q.y(), ", ", q.z(),
                         ") cannot be normalised"));
  return Eigen::Quaterniond(q.coeffs() / n);
}

void make_sign_continuous(std::vector<Eigen::Quaterniond>& sequence) {
  if (sequence.empty()) return;
  if (sequence[0].w() < 0.0) sequence[0].coeffs() = -sequence[0].coeffs();
  for (std::size_t t = 1; t < sequence.size(); ++t)
    if (sequence[t].dot(sequence[t - 1]) < 0.0) sequence[t].coeffs() = -sequence[t].coeffs();
}

Eigen::Quaterniond slerp(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b, double t) {
  double d = a.dot(b);
  const Eigen::Vector4d bb = d < 0.0 ? Eigen::Vector4d(-b.coeffs()) : Eigen::Vector4d(b.coeffs());
  d = std::abs(d);
  if (d > 1.0 - 1e-12)
    return normalized(Eigen::Quaterniond(Eigen::Vector4d((1.0 - t) * a.coeffs() + t * bb)));
  // q(t) = sin((1-t) th) / sin th * a + sin(t th) / sin th * b, th = angle between them.
  const double th = std::acos(std::min(d, 1.0));
  const double st = std::sin(th);
  const Eigen::Vector4d c =
      (std::sin((1.0 - t) * th) / st) * a.coeffs() + (std::sin(t * th) / st) * bb;
  return normalized(Eigen::Quaterniond(c));
}

Eigen::Quaterniond nlerp(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b, double t) {
  const double sign = a.dot(b) < 0.0 ? -1.0 : 1.0;
  return normalized(
      Eigen::Quaterniond(Eigen::Vector4d((1.0 - t) * a.coeffs() + t * sign * b.coeffs())));
}

Eigen::Matrix3d quat_to_matrix(const Eigen::Quaterniond& q) {
  return q.toRotationMatrix();
}

}  // namespace nmd::io
