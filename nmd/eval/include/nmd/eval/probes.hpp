// Linear probes of disentanglement (issue 13): a softmax regression trained on
// the codes of the training split's windows and scored on the evaluated
// split's, for style from the content code z_c and content from the style
// code z_s (what should not be there: near chance is disentangled), beside
// style from z_s and content from z_c (what should: the probe can read a
// label when it is there). Chance is the evaluated windows' majority share
// (what a probe that always answers the most common label scores) and 1/K.
// Dimensions: d code entries, N windows, K classes.
#pragma once

#include <string>
#include <vector>

#include "nmd/core/types.hpp"
#include "nmd/eval/protocol.hpp"
#include "nmd/transfer/stylizer.hpp"

namespace nmd::eval {

// p(k | x) = softmax(W ((x - mean) / scale) + b)_k.
struct SoftmaxProbe {
  MatrixD weight;               // K x d
  Eigen::VectorXd bias;         // K
  Eigen::VectorXd mean, scale;  // d: the training codes' per-entry mean and std (floored)
  int predict(const Eigen::VectorXd& x) const;
};

struct ProbeOptions {
  int iterations = 300;  // full-batch Adam steps
  double lr = 0.05;
  double l2 = 1e-4;  // on the weights, per sample (the loss is the mean cross-entropy)
};

// Minimises mean cross-entropy + l2/2 |W|^2 over the columns of x (d x N)
// with labels in [0, classes). Throws ValueError for an empty set or a label
// out of range.
SoftmaxProbe train_probe(const MatrixD& x, const std::vector<int>& labels, int classes,
                         const ProbeOptions& options = {});
double probe_accuracy(const SoftmaxProbe& probe, const MatrixD& x, const std::vector<int>& labels);
// The share of the most common label.
double majority_share(const std::vector<int>& labels, int classes);

// The codes of every window of a set of clips (windows every `hop` frames at
// 30 fps, as Stylizer::content_codes cuts them): z_c is the window's content
// code mu (its n segments stacked), z_s the style code of the window alone.
struct WindowCodes {
  MatrixD content, style;  // (n*C) x N, S x N
  std::vector<int> content_label, style_label;
};
WindowCodes window_codes(Stylizer& stylizer, const std::vector<EvalClip>& clips, Index hop);

struct ProbeResult {
  std::string name;   // "style from z_c", ...
  bool leak = false;  // true: the label should not be readable (disentanglement)
  double accuracy = 0, chance = 0, uniform = 0;
  Index train = 0, test = 0;  // windows
};
// The four probes, trained on `train` and scored on `test`.
std::vector<ProbeResult> latent_probes(const WindowCodes& train, const WindowCodes& test,
                                       int contents, int styles, const ProbeOptions& options = {});

}  // namespace nmd::eval
