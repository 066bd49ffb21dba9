// The BVH skeleton model: channel names and the derived column layout.
#include "nmd/io/skeleton.hpp"

#include "nmd/core/error.hpp"

namespace nmd::io {
namespace {
constexpr const char* kChannelNames[6] = {"Xposition", "Yposition", "Zposition",
                                          "Xrotation", "Yrotation", "Zrotation"};
}  // namespace

const char* channel_name(Channel c) {
  return kChannelNames[static_cast<int>(c)];
}

std::optional<Channel> parse_channel(std::string_view name) {
  for (int i = 0; i < 6; ++i)
    if (name == kChannelNames[i]) return static_cast<Channel>(i);
  return std::nullopt;
}

int Skeleton::add_joint(Joint joint) {
  const int index = num_joints();
  if (joint.parent < -1 || joint.parent >= index)
    throw ValueError(
        cat("joint '", joint.name, "': parent ", joint.parent, " is not an earlier joint"));
  joint.first_channel = num_channels_;
  joint.position_column = {-1, -1, -1};
  joint.rotation_column = {-1, -1, -1};
  joint.rotation_axis = {-1, -1, -1};
  joint.num_rotations = 0;
  bool seen[6] = {false, false, false, false, false, false};
  for (std::size_t c = 0; c < joint.channels.size(); ++c) {
    const Channel ch = joint.channels[c];
    if (seen[static_cast<int>(ch)])
      throw ValueError(
          cat("joint '", joint.name, "': channel ", channel_name(ch), " appears twice"));
    seen[static_cast<int>(ch)] = true;
    const int column = num_channels_ + static_cast<int>(c);
    if (is_rotation(ch)) {
      joint.rotation_column[static_cast<std::size_t>(joint.num_rotations)] = column;
      joint.rotation_axis[static_cast<std::size_t>(joint.num_rotations)] = channel_axis(ch);
      ++joint.num_rotations;
    } else {
      joint.position_column[static_cast<std::size_t>(channel_axis(ch))] = column;
    }
  }
  num_channels_ += static_cast<int>(joint.channels.size());
  joints_.push_back(std::move(joint));
  return index;
}

int Skeleton::find(std::string_view name) const {
  for (int j = 0; j < num_joints(); ++j)
    if (joints_[static_cast<std::size_t>(j)].name == name) return j;
  return -1;
}

std::vector<int> Skeleton::children(int j) const {
  std::vector<int> out;
  for (int c = 0; c < num_joints(); ++c)
    if (joints_[static_cast<std::size_t>(c)].parent == j) out.push_back(c);
  return out;
}

bool Skeleton::operator==(const Skeleton& o) const {
  if (joints_.size() != o.joints_.size()) return false;
  for (std::size_t j = 0; j < joints_.size(); ++j) {
    const Joint& a = joints_[j];
    const Joint& b = o.joints_[j];
    if (a.name != b.name || a.parent != b.parent || a.offset != b.offset ||
        a.channels != b.channels || a.end_sites != b.end_sites)
      return false;
  }
  return true;
}

}  // namespace nmd::io
