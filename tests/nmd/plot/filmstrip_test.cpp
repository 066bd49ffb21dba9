// Tests of filmstrip(): a hand-made 3-joint skeleton's bones where they belong
// (up is up, one scale for the whole strip, root motion removed or kept), a
// placeholder root left out, errors, and a real Bandai-Namco clip rendered.
#include <catch2/catch.hpp>

#include <algorithm>
#include <climits>
#include <cmath>
#include <filesystem>

#include "io/motion_data.hpp"
#include "io/scratch.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/kinematics.hpp"
#include "nmd/plot/filmstrip.hpp"
#include "png_reader.hpp"

using namespace nmd;
using namespace nmd::plot;

namespace {

// The bounding box of the pixels of exactly colour c inside [x0, x1) x [y0, y1).
struct Box {
  int x0 = INT_MAX, y0 = INT_MAX, x1 = INT_MIN, y1 = INT_MIN;  // inclusive
  long count = 0;
  int width() const { return x1 - x0 + 1; }
  int height() const { return y1 - y0 + 1; }
};
Box find(const Image& img, Rgb c, int x0 = 0, int x1 = INT_MAX, int y0 = 0, int y1 = INT_MAX) {
  Box b;
  for (int y = y0; y < std::min(y1, img.height); ++y)
    for (int x = x0; x < std::min(x1, img.width); ++x)
      if (img.at(x, y) == c) {
        b.x0 = std::min(b.x0, x), b.x1 = std::max(b.x1, x);
        b.y0 = std::min(b.y0, y), b.y1 = std::max(b.y1, y);
        ++b.count;
      }
  return b;
}

// An "L" turned on its side: root at (0,1,0), a joint one unit straight up, and
// one unit from there along +x. Scaled by s and shifted by dx along x.
Eigen::Matrix3Xd hook(double s = 1, double dx = 0) {
  Eigen::Matrix3Xd p(3, 3);
  p << 0, 0, 1, 1, 2, 2, 0, 0, 0;
  p *= s;
  p.row(0).array() += dx;
  return p;
}
const std::vector<int> kHookParents{-1, 0, 1};

}  // namespace

TEST_CASE("Filmstrip: a hand-made skeleton's bones appear where expected", "[plot][filmstrip]") {
  FilmstripOptions opt;
  opt.frame_step = 1;
  const Image img = filmstrip({{"hook", {hook()}}}, kHookParents, opt);
  CHECK(img.width == opt.cell_width);
  const Box b = find(img, palette(0));
  REQUIRE(b.count > 0);
  // Both bones are one unit long: one scale, so as wide as tall (within the line's width).
  CHECK(std::abs(b.width() - b.height()) <= 2);
  CHECK(b.height() > opt.cell_height / 4);
  // Up is up and +x is right: the vertical bone is the box's left side, the
  // horizontal bone its top; the lower right is empty.
  CHECK(find(img, palette(0), b.x0, b.x0 + 2, b.y0, b.y1 + 1).height() >= b.height() - 1);
  CHECK(find(img, palette(0), b.x0, b.x1 + 1, b.y0, b.y0 + 2).width() >= b.width() - 1);
  CHECK(find(img, palette(0), b.x0 + 4, b.x1 + 1, b.y0 + 4, b.y1 + 1).count == 0);
  // The root (the lowest joint) stands on the floor line.
  const Box floor = find(img, {170, 170, 170}, 0, img.width, b.y0, img.height);
  REQUIRE(floor.count > opt.cell_width / 2);
  CHECK(std::abs(floor.y0 - b.y1) <= 1);
}

TEST_CASE("Filmstrip: one scale for all rows", "[plot][filmstrip]") {
  FilmstripOptions opt;
  opt.frame_step = 1;
  const Image img =
      filmstrip({{"full size", {hook()}}, {"half size", {hook(0.5)}}}, kHookParents, opt);
  const Box big = find(img, palette(0)), small = find(img, palette(1));
  REQUIRE(small.count > 0);
  CHECK(small.y0 > big.y1);  // the second row is below the first
  CHECK(std::abs(2 * small.height() - big.height()) <= 3);
  CHECK(std::abs(2 * small.width() - big.width()) <= 3);
}

