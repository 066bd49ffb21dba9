// Rotations for motion data: Euler angles (degrees, as in BVH) <-> unit
// quaternions for the six Tait-Bryan orders, sign continuity, interpolation.
// Convention: angles a = (a0, a1, a2) follow the order's axes, and
// R = R_axis0(a0) * R_axis1(a1) * R_axis2(a2) acting on column vectors, so BVH's
// "Zrotation Xrotation Yrotation" is R = Rz * Rx * Ry (child -> parent frame).
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <string>
#include <string_view>
#include <vector>

namespace nmd::io {

// One of the six orders of three distinct axes (0 = X, 1 = Y, 2 = Z).
struct EulerOrder {
  std::array<int, 3> axes{2, 0, 1};  // ZXY

  // "ZXY" -> {2, 0, 1}; throws ValueError for anything but the six orders.
  static EulerOrder parse(std::string_view name);
  std::string name() const;
  bool operator==(const EulerOrder& o) const { return axes == o.axes; }
};

// All six orders, for tests and tools.
const std::array<EulerOrder, 6>& all_euler_orders();

// Rotation by `degrees` about one axis (0, 1, 2).
Eigen::Quaterniond axis_rotation(int axis, double degrees);

// Euler angles (degrees, in `order`) -> unit quaternion.
Eigen::Quaterniond euler_to_quat(const Eigen::Vector3d& degrees, EulerOrder order);

// Unit quaternion -> Euler angles (degrees) with the middle angle in [-90, 90]
// and the others in (-180, 180]; at gimbal lock the last angle is 0.
Eigen::Vector3d quat_to_euler(const Eigen::Quaterniond& q, EulerOrder order);

// The equivalent Euler angles (both solution branches, any multiple of 360
// degrees per angle) nearest to `near`: keeps channels continuous over time and
// reproduces the source angles when converting back and forth.
Eigen::Vector3d quat_to_euler_near(const Eigen::Quaterniond& q, EulerOrder order,
                                   const Eigen::Vector3d& near);

// q / |q|; throws ValueError when |q| is zero or not finite.
Eigen::Quaterniond normalized(const Eigen::Quaterniond& q);

// In place along time: first quaternion with w >= 0, then q_t negated whenever
// q_t . q_{t-1} < 0, so consecutive quaternions lie in one hemisphere.
void make_sign_continuous(std::vector<Eigen::Quaterniond>& sequence);

// Interpolation along the shorter arc, t in [0, 1]; results are unit.
Eigen::Quaterniond slerp(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b, double t);
Eigen::Quaterniond nlerp(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b, double t);

// 3x3 rotation matrix of a unit quaternion.
Eigen::Matrix3d quat_to_matrix(const Eigen::Quaterniond& q);

}  // namespace nmd::io
