// The rows of the CRA/SRA table on whole takes of one split, with the
// grounding metrics of every pair.
#include "nmd/eval/protocol.hpp"

#include <algorithm>
#include <cmath>

#include "nmd/core/error.hpp"
#include "nmd/eval/position_features.hpp"
#include "nmd/eval/train_classifier.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/features.hpp"
#include "nmd/io/kinematics.hpp"
#include "nmd/io/resample.hpp"

namespace nmd::eval {

std::vector<EvalClip> split_clips(const io::Dataset& dataset, io::Split split,
                                  const std::string& bvh_dir, bool with_motion) {
  const std::vector<int> groups = content_groups(dataset.contents());
  std::vector<EvalClip> out;
  for (int take : split_takes(dataset, split, false)) {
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
  if (out.empty())
    throw ValueError(cat("split_clips: the data set has no ", io::split_name(split), " takes"));
  return out;
}

std::vector<ClipLabel> clip_labels(const std::vector<EvalClip>& clips) {
  std::vector<ClipLabel> out;
  for (const EvalClip& c : clips) out.push_back(c.label);
  return out;
}

Prediction classify(ClassifierSet& classifiers, const Matrix& raw, const io::Motion* motion,
                    const io::Pose* pose) {
  Prediction p;
  p.content = classifiers.content->classify_clip(raw, classifiers.stats, classifiers.hop);
  p.style = classifiers.style->classify_clip(raw, classifiers.stats, classifiers.hop);
  p.style_dyn = classifiers.style_dyn->classify_clip(raw, classifiers.stats, classifiers.hop);
  if (classifiers.content_pos && motion != nullptr) {
    const Matrix x = pose != nullptr
                         ? position_features(*motion, *pose, classifiers.rotating_joints)
                         : position_features(*motion, classifiers.rotating_joints);
    p.content_pos =
        classifiers.content_pos->classify_clip(x, classifiers.pos_stats, classifiers.hop);
  }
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
  bool all_pos = true;  // every pair has a position prediction
  for (const std::vector<ClipPair>& trial : trials) {
    Confusion content(contents), style(styles), style_dyn(styles);
    Index own = 0, own_dyn = 0, pos = 0, both = 0;
    for (const ClipPair& p : trial) {
      PairJudgement j = judge(p);
      const int want_content = clips.at(static_cast<std::size_t>(p.content_clip)).content;
      const int want_style = clips.at(static_cast<std::size_t>(p.style_clip)).style;
      const int own_style = clips.at(static_cast<std::size_t>(p.content_clip)).style;
      content.add(want_content, j.content.content);
      style.add(want_style, j.style.style);
      style_dyn.add(want_style, j.style.style_dyn);
      own += j.style.style == own_style;
      own_dyn += j.style.style_dyn == own_style;
      all_pos = all_pos && j.content.content_pos >= 0;
      pos += j.content.content_pos == want_content;
      both += j.content.content_pos == want_content && j.content.content == want_content;
      r.pairs.push_back({static_cast<int>(&trial - trials.data()),
                         static_cast<int>(&p - trial.data()), p, std::move(j)});
    }
    r.cra.push_back(content.accuracy());
    r.sra.push_back(style.accuracy());
    r.sra_dyn.push_back(style_dyn.accuracy());
    const double n = trial.empty() ? 1.0 : static_cast<double>(trial.size());
    r.own_style.push_back(static_cast<double>(own) / n);
    r.own_style_dyn.push_back(static_cast<double>(own_dyn) / n);
    r.cra_pos.push_back(static_cast<double>(pos) / n);
    r.cra_both.push_back(static_cast<double>(both) / n);
    r.content_confusion.merge(content);
    r.style_confusion.merge(style);
    r.style_dyn_confusion.merge(style_dyn);
  }
  r.cra_stat = mean_std(r.cra);
  r.sra_stat = mean_std(r.sra);
  r.sra_dyn_stat = mean_std(r.sra_dyn);
  r.own_style_stat = mean_std(r.own_style);
  r.own_style_dyn_stat = mean_std(r.own_style_dyn);
  if (all_pos && !trials.empty()) {
    r.cra_pos_stat = mean_std(r.cra_pos);
    r.cra_both_stat = mean_std(r.cra_both);
  } else {
    r.cra_pos.clear();
    r.cra_both.clear();
  }
  return r;
}

namespace {

bool is_locomotion(const std::string& content) {
  return action_group(content) == "locomotion";
}

bool is_turn(const std::string& content) {
  return content.rfind("walk-turn-", 0) == 0;
}

// Mean of the finite values; NaN when there are none.
struct FiniteMean {
  double sum = 0;
  Index n = 0;
  void add(double v) {
    if (std::isfinite(v)) {
      sum += v;
      ++n;
    }
  }
  double value() const { return n ? sum / static_cast<double>(n) : std::nan(""); }
};

}  // namespace

GroundingSummary summarise_grounding(const std::vector<PairRecord>& pairs,
                                     const std::vector<ClipLabel>& clips,
                                     const std::vector<std::string>& contents) {
  const std::size_t m = grounding_metric_names().size();
  std::vector<FiniteMean> all(m), loco(m);
  FiniteMean side_abs, forward_abs, turn;
  GroundingSummary s;
  s.turn_error_max = std::nan("");
  for (const PairRecord& r : pairs) {
    if (!r.judgement.grounding) continue;
    const GroundingMetrics& g = *r.judgement.grounding;
    const std::string& content = contents.at(
        static_cast<std::size_t>(clips.at(static_cast<std::size_t>(r.pair.content_clip)).content));
    const std::vector<double> v = grounding_values(g);
    ++s.pairs;
    const bool walking = is_locomotion(content);
    if (walking) ++s.locomotion_pairs;
    for (std::size_t i = 0; i < m; ++i) {
      all[i].add(v[i]);
      if (walking) loco[i].add(v[i]);
    }
    side_abs.add(std::abs(g.lean_side));
    forward_abs.add(std::abs(g.lean_forward));
    if (is_turn(content) && std::isfinite(g.pelvis_turn_error)) {
      ++s.turn_pairs;
      turn.add(g.pelvis_turn_error);
      s.turn_error_max = std::isfinite(s.turn_error_max)
                             ? std::max(s.turn_error_max, g.pelvis_turn_error)
                             : g.pelvis_turn_error;
    }
  }
  for (std::size_t i = 0; i < m; ++i) {
    s.mean.push_back(all[i].value());
    s.locomotion.push_back(loco[i].value());
  }
  s.lean_side_abs = side_abs.value();
  s.lean_forward_abs = forward_abs.value();
  s.turn_error_mean = turn.value();
  return s;
}

CheckSummary summarise_checks(const std::vector<PairRecord>& pairs,
                              const std::vector<ClipLabel>& clips) {
  CheckSummary s;
  for (const PairRecord& r : pairs) {
    if (!r.judgement.checks || !r.judgement.checks->any()) continue;
    const CheckResults& c = *r.judgement.checks;
    ++s.pairs;
    for (std::size_t k = 0; k < static_cast<std::size_t>(kChecks); ++k)
      if (c.pass[k] >= 0) {
        ++s.applies[k];
        s.passed[k] += c.pass[k];
      }
    const bool checks = c.all();
    const bool judge = r.judgement.content.content ==
                       clips.at(static_cast<std::size_t>(r.pair.content_clip)).content;
    s.all_passed += checks;
    s.judge_and_checks += checks && judge;
    s.agree += checks == judge;
  }
  return s;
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
                       const io::FeatureLayout& layout, const TransferOptions& options,
                       io::Motion* motion) {
  io::Motion out = stylizer.transfer(content, style_code, options);
  Matrix features = io::motion_to_features(out, layout).cast<Scalar>();
  if (motion != nullptr) *motion = std::move(out);
  return features;
}

Protocol::Protocol(ClassifierSet& classifiers, const std::vector<EvalClip>& clips,
                   std::vector<std::vector<ClipPair>> trials)
    : classifiers_(classifiers),
      clips_(clips),
      labels_(clip_labels(clips)),
      trials_(std::move(trials)),
      motions_(!clips.empty() && std::all_of(clips.begin(), clips.end(), [](const EvalClip& c) {
        return c.motion.num_frames() > 0;
      })) {
  if (motions_) {
    try {  // the checks need hands; a skeleton without them still gets the other metrics
      find_hand_joints(clips.front().motion.skeleton);
      checks_ = true;
    } catch (const ValueError&) {
      checks_ = false;
    }
  }
}

const Prediction& Protocol::clip_prediction(int clip) {
  auto it = clip_cache_.find(clip);
  if (it == clip_cache_.end())
    it = clip_cache_
             .emplace(clip,
                      [&] {
                        const EvalClip& c = clips_.at(static_cast<std::size_t>(clip));
                        return classify(classifiers_, c.features, motions_ ? &c.motion : nullptr);
                      }())
             .first;
  return it->second;
}

RowResult Protocol::score(const std::string& name,
                          const std::function<PairJudgement(const ClipPair&)>& f) {
  RowResult r = score_row(name, trials_, labels_, static_cast<int>(classifiers_.contents.size()),
                          static_cast<int>(classifiers_.styles.size()), f);
  r.grounding = summarise_grounding(r.pairs, labels_, classifiers_.contents);
  r.checks = summarise_checks(r.pairs, labels_);
  return r;
}

bool Protocol::has_motions() const {
  return motions_;
}

Protocol::MotionReading Protocol::read_motion(const io::Motion& motion) const {
  // One forward kinematics for both readings.
  const io::Pose pose = io::forward_kinematics(motion);
  MotionReading r{grounding_track(motion, pose), std::nullopt};
  if (checks_) r.features = decisive_features(motion, pose, r.track, thresholds_);
  return r;
}

const Protocol::MotionReading& Protocol::clip_reading(int clip) {
  auto it = reading_cache_.find(clip);
  if (it == reading_cache_.end())
    it = reading_cache_.emplace(clip, read_motion(clips_.at(static_cast<std::size_t>(clip)).motion))
             .first;
  return it->second;
}

void Protocol::judge_output(const ClipPair& p, const MotionReading& output, PairJudgement& j) {
  if (!has_motions()) return;
  const MotionReading& content = clip_reading(p.content_clip);
  j.grounding = grounding_metrics(content.track, clip_reading(p.style_clip).track, output.track);
  if (content.features && output.features)
    j.checks = decisive_checks(classifiers_.contents.at(static_cast<std::size_t>(
                                   labels_.at(static_cast<std::size_t>(p.content_clip)).content)),
                               *content.features, *output.features, thresholds_);
}

void Protocol::judge_output(const ClipPair& p, const io::Motion& output, PairJudgement& j) {
  if (!has_motions()) return;
  judge_output(p, read_motion(output), j);
}

io::Motion Protocol::features_motion(const Matrix& features, const io::FeatureLayout& layout,
                                     const ClipPair& p) const {
  return io::features_to_motion(features.cast<double>(), layout,
                                clips_[static_cast<std::size_t>(p.content_clip)].motion);
}

RowResult Protocol::real_mocap() {
  return score("real mocap", [&](const ClipPair& p) {
    PairJudgement j{clip_prediction(p.content_clip), clip_prediction(p.style_clip), {}, {}};
    if (has_motions()) judge_output(p, clip_reading(p.content_clip), j);
    return j;
  });
}

RowResult Protocol::output_content_clip() {
  return score("output = content clip", [&](const ClipPair& p) {
    const Prediction& c = clip_prediction(p.content_clip);
    PairJudgement j{c, c, {}, {}};
    if (has_motions()) judge_output(p, clip_reading(p.content_clip), j);
    return j;
  });
}

RowResult Protocol::output_style_clip() {
  return score("output = style clip", [&](const ClipPair& p) {
    const Prediction& s = clip_prediction(p.style_clip);
    PairJudgement j{s, s, {}, {}};
    if (has_motions()) judge_output(p, clip_reading(p.style_clip), j);
    return j;
  });
}

PairJudgement Protocol::judge_features(const ClipPair& p, const Matrix& out,
                                       const io::FeatureLayout* layout) {
  if (layout == nullptr || !has_motions()) {
    const Prediction q = classify(classifiers_, out);
    return {q, q, {}, {}};
  }
  const io::Motion motion = features_motion(out, *layout, p);
  const Prediction q = classify(classifiers_, out, &motion);
  PairJudgement j{q, q, {}, {}};
  judge_output(p, motion, j);
  return j;
}

RowResult Protocol::posture_swap_row(const io::FeatureLayout* layout) {
  return score("posture swap", [&](const ClipPair& p) {
    const Matrix out = posture_swap(clips_[static_cast<std::size_t>(p.content_clip)].features,
                                    clips_[static_cast<std::size_t>(p.style_clip)].features);
    return judge_features(p, out, layout);
  });
}

RowResult Protocol::still_pose_row(const io::FeatureLayout* layout) {
  return score("style pose held still", [&](const ClipPair& p) {
    const EvalClip& content = clips_[static_cast<std::size_t>(p.content_clip)];
    const Matrix out = still_pose(clips_[static_cast<std::size_t>(p.style_clip)].features,
                                  content.features.cols());
    return judge_features(p, out, layout);
  });
}

RowResult Protocol::model_row(const std::string& name, Stylizer& stylizer,
                              const io::FeatureLayout& layout, const TransferOptions& options,
                              const std::function<void(Index, Index)>& on_progress) {
  std::map<int, Vector> style_codes;
  auto code_of = [&](int clip) -> const Vector& {
    auto code = style_codes.find(clip);
    if (code == style_codes.end())
      code = style_codes
                 .emplace(clip, stylizer.style_code(clips_[static_cast<std::size_t>(clip)].motion,
                                                    options.hop))
                 .first;
    return code->second;
  };
  // A pair drawn in two trials is transferred once. At strength 0 the blend
  // normalize((1 - 0) own + 0 style) is the content clip's own code exactly,
  // so there is one output per content clip (own_outputs, the code passed
  // being the content clip's own). Its reading is kept, not the pair's
  // judgement: the grounding metrics are read against each pair's style clip
  // (pace_style).
  const bool own_code = options.strength == 0.0;
  struct Output {
    Prediction prediction;
    MotionReading reading;
  };
  std::map<std::pair<int, int>, PairJudgement> done;
  std::map<int, Output> own_outputs;
  Index total = 0, count = 0;
  for (const auto& t : trials_) total += static_cast<Index>(t.size());
  auto transfer = [&](const ClipPair& p, io::Motion& motion) {
    const Matrix out = transfer_output(
        stylizer, clips_[static_cast<std::size_t>(p.content_clip)].motion,
        code_of(own_code ? p.content_clip : p.style_clip), layout, options, &motion);
    return classify(classifiers_, out, &motion);
  };
  RowResult row = score(name, [&](const ClipPair& p) {
    PairJudgement j;
    if (own_code) {
      auto it = own_outputs.find(p.content_clip);
      if (it == own_outputs.end()) {
        io::Motion motion;
        const Prediction q = transfer(p, motion);
        it = own_outputs.emplace(p.content_clip, Output{q, read_motion(motion)}).first;
      }
      j.content = j.style = it->second.prediction;
      judge_output(p, it->second.reading, j);
    } else {
      const auto key = std::make_pair(p.content_clip, p.style_clip);
      auto it = done.find(key);
      if (it == done.end()) {
        io::Motion motion;
        PairJudgement fresh;
        fresh.content = fresh.style = transfer(p, motion);
        judge_output(p, motion, fresh);
        it = done.emplace(key, std::move(fresh)).first;
      }
      j = it->second;
    }
    if (on_progress) on_progress(++count, total);
    return j;
  });
  row.strength = options.strength;
  return row;
}

}  // namespace nmd::eval
