// The CRA/SRA protocol on whole test takes: the clips, the predictions of the
// three classifiers, the rows of the table (real mocap, the calibration rows
// "output = content clip" / "output = style clip", the posture swap, and one row
// per model) scored on the same pairs, trial by trial.
// Dimensions: D features (raw unit quaternions, 4 per rotating joint), F clip frames.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "nmd/eval/classifier_set.hpp"
#include "nmd/eval/metrics.hpp"
#include "nmd/eval/pairs.hpp"
#include "nmd/io/dataset.hpp"
#include "nmd/io/motion.hpp"
#include "nmd/transfer/stylizer.hpp"

namespace nmd::eval {

// A whole test take, original (not mirrored), at 30 fps.
struct EvalClip {
  int take = 0;  // index into Dataset::takes()
  std::string name;
  ClipLabel label;
  Matrix features;    // D x F raw features (the data set's)
  io::Motion motion;  // the BVH file at 30 fps (for transfers and figures)
};

// The original test takes of a data set, read from `bvh_dir` (the folder the
// data set was built from); `with_motion` false leaves the motions empty.
std::vector<EvalClip> test_clips(const io::Dataset& dataset, const std::string& bvh_dir,
                                 bool with_motion = true);

// The labels of a set of clips, for the sampler.
std::vector<ClipLabel> clip_labels(const std::vector<EvalClip>& clips);

// What the three classifiers say of one clip.
struct Prediction {
  int content = 0;
  int style = 0;
  int style_dyn = 0;
};
Prediction classify(ClassifierSet& classifiers, const Matrix& raw);

// What a row's output is judged by for one pair: `content` is the prediction of
// what the content classifier reads, `style` of what the style classifiers read
// (the same output for every row but "real mocap", which judges the content
// clip for content and the style clip for style).
struct PairJudgement {
  Prediction content;
  Prediction style;
};

struct RowResult {
  std::string name;
  std::vector<double> cra, sra, sra_dyn;  // one per trial
  MeanStd cra_stat, sra_stat, sra_dyn_stat;
  // Pooled over the trials: true label of the pair (content clip's content,
  // style clip's style) x predicted.
  Confusion content_confusion, style_confusion, style_dyn_confusion;
};

// Scores one row: CRA = share of pairs whose content prediction is the content
// clip's content, SRA (SRA-dyn) = share whose style (style-dyn) prediction is
// the style clip's style.
RowResult score_row(const std::string& name, const std::vector<std::vector<ClipPair>>& trials,
                    const std::vector<ClipLabel>& clips, int contents, int styles,
                    const std::function<PairJudgement(const ClipPair&)>& judge);

// The content clip with the style clip's posture: per channel, its mean over
// time replaced by the style clip's mean (x - mean(x) + mean(style)), then
// every joint's quaternion re-normalised. Raw D x F features in and out.
Matrix posture_swap(const Matrix& content, const Matrix& style);

// The style clip's mean pose (each joint's quaternion re-normalised) held still
// for `frames` frames: the output of a model that transfers posture and no
// movement at all. Its dynamics input is zero, so the style-dyn classifier
// gives it one fixed class whatever the pose: the SRA-dyn that a static output
// earns by that bias alone.
Matrix still_pose(const Matrix& style, Index frames);

// The model's output for a pair as a reader of `nmd transfer`'s BVH file sees
// it: Stylizer::transfer of the content motion with the style clip's code, then
// the motion's features in `layout` (sign-continuous quaternions, raw).
Matrix transfer_output(Stylizer& stylizer, const io::Motion& content, const Vector& style_code,
                       const io::FeatureLayout& layout, const TransferOptions& options);

// The calibration and model rows of the table, on the same trials.
class Protocol {
 public:
  // Borrows everything; clips must hold their motions for model rows.
  Protocol(ClassifierSet& classifiers, const std::vector<EvalClip>& clips,
           std::vector<std::vector<ClipPair>> trials);

  RowResult real_mocap();
  RowResult output_content_clip();
  RowResult output_style_clip();
  RowResult posture_swap_row();
  RowResult still_pose_row();  // the style clip's mean pose for the content clip's length
  // One model (its stylizer and the layout of the classifiers' features).
  RowResult model_row(const std::string& name, Stylizer& stylizer, const io::FeatureLayout& layout,
                      const TransferOptions& options,
                      const std::function<void(Index done, Index total)>& on_progress = {});

  const std::vector<std::vector<ClipPair>>& trials() const { return trials_; }

 private:
  const Prediction& clip_prediction(int clip);  // cached
  RowResult score(const std::string& name, const std::function<PairJudgement(const ClipPair&)>& f);

  ClassifierSet& classifiers_;
  const std::vector<EvalClip>& clips_;
  std::vector<ClipLabel> labels_;
  std::vector<std::vector<ClipPair>> trials_;
  std::map<int, Prediction> clip_cache_;
};

}  // namespace nmd::eval
