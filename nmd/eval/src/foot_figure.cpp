// Foot height over time, content against its transfers (foot_figure.hpp).
#include "nmd/eval/foot_figure.hpp"

#include "nmd/core/error.hpp"
#include "nmd/core/foot_contacts.hpp"
#include "nmd/eval/grounding.hpp"
#include "nmd/plot/line_chart.hpp"

namespace nmd::eval {

plot::Image foot_height_figure(const std::vector<NamedMotion>& clips, int foot,
                               const std::string& title) {
  if (clips.empty()) throw ValueError("foot_height_figure: no clips");
  if (foot < 0 || foot >= 4)
    throw ValueError(cat("foot_height_figure: foot ", foot, " not in [0, 4)"));
  std::vector<GroundingTrack> tracks;
  for (const NamedMotion& c : clips) tracks.push_back(grounding_track(*c.motion));
  const Eigen::Matrix3Xd& first = tracks[0].feet[static_cast<std::size_t>(foot)];
  const double ground = first.cols() > 0 ? first.row(1).minCoeff() : 0.0;
  std::vector<plot::LineSeries> series;
  for (std::size_t i = 0; i < clips.size(); ++i) {
    const GroundingTrack& t = tracks[i];
    const Eigen::Matrix3Xd& p = t.feet[static_cast<std::size_t>(foot)];
    plot::LineSeries s;
    s.name = clips[i].name;
    s.colour = static_cast<int>(i);
    s.band.resize(static_cast<std::size_t>(p.cols()));
    contacts::label(p.data(), p.cols(), 1, t.frame_time, contacts::Thresholds{}, s.band.data());
    for (Index f = 0; f < p.cols(); ++f) {
      s.x.push_back(static_cast<double>(f) * t.frame_time);
      s.y.push_back(p(1, f) - ground);
    }
    series.push_back(std::move(s));
  }
  plot::LineChartOptions o;
  o.title = title;
  o.y_label = "height above the content's ground (cm)";
  o.height = 360;
  return plot::line_chart(series, o);
}

}  // namespace nmd::eval