TEST_CASE("Filmstrip: root motion removed or kept", "[plot][filmstrip]") {
  const StickClip walking{"walking", {hook(1, 0), hook(1, 0.5), hook(1, 1.0), hook(1, 1.5)}};
  FilmstripOptions opt;
  opt.frame_step = 2;  // frames 0 and 2
  opt.remove_root_motion = true;
  const Image still = filmstrip({walking}, kHookParents, opt);
  CHECK(still.width == 2 * opt.cell_width);
  const int W = opt.cell_width;
  const Box a = find(still, palette(0), 0, W), b = find(still, palette(0), W, 2 * W);
  CHECK(b.x0 - W == a.x0);  // same place in its cell
  CHECK(b.x1 - W == a.x1);

  opt.remove_root_motion = false;
  const Image moving = filmstrip({walking}, kHookParents, opt);
  const Box c = find(moving, palette(0), 0, W), d = find(moving, palette(0), W, 2 * W);
  CHECK(c.count > 0);
  // One unit of travel is the length of a bone (the box's height) to the right;
  // the figure may leave its cell and is clipped, so compare the left sides.
  CHECK(std::abs((d.x0 - W) - c.x0 - c.height()) <= 2);
}

TEST_CASE("Filmstrip: a static root under a moving skeleton is not drawn", "[plot][filmstrip]") {
  // Joint 0 stays at the origin while the hips (1) and head (2) travel along x:
  // the Bandai-Namco layout. Only the hips-head bone should be drawn.
  StickClip clip{"placeholder root", {}};
  for (int f = 0; f < 3; ++f) {
    Eigen::Matrix3Xd p(3, 3);
    p << 0, f, f, 0, 1, 2, 0, 0, 0;
    clip.frames.push_back(p);
  }
  FilmstripOptions opt;
  opt.frame_step = 1;
  const Image img = filmstrip({clip}, {-1, 0, 1}, opt);
  for (int cell = 0; cell < 3; ++cell) {
    const Box b = find(img, palette(0), cell * opt.cell_width, (cell + 1) * opt.cell_width);
    REQUIRE(b.count > 0);
    CHECK(b.width() <= 3);  // a vertical line, no bone to the origin
    CHECK(b.height() > opt.cell_height / 2);
  }
}

TEST_CASE("Filmstrip errors", "[plot][filmstrip]") {
  const std::vector<StickClip> rows{{"hook", {hook()}}};
  CHECK_THROWS_AS(filmstrip(rows, {-1, 0}), ShapeError);
  CHECK_THROWS_AS(filmstrip(rows, {-1, 0, 3}), ValueError);
  CHECK_THROWS_AS(filmstrip(rows, {-1, 1, 1}), ValueError);
  FilmstripOptions opt;
  opt.frame_step = 0;
  CHECK_THROWS_AS(filmstrip(rows, kHookParents, opt), ValueError);
  opt = {};
  opt.up_axis = 3;
  CHECK_THROWS_AS(filmstrip(rows, kHookParents, opt), ValueError);
  opt = {};
  opt.cell_height = 10;
  CHECK_THROWS_AS(filmstrip(rows, kHookParents, opt), ValueError);
  std::vector<StickClip> nan = rows;
  nan[0].frames[0](1, 2) = NAN;
  CHECK_THROWS_AS(filmstrip(nan, kHookParents), ValueError);
  // A clip without frames is only its caption.
  const Image empty = filmstrip({{"no frames", {}}}, kHookParents);
  CHECK(empty.width >= text_width("no frames"));
}

TEST_CASE("Filmstrip of a real Bandai-Namco clip", "[plot][filmstrip][data]") {
  const io::Motion m = io::read_bvh(test::bandai_file(2, "walk_normal_001"));
  const io::Pose pose = io::forward_kinematics(m);
  StickClip clip{"walk (normal) 001", {}};
  for (Index f = 0; f < pose.frames; ++f)
    clip.frames.push_back(pose.positions.middleCols(f * pose.joints, pose.joints));
  std::vector<int> parents;
  for (const io::Joint& j : m.skeleton.joints()) parents.push_back(j.parent);

  FilmstripOptions opt;
  opt.frame_step = 15;
  opt.title = "Bandai-Namco set 2";
  const Image img = filmstrip({clip}, parents, opt);
  const int cells = static_cast<int>((clip.frames.size() + 14) / 15);
  CHECK(img.width == cells * opt.cell_width);
  const std::string path = test::scratch_dir("plot_filmstrip") + "/walk.png";
  write_png(path, img);
  const Image back = test::read_png(path);
  CHECK(back.rgb == img.rgb);
  CHECK(std::filesystem::file_size(path) > 2000);
  // Every cell holds a figure that fills a good part of its height (the scale
  // fits the tallest frame), and the placeholder root's long bone is not drawn.
  const int top = static_cast<int>(img.height) - opt.cell_height;
  for (int c = 0; c < cells; ++c) {
    const Box b = find(img, palette(0), c * opt.cell_width, (c + 1) * opt.cell_width, top);
    CHECK(b.count > 50);
    CHECK(b.height() > opt.cell_height / 2);
    CHECK(b.width() < opt.cell_width - 10);
  }
}
