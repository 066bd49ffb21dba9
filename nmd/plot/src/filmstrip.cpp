// Filmstrips: each clip a row of cells, each cell one frame's stick figure in
// side view. The projection (up axis, horizontal axis) and the scale are chosen
// once for the whole strip, so a figure twice as tall in the world is twice as
// tall on the page, whatever row it is in.
#include <algorithm>
#include <cmath>

#include "nmd/core/error.hpp"
#include "nmd/plot/filmstrip.hpp"

namespace nmd::plot {

namespace {

constexpr Rgb kInk{30, 30, 30};
constexpr Rgb kCellBorder{215, 215, 215};
constexpr Rgb kFloor{170, 170, 170};
constexpr Rgb kFrameNumber{140, 140, 140};
constexpr int kCaptionHeight = 18;
constexpr int kCellPadding = 8;    // between the figure and the cell's sides
constexpr int kNumberHeight = 12;  // frame number at the bottom of a cell

int root_of(const std::vector<int>& parents) {
  for (std::size_t j = 0; j < parents.size(); ++j)
    if (parents[j] < 0) return static_cast<int>(j);
  return 0;
}

void validate(const std::vector<StickClip>& rows, const std::vector<int>& parents,
              const FilmstripOptions& opt) {
  if (opt.frame_step < 1)
    throw ValueError(cat("filmstrip: frame_step = ", opt.frame_step, ", must be >= 1"));
  if (opt.up_axis < 0 || opt.up_axis > 2)
    throw ValueError(cat("filmstrip: up_axis = ", opt.up_axis, " not 0, 1 or 2"));
  if (opt.cell_width < 2 * kCellPadding + 4 ||
      opt.cell_height < 2 * kCellPadding + kNumberHeight + 4)
    throw ValueError(
        cat("filmstrip: cells of ", opt.cell_width, "x", opt.cell_height, " are too small"));
  const int J = static_cast<int>(parents.size());
  for (int j = 0; j < J; ++j)
    if (parents[static_cast<std::size_t>(j)] >= J || parents[static_cast<std::size_t>(j)] == j)
      throw ValueError(cat("filmstrip: parents[", j, "] = ", parents[static_cast<std::size_t>(j)],
                           " with ", J, " joints"));
  for (std::size_t r = 0; r < rows.size(); ++r)
    for (std::size_t f = 0; f < rows[r].frames.size(); ++f) {
      if (rows[r].frames[f].cols() != J)
        throw ShapeError(cat("filmstrip: row ", r, " frame ", f, " has ", rows[r].frames[f].cols(),
                             " joints, parents has ", J));
      if (!rows[r].frames[f].allFinite())
        throw ValueError(cat("filmstrip: row ", r, " frame ", f, " holds a NaN or infinity"));
    }
}

// The horizontal axis of the side view: of the two axes other than up, the one
// along which all joints of all frames spread the most.
int horizontal_axis(const std::vector<StickClip>& rows, int up) {
  int best = (up + 1) % 3;
  double best_extent = -1;
  for (int a : {(up + 1) % 3, (up + 2) % 3}) {
    double lo = INFINITY, hi = -INFINITY;
    for (const StickClip& clip : rows)
      for (const Eigen::Matrix3Xd& p : clip.frames)
        if (p.cols() > 0)
          lo = std::min(lo, p.row(a).minCoeff()), hi = std::max(hi, p.row(a).maxCoeff());
    if (hi - lo > best_extent) best = a, best_extent = hi - lo;
  }
  return best;
}

}  // namespace

Image filmstrip(const std::vector<StickClip>& rows, const std::vector<int>& parents,
                const FilmstripOptions& opt) {
  validate(rows, parents, opt);
  const int up = opt.up_axis, side = horizontal_axis(rows, up), root = root_of(parents);
  const bool empty_skeleton = parents.empty();

  // Horizontal reference of frame f of a clip: where its root is, now or in frame 0.
  const auto reference = [&](const StickClip& clip, std::size_t f) {
    return clip.frames[opt.remove_root_motion ? f : 0](side, root);
  };
  // One scale for the strip: the tallest vertical span must fit the drawable
  // height and the widest horizontal reach from the reference half the width.
  double up_lo = INFINITY, up_hi = -INFINITY, reach = 0;
  std::size_t max_cells = 0;
  for (const StickClip& clip : rows) {
    max_cells = std::max(max_cells, (clip.frames.size() + opt.frame_step - 1) / opt.frame_step);
    for (std::size_t f = 0; f < clip.frames.size() && !empty_skeleton;
         f += static_cast<std::size_t>(opt.frame_step)) {
      const Eigen::Matrix3Xd& p = clip.frames[f];
      up_lo = std::min(up_lo, p.row(up).minCoeff());
      up_hi = std::max(up_hi, p.row(up).maxCoeff());
      reach = std::max(reach, (p.row(side).array() - reference(clip, f)).abs().maxCoeff());
    }
  }
  const double drawable_h = opt.cell_height - 2 * kCellPadding - kNumberHeight;
  const double drawable_w = opt.cell_width - 2 * kCellPadding;
  double scale = 1;
  if (up_hi > up_lo || reach > 0)
    scale = std::min(up_hi > up_lo ? drawable_h / (up_hi - up_lo) : INFINITY,
                     reach > 0 ? drawable_w / (2 * reach) : INFINITY);
  const double floor_y =
      opt.cell_height - kCellPadding - kNumberHeight;  // where up_lo lands in a cell

  const int title_h = opt.title.empty() ? 0 : text_height(opt.title, 2) + 12;
  int width = std::max<int>(static_cast<int>(max_cells) * opt.cell_width, 1);
  if (!opt.title.empty()) width = std::max(width, text_width(opt.title, 2) + 16);
  for (const StickClip& clip : rows) width = std::max(width, text_width(clip.caption) + 8);
  const int row_h = kCaptionHeight + opt.cell_height;
  Image img(width, title_h + row_h * static_cast<int>(rows.size()) + 1);
  if (!opt.title.empty()) draw_text(img, 8, 6, opt.title, kInk, 2);

  for (std::size_t r = 0; r < rows.size(); ++r) {
    const StickClip& clip = rows[r];
    const int y0 = title_h + row_h * static_cast<int>(r);
    draw_text(img, 4, y0 + 4, clip.caption, kInk);
    const Rgb bone = palette(static_cast<int>(r));
    int x0 = 0;
    for (std::size_t f = 0; f < clip.frames.size();
         f += static_cast<std::size_t>(opt.frame_step), x0 += opt.cell_width) {
      // Each cell is drawn on its own image, so a limb that reaches out of it is clipped.
      Image cell(opt.cell_width, opt.cell_height);
      draw_rect(cell, 0, 0, opt.cell_width, opt.cell_height, kCellBorder);
      draw_line(cell, 3, floor_y, opt.cell_width - 4, floor_y, kFloor);
      const std::string number = std::to_string(f);
      draw_text(cell, (opt.cell_width - text_width(number)) / 2,
                opt.cell_height - kNumberHeight - 1, number, kFrameNumber);
      const Eigen::Matrix3Xd& p = clip.frames[f];
      const double ref = empty_skeleton ? 0 : reference(clip, f);
      const auto px = [&](int j) { return opt.cell_width / 2.0 + (p(side, j) - ref) * scale; };
      const auto py = [&](int j) { return floor_y - (p(up, j) - up_lo) * scale; };
      for (std::size_t j = 0; j < parents.size(); ++j)
        if (parents[j] >= 0)
          draw_line(cell, px(static_cast<int>(j)), py(static_cast<int>(j)), px(parents[j]),
                    py(parents[j]), bone, 2.0);
      if (!empty_skeleton) fill_circle(cell, px(root), py(root), 2.5, kInk);
      img.paste(cell, x0, y0 + kCaptionHeight);
    }
  }
  return img;
}

}  // namespace nmd::plot
