// The motion classifiers of the evaluation: a GRU over a window of T frames whose
// hidden states are averaged over time, then Linear -> logits, one per label
// (content, style, or style from the dynamics alone); whole clips are classified
// by the mean of their window logits.
// Dimensions: D features, T window frames, B batch, H hidden, K classes, F clip frames.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "nmd/autograd/tape.hpp"
#include "nmd/core/random.hpp"
#include "nmd/layers/gru.hpp"
#include "nmd/layers/linear.hpp"

namespace nmd::eval {

// What a classifier sees of a window.
enum class ClassifierInput : std::uint8_t {
  Posture,   // the z-scored features: posture and movement
  Dynamics,  // each channel minus its mean over the window, over its within-window std
};
const char* input_name(ClassifierInput input);
// "posture" / "dynamics"; throws ValueError otherwise.
ClassifierInput parse_input(const std::string& name);

// Per-channel statistics of the training split that turn raw features (unit
// quaternions) into a classifier's input.
struct InputStats {
  Vector mean;     // D: mean of every training frame (the data set's z-score mean)
  Vector stddev;   // D: its standard deviation, floored
  Vector dyn_std;  // D: RMS of (frame - its window's mean) over the training windows, floored
};

// Raw windows D x (T*B) (step t of window b in column t*B + b) -> the input of
// a classifier, same layout. Posture: (x - mean) / stddev. Dynamics:
// (x - mean over the window's T frames) / dyn_std.
Matrix prepare_input(const Matrix& raw, Index batch, ClassifierInput input,
                     const InputStats& stats);

// Raw clip D x F -> its windows D x (T*W), starting every `hop` frames with
// start + T <= F (W >= 1); throws ValueError when F < T.
Matrix clip_windows(const Matrix& clip, Index frames_per_window, Index hop, Index* count);

struct ClassifierConfig {
  Index features = 84;  // D
  Index frames = 32;    // T
  Index hidden = 96;    // H
  Index classes = 10;   // K
  ClassifierInput input = ClassifierInput::Posture;
};

class MotionClassifier {
 public:
  // Parameters named "<name>.gru.*" and "<name>.out.*", initialised as PyTorch
  // does from a generator seeded with `seed`.
  MotionClassifier(const std::string& name, const ClassifierConfig& config, std::uint64_t seed);
  MotionClassifier(const MotionClassifier&) = delete;
  MotionClassifier& operator=(const MotionClassifier&) = delete;

  // Prepared input D x (T*B) -> logits K x B on `tape` (differentiable).
  ag::Var logits(ag::Tape& tape, const Matrix& prepared, Index batch);
  // Raw windows D x (T*B) -> logits K x B, without gradients.
  Matrix window_logits(const Matrix& raw, Index batch, const InputStats& stats);
  // Raw clip D x F (F >= T) -> the mean of its window logits (windows every hop frames), K.
  Vector clip_logits(const Matrix& clip, const InputStats& stats, Index hop = 8);
  // The argmax of clip_logits.
  int classify_clip(const Matrix& clip, const InputStats& stats, Index hop = 8);

  std::vector<ag::Param*> params();
  void set_num_threads(int n);
  const std::string& name() const { return name_; }
  const ClassifierConfig& config() const { return config_; }

 private:
  std::string name_;
  ClassifierConfig config_;
  Rng rng_;  // only for the initialisation; declared before the layers it feeds
  layers::GRU gru_;
  layers::Linear out_;
  ag::Tape tape_;  // for the no-grad predictions
};

// The index of the largest entry (the first of ties).
int argmax(const Vector& v);

}  // namespace nmd::eval
