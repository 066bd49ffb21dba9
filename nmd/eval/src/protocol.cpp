// The rows of the CRA/SRA table on whole test takes.
#include "nmd/eval/protocol.hpp"

#include <cmath>

#include "nmd/core/error.hpp"
#include "nmd/eval/train_classifier.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/features.hpp"
#include "nmd/io/resample.hpp"

namespace nmd::eval {

std::vector<EvalClip> test_clips(const io::Dataset& dataset, const std::string& bvh_dir,
                                 bool with_motion) {
  const std::vector<int> groups = content_groups(dataset.contents());
  std::vector<EvalClip> out;
  for (int take : split_takes(dataset, io::Split::Test, false)) {
    const io::DatasetTake& t = dataset.takes()[static_cast<std::size_t>(take)];
    EvalClip c;
    c.take = take;
    c.name = t.name;
    c.label = {t.content, t.style, groups[static_cast<std::size_t>(t.content)]};
    c.features = take_features(dataset, take);
    if (with_motion) {
      io::Motion m = io::read_bvh(bvh_dir + "/" + t.name + ".bvh");
      const double fps = dataset.options().fps;
      if (std::abs(m.fps() - fps) > 1e-6 * fps) m = io::resample(m, fps);
      if (m.num_frames() != c.features.cols())
        throw ValueError(cat(t.name, ": ", m.num_frames(), " frames in the BVH file, ",
                             c.features.cols(), " in the data set"));
      c.motion = std::move(m);
    }
    out.push_back(std::move(c));
  }
  if (out.empty()) throw ValueError("test_clips: the data set has no test takes");
  return out;
}

std::vector<ClipLabel> clip_labels(const std::vector<EvalClip>& clips) {
  std::vector<ClipLabel> out;
  for (const EvalClip& c : clips) out.push_back(c.label);
  return out;
}

Prediction classify(ClassifierSet& classifiers, const Matrix& raw) {
  Prediction p;
  p.content = classifiers.content->classify_clip(raw, classifiers.stats, classifiers.hop);
  p.style = classifiers.style->classify_clip(raw, classifiers.stats, classifiers.hop);
  p.style_dyn = classifiers.style_dyn->classify_clip(raw, classifiers.stats, classifiers.hop);
  return p;
}

RowResult score_row(const std::string& name, const std::vector<std::vector<ClipPair>>& trials,
                    const std::vector<ClipLabel>& clips, int contents, int styles,
                    const std::function<PairJudgement(const ClipPair&)>& judge) {
  RowResult r;
  r.name = name;
  r.content_confusion = Confusion(contents);
  r.style_confusion = Confusion(styles);
  r.style_dyn_confusion = Confusion(styles);
  for (const std::vector<ClipPair>& trial : trials) {
    Confusion content(contents), style(styles), style_dyn(styles);
    for (const ClipPair& p : trial) {
      const PairJudgement j = judge(p);
      const int want_content = clips.at(static_cast<std::size_t>(p.content_clip)).content;
      const int want_style = clips.at(static_cast<std::size_t>(p.style_clip)).style;
      content.add(want_content, j.content.content);
      style.add(want_style, j.style.style);
      style_dyn.add(want_style, j.style.style_dyn);
    }
    r.cra.push_back(content.accuracy());
    r.sra.push_back(style.accuracy());
    r.sra_dyn.push_back(style_dyn.accuracy());
    r.content_confusion.merge(content);
    r.style_confusion.merge(style);
    r.style_dyn_confusion.merge(style_dyn);
  }
  r.cra_stat = mean_std(r.cra);
  r.sra_stat = mean_std(r.sra);
  r.sra_dyn_stat = mean_std(r.sra_dyn);
  return r;
}

Matrix posture_swap(const Matrix& content, const Matrix& style) {
  if (content.rows() != style.rows() || content.rows() % 4 != 0)
    throw ShapeError(cat("posture_swap: features ", shape_str(content), " and ", shape_str(style),
                         " (need the same D, a multiple of 4)"));
  if (content.cols() == 0 || style.cols() == 0) throw ValueError("posture_swap: an empty clip");
  const Vector shift = style.rowwise().mean() - content.rowwise().mean();
  Matrix out = content.colwise() + shift;
  for (Index f = 0; f < out.cols(); ++f) {
    for (Index j = 0; j < out.rows(); j += 4) {
      const Scalar n = out.col(f).segment<4>(j).norm();
      if (n > Scalar(1e-8))
        out.col(f).segment<4>(j) /= n;
      else
        out.col(f).segment<4>(j) << 1, 0, 0, 0;  // opposite rotations averaged away
    }
  }
  return out;
}

Matrix still_pose(const Matrix& style, Index frames) {
  if (style.rows() % 4 != 0 || style.cols() == 0 || frames < 1)
    throw ShapeError(cat("still_pose: features ", shape_str(style), " for ", frames, " frames"));
  Vector pose = style.rowwise().mean();
  for (Index j = 0; j < pose.size(); j += 4) {
    const Scalar n = pose.segment<4>(j).norm();
    if (n > Scalar(1e-8))
      pose.segment<4>(j) /= n;
    else
      pose.segment<4>(j) << 1, 0, 0, 0;
  }
  Matrix out(style.rows(), frames);
  out.colwise() = pose;
  return out;
}

Matrix transfer_output(Stylizer& stylizer, const io::Motion& content, const Vector& style_code,
                       const io::FeatureLayout& layout, const TransferOptions& options) {
  const io::Motion out = stylizer.transfer(content, style_code, options);
  return io::motion_to_features(out, layout).cast<Scalar>();
}

Protocol::Protocol(ClassifierSet& classifiers, const std::vector<EvalClip>& clips,
                   std::vector<std::vector<ClipPair>> trials)
    : classifiers_(classifiers),
      clips_(clips),
      labels_(clip_labels(clips)),
      trials_(std::move(trials)) {}

const Prediction& Protocol::clip_prediction(int clip) {
  auto it = clip_cache_.find(clip);
  if (it == clip_cache_.end())
    it = clip_cache_
             .emplace(clip,
                      classify(classifiers_, clips_.at(static_cast<std::size_t>(clip)).features))
             .first;
  return it->second;
}

RowResult Protocol::score(const std::string& name,
                          const std::function<PairJudgement(const ClipPair&)>& f) {
  return score_row(name, trials_, labels_, static_cast<int>(classifiers_.contents.size()),
                   static_cast<int>(classifiers_.styles.size()), f);
}

RowResult Protocol::real_mocap() {
  return score("real mocap", [&](const ClipPair& p) {
    return PairJudgement{clip_prediction(p.content_clip), clip_prediction(p.style_clip)};
  });
}

RowResult Protocol::output_content_clip() {
  return score("output = content clip", [&](const ClipPair& p) {
    const Prediction& c = clip_prediction(p.content_clip);
    return PairJudgement{c, c};
  });
}

RowResult Protocol::output_style_clip() {
  return score("output = style clip", [&](const ClipPair& p) {
    const Prediction& s = clip_prediction(p.style_clip);
    return PairJudgement{s, s};
  });
}

RowResult Protocol::posture_swap_row() {
  return score("posture swap", [&](const ClipPair& p) {
    const Prediction q = classify(
        classifiers_, posture_swap(clips_[static_cast<std::size_t>(p.content_clip)].features,
                                   clips_[static_cast<std::size_t>(p.style_clip)].features));
    return PairJudgement{q, q};
  });
}

RowResult Protocol::still_pose_row() {
  return score("style pose held still", [&](const ClipPair& p) {
    const EvalClip& content = clips_[static_cast<std::size_t>(p.content_clip)];
    const Prediction q =
        classify(classifiers_, still_pose(clips_[static_cast<std::size_t>(p.style_clip)].features,
                                          content.features.cols()));
    return PairJudgement{q, q};
  });
}

RowResult Protocol::model_row(const std::string& name, Stylizer& stylizer,
                              const io::FeatureLayout& layout, const TransferOptions& options,
                              const std::function<void(Index, Index)>& on_progress) {
  std::map<int, Vector> style_codes;
  std::map<std::pair<int, int>, Prediction> done;  // a pair drawn in two trials is transferred once
  Index total = 0, count = 0;
  for (const auto& t : trials_) total += static_cast<Index>(t.size());
  return score(name, [&](const ClipPair& p) {
    const auto key = std::make_pair(p.content_clip, p.style_clip);
    auto it = done.find(key);
    if (it == done.end()) {
      auto code = style_codes.find(p.style_clip);
      if (code == style_codes.end())
        code = style_codes
                   .emplace(p.style_clip,
                            stylizer.style_code(
                                clips_[static_cast<std::size_t>(p.style_clip)].motion, options.hop))
                   .first;
      const Matrix out =
          transfer_output(stylizer, clips_[static_cast<std::size_t>(p.content_clip)].motion,
                          code->second, layout, options);
      it = done.emplace(key, classify(classifiers_, out)).first;
    }
    if (on_progress) on_progress(++count, total);
    return PairJudgement{it->second, it->second};
  });
}

}  // namespace nmd::eval
