// The CRA/SRA protocol on whole takes of one split (validation to screen
// choices, test once for the shipped model): the clips, the predictions of the
// three classifiers, the rows of the table (real mocap, the calibration rows
// "output = content clip" / "output = style clip", the posture swap, and one row
// per model) scored on the same pairs, trial by trial, with the grounding
// metrics of every pair whose output is a motion.
// Dimensions: D features (raw unit quaternions, 4 per rotating joint), F clip frames.
#pragma once

#include <array>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "nmd/eval/classifier_set.hpp"
#include "nmd/eval/decisive.hpp"
#include "nmd/eval/grounding.hpp"
#include "nmd/eval/metrics.hpp"
#include "nmd/eval/pairs.hpp"
#include "nmd/io/dataset.hpp"
#include "nmd/io/motion.hpp"
#include "nmd/transfer/stylizer.hpp"

namespace nmd::eval {

// A whole take of the evaluated split, original (not mirrored), at 30 fps.
struct EvalClip {
  int take = 0;  // index into Dataset::takes()
  std::string name;
  ClipLabel label;
  Matrix features;    // D x F raw features (the data set's)
  io::Motion motion;  // the BVH file at 30 fps (for transfers and figures)
};

// The original takes of one split of a data set, read from `bvh_dir` (the
// folder the data set was built from); `with_motion` false leaves the motions
// empty. Throws ValueError when the split has no takes.
std::vector<EvalClip> split_clips(const io::Dataset& dataset, io::Split split,
                                  const std::string& bvh_dir, bool with_motion = true);

// The labels of a set of clips, for the sampler.
std::vector<ClipLabel> clip_labels(const std::vector<EvalClip>& clips);

// What the classifiers say of one clip; content_pos is the second content
// judge's (position features), -1 when the set has no such judge or no motion
// was given.
struct Prediction {
  int content = 0;
  int style = 0;
  int style_dyn = 0;
  int content_pos = -1;
};
// `motion` (the clip as a motion, the same frames as `raw`) feeds the position
// judge; `pose`, its forward kinematics when already computed.
Prediction classify(ClassifierSet& classifiers, const Matrix& raw,
                    const io::Motion* motion = nullptr, const io::Pose* pose = nullptr);

// What a row's output is judged by for one pair: `content` is the prediction of
// what the content classifier reads, `style` of what the style classifiers read
// (the same output for every row but "real mocap", which judges the content
// clip for content and the style clip for style).
// `grounding` and `checks` (the decisive-feature checks of the output for the
// content clip's label) are set when the row's output is a motion and the
// clips hold theirs.
struct PairJudgement {
  Prediction content;
  Prediction style;
  std::optional<GroundingMetrics> grounding;
  std::optional<CheckResults> checks;
};

// One pair of one trial as a row judged it (the lines of pairs.csv).
struct PairRecord {
  int trial = 0;  // from 0
  int index = 0;  // position in the trial, from 0
  ClipPair pair;
  PairJudgement judgement;
};

// The grounding metrics of a row averaged over its pairs (every trial's pairs
// pooled; NaN values, a metric undefined for a pair, left out of its mean).
struct GroundingSummary {
  Index pairs = 0;                                 // pairs with metrics (0: the row has none)
  std::vector<double> mean;                        // grounding_metric_names() order
  Index locomotion_pairs = 0;                      // content clip walk, run or walk-turn-*
  std::vector<double> locomotion;                  // the means over those pairs
  double lean_side_abs = 0, lean_forward_abs = 0;  // mean |lean| over the pairs
  Index turn_pairs = 0;                            // content clip walk-turn-*
  double turn_error_mean = 0, turn_error_max = 0;  // pelvis_turn_error over those
};
// `contents` names the content ids of `clips`.
GroundingSummary summarise_grounding(const std::vector<PairRecord>& pairs,
                                     const std::vector<ClipLabel>& clips,
                                     const std::vector<std::string>& contents);

// The decisive-feature checks of a row, pooled over every trial's pairs.
struct CheckSummary {
  Index pairs = 0;                                 // pairs with checks (0: the row has none)
  std::array<Index, kChecks> applies{}, passed{};  // per check: pairs it applies to, passes
  Index all_passed = 0;                            // pairs whose every applicable check passes
  Index judge_and_checks = 0;  // ... and the content classifier gives the content clip's content
  Index agree = 0;  // the classifier and the checks say the same (both right or both wrong)
};
CheckSummary summarise_checks(const std::vector<PairRecord>& pairs,
                              const std::vector<ClipLabel>& clips);

struct RowResult {
  std::string name;
  std::vector<double> cra, sra, sra_dyn;  // one per trial
  // The second content judge (positions): CRA-2, and CRA both = both judges
  // give the content clip's content; one per trial, empty when some pair of
  // the row has no position prediction (no judge, or an output without motion).
  std::vector<double> cra_pos, cra_both;
  MeanStd cra_pos_stat, cra_both_stat;
  bool has_cra_pos() const { return !cra_pos.empty(); }
  // Own style: the share of pairs whose output the style (style-dyn)
  // classifier gives the content clip's own style, one per trial.
  std::vector<double> own_style, own_style_dyn;
  MeanStd cra_stat, sra_stat, sra_dyn_stat, own_style_stat, own_style_dyn_stat;
  // Pooled over the trials: true label of the pair (content clip's content,
  // style clip's style) x predicted.
  Confusion content_confusion, style_confusion, style_dyn_confusion;
  std::vector<PairRecord> pairs;  // every trial's pairs, in order
  GroundingSummary grounding;     // filled by Protocol
  CheckSummary checks;            // filled by Protocol
  double strength = -1;           // a model row's style strength (-1: not a model row)
};

// Scores one row: CRA = share of pairs whose content prediction is the content
// clip's content (CRA-2 the same for content_pos, CRA both for both), SRA (SRA-dyn) = share whose
// style (style-dyn) prediction is the style clip's style, own style (own style-dyn) = share whose
// style (style-dyn) prediction is the content clip's style.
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
// the motion's features in `layout` (sign-continuous quaternions, raw). The
// motion itself goes to `motion` when given.
Matrix transfer_output(Stylizer& stylizer, const io::Motion& content, const Vector& style_code,
                       const io::FeatureLayout& layout, const TransferOptions& options,
                       io::Motion* motion = nullptr);

// The calibration and model rows of the table, on the same trials.
class Protocol {
 public:
  // Borrows everything; clips must hold their motions for model rows.
  Protocol(ClassifierSet& classifiers, const std::vector<EvalClip>& clips,
           std::vector<std::vector<ClipPair>> trials);

