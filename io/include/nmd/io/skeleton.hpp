// A BVH skeleton: joints in file (depth-first) order, each with its parent,
// rest offset, channel list (any count and order) and End Site offsets.
// Dimensions: J joints, C channels in a frame (the sum of every joint's count).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "nmd/io/rotation.hpp"

namespace nmd::io {

enum class Channel : std::uint8_t {
  Xposition,
  Yposition,
  Zposition,
  Xrotation,
  Yrotation,
  Zrotation
};

inline bool is_rotation(Channel c) {
  return c >= Channel::Xrotation;
}
// 0 = X, 1 = Y, 2 = Z.
inline int channel_axis(Channel c) {
  return static_cast<int>(c) % 3;
}
const char* channel_name(Channel c);
// "Zrotation" -> Channel::Zrotation (exact spelling, as BVH writers use).
std::optional<Channel> parse_channel(std::string_view name);

struct Joint {
  std::string name;
  int parent = -1;  // index of the parent joint, -1 for a root
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  std::vector<Channel> channels;           // in file order
  std::vector<Eigen::Vector3d> end_sites;  // End Site offsets below this joint

  // Derived by Skeleton::add_joint (columns of a frame row, -1 when absent):
  int first_channel = 0;                           // column of channels[0]
  std::array<int, 3> position_column{-1, -1, -1};  // X, Y, Z position
  std::array<int, 3> rotation_column{-1, -1, -1};  // rotation channels, in order
  std::array<int, 3> rotation_axis{-1, -1, -1};    // their axes, in order
  int num_rotations = 0;                           // 0 to 3

  bool has_position() const {
    return position_column[0] >= 0 || position_column[1] >= 0 || position_column[2] >= 0;
  }
  // The Euler order of a joint with three rotation channels.
  EulerOrder euler_order() const { return EulerOrder{rotation_axis}; }
};

class Skeleton {
 public:
  // Appends a joint (its parent must already exist, or be -1) and derives its
  // columns. Throws ValueError for a bad parent or a repeated channel.
  int add_joint(Joint joint);

  const std::vector<Joint>& joints() const { return joints_; }
  const Joint& joint(int j) const { return joints_[static_cast<std::size_t>(j)]; }
  int num_joints() const { return static_cast<int>(joints_.size()); }
  int num_channels() const { return num_channels_; }
  // Index of the joint named `name`, or -1.
  int find(std::string_view name) const;
  // Rest offsets can be edited (tests symmetrise skeletons); channels cannot.
  void set_offset(int j, const Eigen::Vector3d& offset) {
    joints_[static_cast<std::size_t>(j)].offset = offset;
  }
  std::vector<int> children(int j) const;

  bool operator==(const Skeleton& o) const;
  bool operator!=(const Skeleton& o) const { return !(*this == o); }

 private:
  std::vector<Joint> joints_;
  int num_channels_ = 0;
};

}  // namespace nmd::io
