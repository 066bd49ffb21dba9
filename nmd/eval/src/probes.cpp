// Linear probes: softmax regression by full-batch Adam on standardised codes.
#include "nmd/eval/probes.hpp"

#include <algorithm>
#include <cmath>

#include "nmd/core/error.hpp"

namespace nmd::eval {
namespace {

void check_labels(const MatrixD& x, const std::vector<int>& labels, int classes, const char* what) {
  if (x.cols() == 0 || static_cast<std::size_t>(x.cols()) != labels.size())
    throw ValueError(cat(what, ": ", x.cols(), " codes and ", labels.size(), " labels"));
  for (int l : labels)
    if (l < 0 || l >= classes)
      throw ValueError(cat(what, ": label ", l, " out of [0, ", classes, ")"));
}

}  // namespace

int SoftmaxProbe::predict(const Eigen::VectorXd& x) const {
  const Eigen::VectorXd z = weight * ((x - mean).cwiseQuotient(scale)) + bias;
  Eigen::Index k = 0;
  z.maxCoeff(&k);
  return static_cast<int>(k);
}

SoftmaxProbe train_probe(const MatrixD& x, const std::vector<int>& labels, int classes,
                         const ProbeOptions& o) {
  check_labels(x, labels, classes, "train_probe");
  const Index d = x.rows(), n = x.cols(), k = classes;
  SoftmaxProbe p;
  p.mean = x.rowwise().mean();
  const MatrixD centred = x.colwise() - p.mean;
  // Per-entry std, floored so that a constant entry is not divided by zero.
  p.scale =
      (centred.array().square().rowwise().sum() / static_cast<double>(n)).sqrt().max(1e-8).matrix();
  const MatrixD xs = p.scale.cwiseInverse().asDiagonal() * centred;
  MatrixD y = MatrixD::Zero(k, n);
  for (Index i = 0; i < n; ++i) y(labels[static_cast<std::size_t>(i)], i) = 1;
  p.weight = MatrixD::Zero(k, d);
  p.bias = Eigen::VectorXd::Zero(k);
  // Adam (beta1 0.9, beta2 0.999) on the mean cross-entropy, whose gradient is
  // dL/dZ = (softmax(Z) - Y) / N, so dW = dZ Xs^T + l2 W and db = dZ 1.
  MatrixD mw = MatrixD::Zero(k, d), vw = MatrixD::Zero(k, d);
  Eigen::VectorXd mb = Eigen::VectorXd::Zero(k), vb = Eigen::VectorXd::Zero(k);
  const double b1 = 0.9, b2 = 0.999, eps = 1e-8;
  for (int it = 1; it <= o.iterations; ++it) {
    MatrixD z = (p.weight * xs).colwise() + p.bias;
    for (Index i = 0; i < n; ++i) {  // softmax per column, shifted by its max
      z.col(i).array() -= z.col(i).maxCoeff();
      z.col(i) = z.col(i).array().exp().matrix();
      z.col(i) /= z.col(i).sum();
    }
    const MatrixD g = (z - y) / static_cast<double>(n);
    const MatrixD gw = g * xs.transpose() + o.l2 * p.weight;
    const Eigen::VectorXd gb = g.rowwise().sum();
    mw = b1 * mw + (1 - b1) * gw;
    vw = b2 * vw + (1 - b2) * gw.cwiseProduct(gw);
    mb = b1 * mb + (1 - b1) * gb;
    vb = b2 * vb + (1 - b2) * gb.cwiseProduct(gb);
    const double c1 = 1 - std::pow(b1, it), c2 = 1 - std::pow(b2, it);
    p.weight.array() -= o.lr * (mw.array() / c1) / ((vw.array() / c2).sqrt() + eps);
    p.bias.array() -= o.lr * (mb.array() / c1) / ((vb.array() / c2).sqrt() + eps);
  }
  return p;
}

double probe_accuracy(const SoftmaxProbe& probe, const MatrixD& x, const std::vector<int>& labels) {
  if (x.cols() == 0 || static_cast<std::size_t>(x.cols()) != labels.size())
    throw ValueError(cat("probe_accuracy: ", x.cols(), " codes and ", labels.size(), " labels"));
  Index right = 0;
  for (Index i = 0; i < x.cols(); ++i)
    right += probe.predict(x.col(i)) == labels[static_cast<std::size_t>(i)];
  return static_cast<double>(right) / static_cast<double>(x.cols());
}

double majority_share(const std::vector<int>& labels, int classes) {
  if (labels.empty()) throw ValueError("majority_share: no labels");
  std::vector<Index> count(static_cast<std::size_t>(classes), 0);
  for (int l : labels) ++count.at(static_cast<std::size_t>(l));
  return static_cast<double>(*std::max_element(count.begin(), count.end())) /
         static_cast<double>(labels.size());
}

WindowCodes window_codes(Stylizer& stylizer, const std::vector<EvalClip>& clips, Index hop) {
  const Index t = stylizer.model().weights.config().frames;
  std::vector<Eigen::VectorXd> content, style;
  WindowCodes w;
  for (const EvalClip& clip : clips) {
    std::vector<Index> starts;
    const Matrix zc = stylizer.content_codes(clip.motion, hop, &starts, clip.name);
    const io::Motion clip30 = at_model_rate(clip.motion);
    for (std::size_t k = 0; k < starts.size(); ++k) {
      // The window alone as a clip (a clip shorter than T is its own window).
      io::Motion window = clip30;
      const Index start = std::min(starts[k], std::max<Index>(0, clip30.num_frames() - t));
      const Index frames = std::min(t, clip30.num_frames());
      window.values = clip30.values.middleRows(start, frames);
      content.push_back(zc.col(static_cast<Index>(k)).cast<double>());
      style.push_back(stylizer.style_code(window, hop, clip.name).cast<double>());
      w.content_label.push_back(clip.label.content);
      w.style_label.push_back(clip.label.style);
    }
  }
  if (content.empty()) throw ValueError("window_codes: no clips");
  w.content.resize(content.front().size(), static_cast<Index>(content.size()));
  w.style.resize(style.front().size(), static_cast<Index>(style.size()));
  for (std::size_t i = 0; i < content.size(); ++i) {
    w.content.col(static_cast<Index>(i)) = content[i];
    w.style.col(static_cast<Index>(i)) = style[i];
  }
  return w;
}

std::vector<ProbeResult> latent_probes(const WindowCodes& train, const WindowCodes& test,
                                       int contents, int styles, const ProbeOptions& o) {
  struct Spec {
    const char* name;
    bool leak;
    const MatrixD WindowCodes::*codes;
    const std::vector<int> WindowCodes::*labels;
    int classes;
  };
  const Spec specs[] = {
      {"style from z_c", true, &WindowCodes::content, &WindowCodes::style_label, styles},
      {"content from z_s", true, &WindowCodes::style, &WindowCodes::content_label, contents},
      {"style from z_s", false, &WindowCodes::style, &WindowCodes::style_label, styles},
      {"content from z_c", false, &WindowCodes::content, &WindowCodes::content_label, contents}};
  std::vector<ProbeResult> out;
  for (const Spec& s : specs) {
    const SoftmaxProbe p = train_probe(train.*s.codes, train.*s.labels, s.classes, o);
    ProbeResult r;
    r.name = s.name;
    r.leak = s.leak;
    r.accuracy = probe_accuracy(p, test.*s.codes, test.*s.labels);
    r.chance = majority_share(test.*s.labels, s.classes);
    r.uniform = 1.0 / s.classes;
    r.train = (train.*s.codes).cols();
    r.test = (test.*s.codes).cols();
    out.push_back(r);
  }
  return out;
}

}  // namespace nmd::eval
