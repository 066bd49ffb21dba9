// Filmstrips: each clip a row of cells, each cell one frame's stick figure in
// side view. The projection (up axis, horizontal axis) and the scale are chosen
// once for the whole strip, so a figure twice as tall in the world is twice as
// tall on the page, whatever row it is in.
// Dimensions: J joints, F frames of a clip.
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
  for (int j = 0; j < J; ++j) {
    const int p = parents[static_cast<std::size_t>(j)];
    if (p >= J || p == j)
      throw ValueError(cat("filmstrip: parents[", j, "] = ", p, " with ", J, " joints"));
  }
  for (std::size_t r = 0; r < rows.size(); ++r)
    for (std::size_t f = 0; f < rows[r].frames.size(); ++f) {
      if (rows[r].frames[f].cols() != J)
        throw ShapeError(cat("filmstrip: row ", r, " frame ", f, " has ", rows[r].frames[f].cols(),
                             " joints, parents has ", J));
      if (!rows[r].frames[f].allFinite())
        throw ValueError(cat("filmstrip: row ", r, " frame ", f, " holds a NaN or infinity"));
    }
}

// Which joints make up the figure. A root that stays at one place over the whole
// strip while a child of it moves is a placeholder at the world origin, not a
// body part (Bandai-Namco's joint_Root under the walking Hips): drawing its bone
// would draw a line from the origin to the hips, so it is left out.
std::vector<bool> figure_joints(const std::vector<StickClip>& rows,
                                const std::vector<int>& parents) {
  const std::size_t J = parents.size();
  std::vector<bool> drawn(J, true);
  const Eigen::Matrix3Xd* first = nullptr;
  for (const StickClip& clip : rows)
    if (!clip.frames.empty()) first = first ? first : &clip.frames.front();
  if (!first) return drawn;
  std::vector<double> moved(J, 0.0);  // largest distance of a joint from its first position
  for (const StickClip& clip : rows)
    for (const Eigen::Matrix3Xd& p : clip.frames)
      for (std::size_t j = 0; j < J; ++j) {
        const Eigen::Index c = static_cast<Eigen::Index>(j);
        moved[j] = std::max(moved[j], (p.col(c) - first->col(c)).norm());
      }
  for (std::size_t j = 0; j < J; ++j) {
    if (parents[j] >= 0 || moved[j] > 0) continue;
    for (std::size_t child = 0; child < J; ++child)
      if (parents[child] == static_cast<int>(j) && moved[child] > 0) drawn[j] = false;
  }
  return drawn;
}

// The horizontal axis of the side view: of the two axes other than up, the one
// along which the figure's joints spread the most over all frames.
int horizontal_axis(const std::vector<StickClip>& rows, const std::vector<bool>& drawn, int up) {
  int best = (up + 1) % 3;
  double best_extent = -1;
  for (int a : {(up + 1) % 3, (up + 2) % 3}) {
    double lo = INFINITY, hi = -INFINITY;
    for (const StickClip& clip : rows)
      for (const Eigen::Matrix3Xd& p : clip.frames)
        for (Eigen::Index j = 0; j < p.cols(); ++j)
          if (drawn[static_cast<std::size_t>(j)])
            lo = std::min(lo, p(a, j)), hi = std::max(hi, p(a, j));
    if (hi - lo > best_extent) best = a, best_extent = hi - lo;
  }
  return best;
}

// The mean position of the figure's joints along axis a in one frame.
double centre(const Eigen::Matrix3Xd& p, const std::vector<bool>& drawn, int a) {
  double sum = 0;
  int n = 0;
  for (Eigen::Index j = 0; j < p.cols(); ++j)
    if (drawn[static_cast<std::size_t>(j)]) sum += p(a, j), ++n;
  return n ? sum / n : 0.0;
}

}  // namespace

