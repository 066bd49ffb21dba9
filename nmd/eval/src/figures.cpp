// PCA plots of the latent codes and filmstrips of transfers.
#include "nmd/eval/figures.hpp"

#include <algorithm>

#include "nmd/core/error.hpp"
#include "nmd/io/kinematics.hpp"
#include "nmd/plot/filmstrip.hpp"
#include "nmd/plot/image.hpp"
#include "nmd/plot/pca.hpp"
#include "nmd/plot/scatter.hpp"

namespace nmd::eval {
namespace {

std::string share(const Vector& explained, Index k) {
  return cat("PC", k + 1, " (", static_cast<int>(100.0 * explained(k) + 0.5), "%)");
}

void write_pca(const Matrix& codes, const std::vector<int>& labels,
               const std::vector<std::string>& names, const std::string& title,
               const std::string& path) {
  Vector explained;
  const Matrix xy = plot::pca(codes, 2, &explained);
  plot::ScatterOptions o;
  o.title = title;
  o.x_label = share(explained, 0);
  o.y_label = share(explained, 1);
  plot::write_png(path, plot::scatter(xy, labels, names, o));
}

plot::StickClip stick_clip(const io::Motion& motion, Index frames, const std::string& caption) {
  const io::Pose pose = io::forward_kinematics(motion);
  plot::StickClip c;
  c.caption = caption;
  const Index n = std::min(frames, pose.frames);
  for (Index f = 0; f < n; ++f)
    c.frames.push_back(pose.positions.middleCols(f * pose.joints, pose.joints));
  return c;
}

std::string describe(const EvalClip& c, const std::vector<std::string>& contents,
                     const std::vector<std::string>& styles) {
  return cat(c.name, " (", contents[static_cast<std::size_t>(c.label.content)], ", ",
             styles[static_cast<std::size_t>(c.label.style)], ")");
}

}  // namespace

std::vector<std::string> write_latent_figures(Stylizer& stylizer,
                                              const std::vector<EvalClip>& clips,
                                              const std::vector<std::string>& contents,
                                              const std::vector<std::string>& styles,
                                              const std::string& tag, const std::string& prefix,
                                              Index hop) {
  std::vector<Matrix> content_parts;
  std::vector<int> content_labels, style_labels;
  Index total = 0;
  Matrix style_codes;
  for (std::size_t i = 0; i < clips.size(); ++i) {
    const EvalClip& c = clips[i];
    Matrix codes = stylizer.content_codes(c.motion, hop);  // (n*C) x windows
    total += codes.cols();
    content_labels.insert(content_labels.end(), static_cast<std::size_t>(codes.cols()),
                          c.label.content);
    content_parts.push_back(std::move(codes));
    const Vector s = stylizer.style_code(c.motion, hop);
    if (style_codes.size() == 0) style_codes.resize(s.size(), static_cast<Index>(clips.size()));
    style_codes.col(static_cast<Index>(i)) = s;
    style_labels.push_back(c.label.style);
  }
  if (content_parts.empty()) throw ValueError("latent figures: no clips");
  Matrix content_codes(content_parts.front().rows(), total);
  Index at = 0;
  for (const Matrix& m : content_parts) {
    content_codes.middleCols(at, m.cols()) = m;
    at += m.cols();
  }
  const std::string content_path = prefix + "content-pca.png";
  const std::string style_path = prefix + "style-pca.png";
  write_pca(content_codes, content_labels, contents,
            cat(tag, ": content codes mu of ", total, " windows, by content"), content_path);
  write_pca(style_codes, style_labels, styles,
            cat(tag, ": style codes of ", clips.size(), " clips, by style"), style_path);
  return {content_path, style_path};
}

void write_filmstrip(Stylizer& stylizer, const std::vector<EvalClip>& clips,
                     const std::vector<ClipPair>& pairs, const std::vector<std::string>& contents,
                     const std::vector<std::string>& styles, const std::string& tag,
                     const std::string& path, const TransferOptions& options, Index frames,
                     int frame_step) {
  if (pairs.empty()) throw ValueError("filmstrip: no pairs");
  std::vector<plot::Image> strips;
  std::vector<int> parents;
  for (const ClipPair& p : pairs) {
    const EvalClip& c = clips.at(static_cast<std::size_t>(p.content_clip));
    const EvalClip& s = clips.at(static_cast<std::size_t>(p.style_clip));
    const io::Motion out =
        stylizer.transfer(c.motion, stylizer.style_code(s.motion, options.hop), options);
    if (parents.empty())
      for (const io::Joint& j : c.motion.skeleton.joints()) parents.push_back(j.parent);
    plot::FilmstripOptions o;
    o.frame_step = frame_step;
    o.title = cat(tag, ": ", contents[static_cast<std::size_t>(c.label.content)], " in the style ",
                  styles[static_cast<std::size_t>(s.label.style)]);
    strips.push_back(
        plot::filmstrip({stick_clip(c.motion, frames, "content: " + describe(c, contents, styles)),
                         stick_clip(s.motion, frames, "style: " + describe(s, contents, styles)),
                         stick_clip(out, frames, "result")},
                        parents, o));
  }
  plot::write_png(path, plot::stack_vertical(strips));
}

}  // namespace nmd::eval
