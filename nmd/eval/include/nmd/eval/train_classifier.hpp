// Training of the evaluation's classifiers on windows of a data set: Adam on the
// cross-entropy of shuffled batches of training windows, gradient clipping, and
// selection of the epoch with the best validation accuracy. The windows are the
// data set's (its joint-rotation features) or the same windows of the takes'
// position features (the second content judge, position_features.hpp).
// Dimensions: D features, P position features, T window frames, B batch, K classes.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "nmd/eval/classifier.hpp"
#include "nmd/io/dataset.hpp"

namespace nmd::eval {

// Which label of a window a classifier predicts.
enum class Target : std::uint8_t { Content, Style };
const char* target_name(Target target);
// The label of window `id` of `dataset`.
int window_label(const io::Dataset& dataset, Index id, Target target);

// The input statistics of a data set: its own z-score mean and std (training
// split) and the within-window RMS of the given training windows, floored by
// the data set's std_floor.
InputStats input_stats(const io::Dataset& dataset, const std::vector<Index>& train_windows);

// Where a classifier's windows come from: window ids (the data set's) to raw
// D x (T*B) batches (step t of window b in column t*B + b) and to labels.
struct WindowSource {
  Index features = 0;  // D
  Index frames = 0;    // T
  Index classes = 0;   // K
  std::function<Matrix(const std::vector<Index>&)> batch;
  std::function<int(Index)> label;
};
// The data set's own features; borrows `dataset`.
WindowSource dataset_source(const io::Dataset& dataset, Target target);

// The position features (position_features.hpp) of every take of `dataset`, P x F
// each in Dataset::takes() order, from the BVH files in `bvh_dir` (the folder
// the data set was built from) at its frame rate; a mirrored take is its
// source's motion mirrored by io::mirror. `joints` names the judged joints.
std::vector<Matrix> position_takes(const io::Dataset& dataset, const std::string& bvh_dir,
                                   const std::vector<std::string>& joints);
// The data set's windows (same ids, takes and starts) cut from `takes`
// (position_takes); borrows both.
WindowSource position_source(const io::Dataset& dataset, const std::vector<Matrix>& takes,
                             Target target);
// Statistics of position features: mean and std (floored by the data set's
// std_floor) over every frame of the training takes (mirrors included, as the
// data set's own), the within-window RMS over `train_windows`.
InputStats position_stats(const io::Dataset& dataset, const std::vector<Matrix>& takes,
                          const std::vector<Index>& train_windows);

struct ClassifierTrainOptions {
  int epochs = 3;
  Index batch = 128;
  Index hidden = 96;
  double lr = 2e-3;
  double clip_norm = 1.0;
  std::uint64_t seed = 0;  // initialisation and batch order
  int threads = 2;
};

struct ClassifierEpoch {
  int epoch = 0;  // 0-based
  double loss = 0;
  double train_accuracy = 0;       // over the epoch's batches, as they were trained
  double validation_accuracy = 0;  // per window; -1 without validation windows
  double seconds = 0;
};

struct ClassifierProgress {
  int epoch = 0, epochs = 0;
  Index step = 0, steps = 0;  // step is 1-based once done
  double loss = 0;            // running mean over the epoch
  double accuracy = 0;        // running mean over the epoch
};

struct TrainedClassifier {
  std::unique_ptr<MotionClassifier> net;  // the parameters of the selected epoch
  int best_epoch = 0;
  double validation_accuracy = -1;
  std::vector<ClassifierEpoch> history;
};

// Trains classifier `name` of `target` labels with input `input` on the
// windows `train` and selects the epoch by its accuracy on `validation` (the
// last epoch when it is empty). Throws ValueError for no training windows.
TrainedClassifier train_classifier(
    const io::Dataset& dataset, const std::string& name, Target target, ClassifierInput input,
    const InputStats& stats, const std::vector<Index>& train, const std::vector<Index>& validation,
    const ClassifierTrainOptions& options,
    const std::function<void(const ClassifierProgress&)>& on_progress = {},
    const std::function<void(const ClassifierEpoch&)>& on_epoch = {});
// The same on the windows of any source.
TrainedClassifier train_classifier(
    const WindowSource& source, const std::string& name, ClassifierInput input,
    const InputStats& stats, const std::vector<Index>& train, const std::vector<Index>& validation,
    const ClassifierTrainOptions& options,
    const std::function<void(const ClassifierProgress&)>& on_progress = {},
    const std::function<void(const ClassifierEpoch&)>& on_epoch = {});

// Share of the windows `ids` whose argmax logit is their label (batches of 256).
double window_accuracy(MotionClassifier& net, const io::Dataset& dataset,
                       const std::vector<Index>& ids, Target target, const InputStats& stats);
double window_accuracy(MotionClassifier& net, const WindowSource& source,
                       const std::vector<Index>& ids, const InputStats& stats);

// The takes of one split (indices into dataset.takes()), originals only unless
// `with_mirrors`.
std::vector<int> split_takes(const io::Dataset& dataset, io::Split split, bool with_mirrors);
// The raw D x F features of a take.
Matrix take_features(const io::Dataset& dataset, int take);
// Share of the takes classified (whole clip: mean of the window logits every
// `hop` frames) as their label; -1 for no takes.
double take_accuracy(MotionClassifier& net, const io::Dataset& dataset,
                     const std::vector<int>& takes, Target target, const InputStats& stats,
                     Index hop = 8);

}  // namespace nmd::eval