Image filmstrip(const std::vector<StickClip>& rows, const std::vector<int>& parents,
                const FilmstripOptions& opt) {
  validate(rows, parents, opt);
  const std::vector<bool> drawn = figure_joints(rows, parents);
  const int up = opt.up_axis, side = horizontal_axis(rows, drawn, up);
  const std::size_t step = static_cast<std::size_t>(opt.frame_step);

  // Horizontal reference of frame f: the figure's centre now, or in the clip's first frame.
  const auto reference = [&](const StickClip& clip, std::size_t f) {
    return centre(clip.frames[opt.remove_root_motion ? f : 0], drawn, side);
  };
  // One scale for the strip: the tallest vertical span must fit the drawable
  // height, and the widest reach from the reference half the drawable width.
  double up_lo = INFINITY, up_hi = -INFINITY, reach = 0;
  std::size_t max_cells = 0;
  for (const StickClip& clip : rows) {
    max_cells = std::max(max_cells, (clip.frames.size() + step - 1) / step);
    for (std::size_t f = 0; f < clip.frames.size(); f += step) {
      const Eigen::Matrix3Xd& p = clip.frames[f];
      const double ref = reference(clip, f);
      for (Eigen::Index j = 0; j < p.cols(); ++j) {
        if (!drawn[static_cast<std::size_t>(j)]) continue;
        up_lo = std::min(up_lo, p(up, j));
        up_hi = std::max(up_hi, p(up, j));
        reach = std::max(reach, std::abs(p(side, j) - ref));
      }
    }
  }
  const double drawable_h = opt.cell_height - 2 * kCellPadding - kNumberHeight;
  const double drawable_w = opt.cell_width - 2 * kCellPadding;
  double scale = 1;  // pixels per world unit
  if (up_hi > up_lo || reach > 0)
    scale = std::min(up_hi > up_lo ? drawable_h / (up_hi - up_lo) : INFINITY,
                     reach > 0 ? drawable_w / (2 * reach) : INFINITY);
  if (!std::isfinite(up_lo)) up_lo = 0;
  const double floor_y = opt.cell_height - kCellPadding - kNumberHeight;  // where up_lo lands

  const int title_h = opt.title.empty() ? 0 : text_height(opt.title, 2) + 12;
  int width = std::max(static_cast<int>(max_cells) * opt.cell_width, 1);
  if (!opt.title.empty()) width = std::max(width, text_width(opt.title, 2) + 16);
  for (const StickClip& clip : rows) width = std::max(width, text_width(clip.caption) + 8);
  const int row_h = kCaptionHeight + opt.cell_height;
  Image img(width, title_h + row_h * static_cast<int>(rows.size()) + 1);
  if (!opt.title.empty()) draw_text(img, 8, 6, opt.title, kInk, 2);

  for (std::size_t r = 0; r < rows.size(); ++r) {
    const StickClip& clip = rows[r];
    const int y0 = title_h + row_h * static_cast<int>(r);
    draw_text(img, 4, y0 + 5, clip.caption, kInk);
    const Rgb bone = palette(static_cast<int>(r));
    int x0 = 0;
    for (std::size_t f = 0; f < clip.frames.size(); f += step, x0 += opt.cell_width) {
      // Each cell is drawn on its own image, so a limb that reaches out of it is clipped.
      Image cell(opt.cell_width, opt.cell_height);
      draw_rect(cell, 0, 0, opt.cell_width, opt.cell_height, kCellBorder);
      draw_line(cell, 3, floor_y, opt.cell_width - 4, floor_y, kFloor);
      const std::string number = std::to_string(f);
      draw_text(cell, (opt.cell_width - text_width(number)) / 2,
                opt.cell_height - kNumberHeight - 1, number, kFrameNumber);
      const Eigen::Matrix3Xd& p = clip.frames[f];
      const double ref = reference(clip, f);
      const auto px = [&](int j) { return opt.cell_width / 2.0 + (p(side, j) - ref) * scale; };
      const auto py = [&](int j) { return floor_y - (p(up, j) - up_lo) * scale; };
      for (std::size_t j = 0; j < parents.size(); ++j) {
        const int parent = parents[j];
        if (parent >= 0 && drawn[j] && drawn[static_cast<std::size_t>(parent)])
          draw_line(cell, px(static_cast<int>(j)), py(static_cast<int>(j)), px(parent), py(parent),
                    bone, 2.0);
      }
      img.paste(cell, x0, y0 + kCaptionHeight);
    }
  }
  return img;
}

}  // namespace nmd::plot
