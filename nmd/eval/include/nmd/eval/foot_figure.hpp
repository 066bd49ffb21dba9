// The foot-height figure (issue 12's picture): one foot joint's height above
// the ground over time for several clips of one action (a content clip and
// its transfers), with the frames each clip plants that joint shaded, so a
// floating or sliding foot shows at a glance. The ground is the first clip's
// floor (the content's: a transfer walks the content's root path); "planted"
// is nmd::contacts::label.
#pragma once

#include <string>
#include <vector>

#include "nmd/io/motion.hpp"
#include "nmd/plot/image.hpp"

namespace nmd::eval {

struct NamedMotion {
  std::string name;
  const io::Motion* motion = nullptr;
};

// `foot` is 0 left ankle, 1 left toe, 2 right ankle, 3 right toe (the order
// of GroundingJoints::feet). Throws ValueError for no clips, a foot outside
// [0, 4) or a skeleton without the foot joints.
plot::Image foot_height_figure(const std::vector<NamedMotion>& clips, int foot,
                               const std::string& title);

}  // namespace nmd::eval
