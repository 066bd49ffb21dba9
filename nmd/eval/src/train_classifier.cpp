// The training loop of the evaluation's classifiers.
#include "nmd/eval/train_classifier.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "nmd/autograd/ops.hpp"
#include "nmd/autograd/optim.hpp"
#include "nmd/core/error.hpp"
#include "nmd/eval/position_features.hpp"
#include "nmd/io/bvh.hpp"
#include "nmd/io/mirror.hpp"
#include "nmd/io/resample.hpp"

namespace nmd::eval {
namespace {

std::vector<int> labels_of(const WindowSource& source, const std::vector<Index>& ids) {
  std::vector<int> out;
  out.reserve(ids.size());
  for (Index id : ids) out.push_back(source.label(id));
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

WindowSource dataset_source(const io::Dataset& dataset, Target target) {
  WindowSource s;
  s.features = dataset.dim();
  s.frames = dataset.window_length();
  s.classes = static_cast<Index>(target == Target::Content ? dataset.contents().size()
                                                           : dataset.styles().size());
  s.batch = [&dataset](const std::vector<Index>& ids) { return dataset.batch(ids, false); };
  s.label = [&dataset, target](Index id) { return window_label(dataset, id, target); };
  return s;
}

std::vector<Matrix> position_takes(const io::Dataset& dataset, const std::string& bvh_dir,
                                   const std::vector<std::string>& joints) {
  const std::vector<io::DatasetTake>& takes = dataset.takes();
  std::vector<Matrix> out(takes.size());
  std::vector<int> original(takes.size(), -1);  // by source: the unmirrored take
  for (std::size_t i = 0; i < takes.size(); ++i)
    if (!takes[i].mirrored)
      original.at(static_cast<std::size_t>(takes[i].source)) = static_cast<int>(i);
  std::vector<io::Motion> motions(takes.size());
  const double fps = dataset.options().fps;
  for (std::size_t i = 0; i < takes.size(); ++i) {
    const io::DatasetTake& t = takes[i];
    if (t.mirrored) continue;
    io::Motion m = io::read_bvh(bvh_dir + "/" + t.name + ".bvh");
    if (std::abs(m.fps() - fps) > 1e-6 * fps) m = io::resample(m, fps);
    if (m.num_frames() != t.frames)
      throw ValueError(cat(t.name, ": ", m.num_frames(), " frames in the BVH file, ", t.frames,
                           " in the data set"));
    out[i] = position_features(m, joints);
    motions[i] = std::move(m);
  }
  for (std::size_t i = 0; i < takes.size(); ++i) {
    const io::DatasetTake& t = takes[i];
    if (!t.mirrored) continue;
    const int o = original.at(static_cast<std::size_t>(t.source));
    if (o < 0) throw ValueError(cat(t.name, ": a mirrored take without its source"));
    out[i] = position_features(io::mirror(motions[static_cast<std::size_t>(o)]), joints);
    if (out[i].cols() != t.frames)
      throw ValueError(cat(t.name, ": the mirror has ", out[i].cols(), " frames, not ", t.frames));
  }
  return out;
}

WindowSource position_source(const io::Dataset& dataset, const std::vector<Matrix>& takes,
                             Target target) {
  if (takes.size() != dataset.takes().size() || takes.empty())
    throw ValueError(cat("position_source: ", takes.size(), " takes for a data set of ",
                         dataset.takes().size()));
  WindowSource s;
  s.features = takes.front().rows();
  s.frames = dataset.window_length();
  s.classes = static_cast<Index>(target == Target::Content ? dataset.contents().size()
                                                           : dataset.styles().size());
  const Index t = s.frames;
  s.batch = [&dataset, &takes, t](const std::vector<Index>& ids) {
    const Index b = static_cast<Index>(ids.size());
    Matrix x(takes.front().rows(), t * b);
    for (Index i = 0; i < b; ++i) {
      const io::DatasetWindow& w =
          dataset.windows().at(static_cast<std::size_t>(ids[static_cast<std::size_t>(i)]));
      const Matrix& take = takes[static_cast<std::size_t>(w.take)];
      for (Index k = 0; k < t; ++k) x.col(k * b + i) = take.col(w.start + k);
    }
    return x;
  };
  s.label = [&dataset, target](Index id) { return window_label(dataset, id, target); };
  return s;
}

InputStats position_stats(const io::Dataset& dataset, const std::vector<Matrix>& takes,
                          const std::vector<Index>& train_windows) {
  if (train_windows.empty()) throw ValueError("position_stats: no training windows");
  const Index p = takes.front().rows();
  const double floor = dataset.options().std_floor;
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(p), sum_sq = Eigen::VectorXd::Zero(p);
  double n = 0;
  for (std::size_t i = 0; i < takes.size(); ++i) {
    if (dataset.takes()[i].split != io::Split::Train) continue;
    const Eigen::MatrixXd x = takes[i].cast<double>();
    sum += x.rowwise().sum();
    n += static_cast<double>(x.cols());
  }
  if (n == 0) throw ValueError("position_stats: no training frames");
  const Eigen::VectorXd mean = sum / n;
  for (std::size_t i = 0; i < takes.size(); ++i) {
    if (dataset.takes()[i].split != io::Split::Train) continue;
    const Eigen::MatrixXd x = takes[i].cast<double>();
    sum_sq += (x.colwise() - mean).array().square().rowwise().sum().matrix();
  }
  InputStats s;
  s.mean = mean.cast<Scalar>();
  s.stddev = (sum_sq / n).array().sqrt().max(floor).matrix().cast<Scalar>();
  const WindowSource source = position_source(dataset, takes, Target::Content);
  Eigen::VectorXd dyn = Eigen::VectorXd::Zero(p);
  for (Index id : train_windows) {
    const Eigen::MatrixXd x = source.batch({id}).cast<double>();  // P x T
    dyn += (x.colwise() - x.rowwise().mean()).array().square().rowwise().sum().matrix();
  }
  const double m = static_cast<double>(train_windows.size()) * static_cast<double>(source.frames);
  s.dyn_std = (dyn / m).array().sqrt().max(floor).matrix().cast<Scalar>();
  return s;
}

double window_accuracy(MotionClassifier& net, const io::Dataset& dataset,
                       const std::vector<Index>& ids, Target target, const InputStats& stats) {
  return window_accuracy(net, dataset_source(dataset, target), ids, stats);
}

double window_accuracy(MotionClassifier& net, const WindowSource& source,
                       const std::vector<Index>& ids, const InputStats& stats) {
  if (ids.empty()) return -1;
  constexpr std::size_t kBatch = 256;
  Index hits = 0;
  for (std::size_t first = 0; first < ids.size(); first += kBatch) {
    const std::size_t last = std::min(ids.size(), first + kBatch);
    const std::vector<Index> chunk(ids.begin() + static_cast<std::ptrdiff_t>(first),
                                   ids.begin() + static_cast<std::ptrdiff_t>(last));
    const Index b = static_cast<Index>(chunk.size());
    const Matrix logits = net.window_logits(source.batch(chunk), b, stats);
    hits += correct(logits, labels_of(source, chunk));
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
  return train_classifier(dataset_source(dataset, target), name, input, stats, train, validation,
                          options, on_progress, on_epoch);
}

TrainedClassifier train_classifier(
    const WindowSource& source, const std::string& name, ClassifierInput input,
    const InputStats& stats, const std::vector<Index>& train, const std::vector<Index>& validation,
    const ClassifierTrainOptions& options,
    const std::function<void(const ClassifierProgress&)>& on_progress,
    const std::function<void(const ClassifierEpoch&)>& on_epoch) {
  if (train.empty()) throw ValueError(cat("classifier ", name, ": no training windows"));
  if (options.epochs < 1 || options.batch < 1)
    throw ValueError(cat("classifier ", name, ": epochs ", options.epochs, " and batch ",
                         options.batch, " must be positive"));
  ClassifierConfig config;
  config.features = source.features;
  config.frames = source.frames;
  config.hidden = options.hidden;
  config.classes = source.classes;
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
      const std::vector<int> labels = labels_of(source, ids);
      const Matrix x = prepare_input(source.batch(ids), b, input, stats);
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
    e.validation_accuracy = window_accuracy(net, source, validation, stats);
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
