// Filmstrips of motions: one row per clip, side-view stick figures every few
// frames, one scale for the whole strip so rows are comparable.
// Dimensions: J joints, F frames of a clip.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "nmd/plot/image.hpp"

namespace nmd::plot {

struct StickClip {
  std::string caption;                   // e.g. "content: walk (normal)"
  std::vector<Eigen::Matrix3Xd> frames;  // world joint positions per frame, 3 x J each
};

struct FilmstripOptions {
  int frame_step = 4;
  int cell_width = 90;
  int cell_height = 150;
  int up_axis = 1;
  std::string title;
  bool remove_root_motion = true;
};

// One row per clip, frames every frame_step left to right, drawn as side-view
// stick figures (bones from each joint to its parent; parents[j] < 0 for the
// root), projected on the plane of the up axis and the horizontal axis of largest
// extent (over every frame of every row); one scale for the whole strip so rows
// are comparable; a caption above each row and the frame number in each cell.
// With remove_root_motion each figure stays centred in its cell (the mean
// horizontal position of its joints is subtracted frame by frame); without it,
// the clip's first-frame centre is, so travel shows as drift. A root that stays
// fixed while its children move (a placeholder at the world origin, such as
// Bandai-Namco's joint_Root) is left out of the figure.
// Throws nmd::ShapeError when a frame does not have parents.size() joints,
// nmd::ValueError for a bad parent index, option or non-finite position.
Image filmstrip(const std::vector<StickClip>& rows, const std::vector<int>& parents,
                const FilmstripOptions& = {});

}  // namespace nmd::plot
