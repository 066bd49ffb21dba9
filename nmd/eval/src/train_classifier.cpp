// The training loop of the evaluation's classifiers.
#include "nmd/eval/train_classifier.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "nmd/autograd/ops.hpp"
#include "nmd/autograd/optim.hpp"
#include "nmd/core/error.hpp"

namespace nmd::eval {
namespace {

std::vector<int> labels_of(const io::Dataset& dataset, const std::vector<Index>& ids,
                           Target target) {
  std::vector<int> out;
  out.reserve(ids.size());
  for (Index id : ids) out.push_back(window_label(dataset, id, target));
  return out;
}

Index correct(const Matrix& logits, const std::vector<int>& labels) {
  Index n = 0;
  for (Index b = 0; b < logits.cols(); ++b)
    if (argmax(logits.col(b)) == labels[static_cast<std::size_t>(b)]) ++n;
  return n;
}

}  // namespace

const char* target_name(Target target) {
  return target == Target::Content ? "content" : "style";
}

int window_label(const io::Dataset& dataset, Index id, Target target) {
  const io::WindowLabel l = dataset.label(id);
  return target == Target::Content ? l.content : l.style;
}

InputStats input_stats(const io::Dataset& dataset, const std::vector<Index>& train_windows) {
  if (train_windows.empty()) throw ValueError("input_stats: no training windows");
  InputStats s;
  s.mean = dataset.mean();
  s.stddev = dataset.stddev();
  const Index d = dataset.dim(), t = dataset.window_length();
  Eigen::VectorXd sum_sq = Eigen::VectorXd::Zero(d);
  for (Index id : train_windows) {
    const Matrix w = dataset.window(id, false);  // D x T, raw
    const Eigen::MatrixXd x = w.cast<double>();
    const Eigen::VectorXd m = x.rowwise().mean();
    sum_sq += (x.colwise() - m).array().square().rowwise().sum().matrix();
  }
  const double n = static_cast<double>(train_windows.size()) * static_cast<double>(t);
  const double floor = dataset.options().std_floor;
  s.dyn_std = (sum_sq / n).array().sqrt().max(floor).matrix().cast<Scalar>();
  return s;
}

double window_accuracy(MotionClassifier& net, const io::Dataset& dataset,
                       const std::vector<Index>& ids, Target target, const InputStats& stats) {
  if (ids.empty()) return -1;
  constexpr std::size_t kBatch = 256;
  Index hits = 0;
  for (std::size_t first = 0; first < ids.size(); first += kBatch) {
    const std::size_t last = std::min(ids.size(), first + kBatch);
    const std::vector<Index> chunk(ids.begin() + static_cast<std::ptrdiff_t>(first),
                                   ids.begin() + static_cast<std::ptrdiff_t>(last));
    const Index b = static_cast<Index>(chunk.size());
    const Matrix logits = net.window_logits(dataset.batch(chunk, false), b, stats);
    hits += correct(logits, labels_of(dataset, chunk, target));
  }
  return static_cast<double>(hits) / static_cast<double>(ids.size());
}

std::vector<int> split_takes(const io::Dataset& dataset, io::Split split, bool with_mirrors) {
  std::vector<int> out;
  for (std::size_t i = 0; i < dataset.takes().size(); ++i) {
    const io::DatasetTake& t = dataset.takes()[i];
    if (t.split == split && (with_mirrors || !t.mirrored)) out.push_back(static_cast<int>(i));
  }
  return out;
}

Matrix take_features(const io::Dataset& dataset, int take) {
  const io::DatasetTake& t = dataset.takes().at(static_cast<std::size_t>(take));
  return dataset.frames().middleCols(t.first_frame, t.frames).cast<Scalar>();
}

double take_accuracy(MotionClassifier& net, const io::Dataset& dataset,
                     const std::vector<int>& takes, Target target, const InputStats& stats,
                     Index hop) {
  if (takes.empty()) return -1;
  Index hits = 0;
  for (int take : takes) {
    const io::DatasetTake& t = dataset.takes()[static_cast<std::size_t>(take)];
    const int label = target == Target::Content ? t.content : t.style;
    if (net.classify_clip(take_features(dataset, take), stats, hop) == label) ++hits;
  }
  return static_cast<double>(hits) / static_cast<double>(takes.size());
}

TrainedClassifier train_classifier(
    const io::Dataset& dataset, const std::string& name, Target target, ClassifierInput input,
    const InputStats& stats, const std::vector<Index>& train, const std::vector<Index>& validation,
    const ClassifierTrainOptions& options,
    const std::function<void(const ClassifierProgress&)>& on_progress,
    const std::function<void(const ClassifierEpoch&)>& on_epoch) {
  if (train.empty()) throw ValueError(cat("classifier ", name, ": no training windows"));
  if (options.epochs < 1 || options.batch < 1)
    throw ValueError(cat("classifier ", name, ": epochs ", options.epochs, " and batch ",
                         options.batch, " must be positive"));
  ClassifierConfig config;
  config.features = dataset.dim();
  config.frames = dataset.window_length();
  config.hidden = options.hidden;
  config.classes = static_cast<Index>(target == Target::Content ? dataset.contents().size()
                                                                : dataset.styles().size());
  config.input = input;

  TrainedClassifier result;
  result.net = std::make_unique<MotionClassifier>(name, config, options.seed);
  MotionClassifier& net = *result.net;
  net.set_num_threads(options.threads);
  const std::vector<ag::Param*> params = net.params();
  ag::Adam adam({ag::ParamGroup{params, options.lr, 0.0}});
  Rng order_rng(options.seed ^ 0x5eedba7c4ULL);
  ag::Tape tape;

  std::vector<Matrix> best;  // parameter values of the selected epoch
  double best_accuracy = -2;
  std::vector<Index> order = train;
  const Index steps = (static_cast<Index>(order.size()) + options.batch - 1) / options.batch;
  for (int epoch = 0; epoch < options.epochs; ++epoch) {
    const auto start = std::chrono::steady_clock::now();
    order_rng.shuffle(order);
    double loss_sum = 0;
    Index hits = 0, seen = 0;
    for (Index step = 0; step < steps; ++step) {
      const std::size_t first = static_cast<std::size_t>(step * options.batch);
      const std::size_t last =
          std::min(order.size(), first + static_cast<std::size_t>(options.batch));
      const std::vector<Index> ids(order.begin() + static_cast<std::ptrdiff_t>(first),
                                   order.begin() + static_cast<std::ptrdiff_t>(last));
      const Index b = static_cast<Index>(ids.size());
      const std::vector<int> labels = labels_of(dataset, ids, target);
      const Matrix x = prepare_input(dataset.batch(ids, false), b, input, stats);
      tape.clear();
      adam.zero_grad();
      const ag::Var logits = net.logits(tape, x, b);
      const ag::Var loss = ag::cross_entropy(logits, labels);
      tape.backward(loss);
      ag::clip_grad_norm(params, options.clip_norm);
      adam.step();
      loss_sum += static_cast<double>(loss.item()) * static_cast<double>(b);
      hits += correct(logits.value(), labels);
      seen += b;
      if (on_progress)
        on_progress({epoch, options.epochs, step + 1, steps, loss_sum / static_cast<double>(seen),
                     static_cast<double>(hits) / static_cast<double>(seen)});
    }
    ClassifierEpoch e;
    e.epoch = epoch;
    e.loss = loss_sum / static_cast<double>(seen);
    e.train_accuracy = static_cast<double>(hits) / static_cast<double>(seen);
    e.validation_accuracy = window_accuracy(net, dataset, validation, target, stats);
    e.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    result.history.push_back(e);
    if (on_epoch) on_epoch(e);
    // Without validation windows every epoch "improves", so the last one is kept.
    const double score = validation.empty() ? static_cast<double>(epoch) : e.validation_accuracy;
    if (score > best_accuracy) {
      best_accuracy = score;
      result.best_epoch = epoch;
      result.validation_accuracy = e.validation_accuracy;
      best.clear();
      for (const ag::Param* p : params) best.push_back(p->value);
    }
  }
  for (std::size_t i = 0; i < params.size(); ++i) params[i]->value = best[i];
  return result;
}

}  // namespace nmd::eval