  // The grounding output of the calibration rows: real mocap and output =
  // content clip, the content clip's motion; output = style clip, the style
  // clip's. The posture swap and the still pose have motions only with a
  // `layout` (their features on the content clip's root trajectory,
  // io::features_to_motion).
  RowResult real_mocap();
  RowResult output_content_clip();
  RowResult output_style_clip();
  RowResult posture_swap_row(const io::FeatureLayout* layout = nullptr);
  // The style clip's mean pose for the content clip's length.
  RowResult still_pose_row(const io::FeatureLayout* layout = nullptr);
  // One model (its stylizer and the layout of the classifiers' features) at
  // options.strength. At strength 0 (the self-reconstruction: every content
  // clip decoded with its own style code) the output does not depend on the
  // style clip, so each content clip is transferred once.
  RowResult model_row(const std::string& name, Stylizer& stylizer, const io::FeatureLayout& layout,
                      const TransferOptions& options,
                      const std::function<void(Index done, Index total)>& on_progress = {});

  const std::vector<std::vector<ClipPair>>& trials() const { return trials_; }
  // False when the clips' skeleton has no hand joints the checks can find
  // (the rows then carry no checks).
  bool has_checks() const { return checks_; }
  const CheckThresholds& check_thresholds() const { return thresholds_; }

 private:
  const Prediction& clip_prediction(int clip);  // cached
  bool has_motions() const;
  // A motion as the metrics read it: its grounding track and decisive features.
  struct MotionReading {
    GroundingTrack track;
    std::optional<DecisiveFeatures> features;  // none without hand joints
  };
  MotionReading read_motion(const io::Motion& motion) const;
  const MotionReading& clip_reading(int clip);  // cached
  // The grounding metrics and checks of an output read as `output`, none
  // when the clips have no motions.
  void judge_output(const ClipPair& p, const MotionReading& output, PairJudgement& j);
  void judge_output(const ClipPair& p, const io::Motion& output, PairJudgement& j);
  // The judgement of a feature-only output (posture swap, still pose): its
  // motion on the content clip's root trajectory, when `layout` is given and
  // the clips hold motions, feeds the position judge and the metrics.
  PairJudgement judge_features(const ClipPair& p, const Matrix& out,
                               const io::FeatureLayout* layout);
  // A raw feature matrix as a motion on the content clip's root trajectory.
  io::Motion features_motion(const Matrix& features, const io::FeatureLayout& layout,
                             const ClipPair& p) const;
  RowResult score(const std::string& name, const std::function<PairJudgement(const ClipPair&)>& f);

  ClassifierSet& classifiers_;
  const std::vector<EvalClip>& clips_;
  std::vector<ClipLabel> labels_;
  std::vector<std::vector<ClipPair>> trials_;
  std::map<int, Prediction> clip_cache_;
  std::map<int, MotionReading> reading_cache_;
  bool motions_ = false;  // every clip holds its motion: the grounding metrics can be read
  bool checks_ = false;   // ... and has hand joints: the decisive-feature checks can be read
  CheckThresholds thresholds_;
};

}  // namespace nmd::eval
