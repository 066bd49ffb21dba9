// The window classifier (GRU, time-averaged hidden states, Linear) and the
// preparation of its inputs from raw features.
#include "nmd/eval/classifier.hpp"

#include "nmd/autograd/ops.hpp"
#include "nmd/core/error.hpp"

namespace nmd::eval {

const char* input_name(ClassifierInput input) {
  return input == ClassifierInput::Posture ? "posture" : "dynamics";
}

ClassifierInput parse_input(const std::string& name) {
  if (name == "posture") return ClassifierInput::Posture;
  if (name == "dynamics") return ClassifierInput::Dynamics;
  throw ValueError(cat("classifier input '", name, "': expected posture or dynamics"));
}

Matrix prepare_input(const Matrix& raw, Index batch, ClassifierInput input,
                     const InputStats& stats) {
  const Index d = raw.rows();
  if (batch < 1 || raw.cols() % batch != 0)
    throw ShapeError(cat("prepare_input: ", shape_str(raw), " is not D x (T*", batch, ")"));
  if (stats.mean.size() != d || stats.stddev.size() != d || stats.dyn_std.size() != d)
    throw ShapeError(
        cat("prepare_input: statistics of ", stats.mean.size(), " channels for ", d, " features"));
  const Index t = raw.cols() / batch;
  Matrix out(d, raw.cols());
  if (input == ClassifierInput::Posture) {
    for (Index c = 0; c < raw.cols(); ++c)
      out.col(c) = ((raw.col(c) - stats.mean).array() / stats.stddev.array()).matrix();
    return out;
  }
  for (Index b = 0; b < batch; ++b) {
    Vector window_mean = Vector::Zero(d);
    for (Index k = 0; k < t; ++k) window_mean += raw.col(k * batch + b);
    window_mean /= static_cast<Scalar>(t);
    for (Index k = 0; k < t; ++k)
      out.col(k * batch + b) =
          ((raw.col(k * batch + b) - window_mean).array() / stats.dyn_std.array()).matrix();
  }
  return out;
}

Matrix clip_windows(const Matrix& clip, Index frames_per_window, Index hop, Index* count) {
  const Index t = frames_per_window, f = clip.cols();
  if (f < t)
    throw ValueError(cat("classify: a clip of ", f, " frames, shorter than a window of ", t));
  if (hop < 1) throw ValueError(cat("classify: window hop ", hop, " below 1"));
  const Index w = (f - t) / hop + 1;
  Matrix x(clip.rows(), t * w);  // step k of window i in column k*W + i
  for (Index i = 0; i < w; ++i)
    for (Index k = 0; k < t; ++k) x.col(k * w + i) = clip.col(i * hop + k);
  if (count != nullptr) *count = w;
  return x;
}

MotionClassifier::MotionClassifier(const std::string& name, const ClassifierConfig& config,
                                   std::uint64_t seed)
    : name_(name),
      config_(config),
      rng_(seed),
      gru_(name + ".gru", config.features, config.hidden, rng_),
      out_(name + ".out", config.hidden, config.classes, rng_) {
  if (config.features < 1 || config.frames < 1 || config.hidden < 1 || config.classes < 2)
    throw ValueError(cat("classifier ", name, ": D = ", config.features, ", T = ", config.frames,
                         ", H = ", config.hidden, ", K = ", config.classes,
                         " (need positive sizes and at least two classes)"));
}

ag::Var MotionClassifier::logits(ag::Tape& tape, const Matrix& prepared, Index batch) {
  const Index t = config_.frames;
  if (prepared.rows() != config_.features || prepared.cols() != t * batch)
    throw ShapeError(cat("classifier ", name_, ": input ", shape_str(prepared), ", expected ",
                         config_.features, "x", t * batch));
  const ag::Var x = tape.constant(prepared);
  const ag::Var y = gru_.forward(x, batch).y;  // H x (T*B)
  // The mean of the hidden states over the T steps: every frame counts the
  // same, and the gradient reaches every step directly.
  ag::Var pooled = ag::slice_cols(y, 0, batch);
  for (Index k = 1; k < t; ++k) pooled = ag::add(pooled, ag::slice_cols(y, k * batch, batch));
  pooled = ag::scale(pooled, Scalar(1) / static_cast<Scalar>(t));  // H x B
  return out_.forward(pooled);                                     // K x B
}

Matrix MotionClassifier::window_logits(const Matrix& raw, Index batch, const InputStats& stats) {
  const Matrix prepared = prepare_input(raw, batch, config_.input, stats);
  tape_.clear();
  ag::NoGradGuard no_grad(tape_);
  return logits(tape_, prepared, batch).value();
}

Vector MotionClassifier::clip_logits(const Matrix& clip, const InputStats& stats, Index hop) {
  Index w = 0;
  const Matrix x = clip_windows(clip, config_.frames, hop, &w);
  return window_logits(x, w, stats).rowwise().mean();
}

int MotionClassifier::classify_clip(const Matrix& clip, const InputStats& stats, Index hop) {
  return argmax(clip_logits(clip, stats, hop));
}

std::vector<ag::Param*> MotionClassifier::params() {
  std::vector<ag::Param*> p = gru_.params();
  for (ag::Param* q : out_.params()) p.push_back(q);
  return p;
}

void MotionClassifier::set_num_threads(int n) {
  gru_.set_num_threads(n);
  out_.set_num_threads(n);
}

int argmax(const Vector& v) {
  if (v.size() == 0) throw ValueError("argmax of an empty vector");
  Index best = 0;
  for (Index i = 1; i < v.size(); ++i)
    if (v(i) > v(best)) best = i;
  return static_cast<int>(best);
}

}  // namespace nmd::eval
