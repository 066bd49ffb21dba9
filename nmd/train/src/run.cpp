// The training run: the epoch loop around TrainStep, with validation,
// periodic atomic checkpoints and exact resumption.
#include "nmd/train/run.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>

#include "nmd/autograd/ops.hpp"
#include "nmd/core/error.hpp"
#include "nmd/io/dataset.hpp"
#include "nmd/train/weight_average.hpp"

namespace nmd {
namespace {

using Clock = std::chrono::steady_clock;

// The loss terms of an iteration (the norms apart): the one list that the
// epoch's sums, its means and a data-parallel run's averaging all read, so a
// new term cannot be summed in one place and forgotten in another.
constexpr std::size_t kLossTerms = 14;
std::array<double*, kLossTerms> loss_terms(IterationLosses& l) {
  return {&l.neutral, &l.rec,  &l.kl,   &l.neutral_coupled, &l.adv,       &l.sty,       &l.cont,
          &l.vel,     &l.swap, &l.foot, &l.contact,         &l.style_clf, &l.style_adv, &l.total};
}

// The gradient norms, summed and averaged over an epoch like the terms.
std::array<double*, 3> norms(IterationLosses& l) {
  return {&l.norm_neutral, &l.norm_coupled, &l.norm_style};
}

void accumulate(IterationLosses& sum, IterationLosses x) {
  const auto to = loss_terms(sum), from = loss_terms(x);
  for (std::size_t i = 0; i < to.size(); ++i) *to[i] += *from[i];
  const auto to_n = norms(sum), from_n = norms(x);
  for (std::size_t i = 0; i < to_n.size(); ++i) *to_n[i] += *from_n[i];
}

IterationLosses divided(IterationLosses s, double n) {
  if (n <= 0) return s;
  for (double* v : loss_terms(s)) *v /= n;
  for (double* v : norms(s)) *v /= n;
  return s;
}

// D x contents: each content's mean training window (frames and windows
// averaged; NaN for a content without windows), from at most kCentroidWindows
// windows per content, the first in the data's order, so that a resumed run
// finds the same partners.
Matrix content_centroids(const TrainingData& data) {
  constexpr std::size_t kCentroidWindows = 512, kChunk = 128;
  int contents = 0;
  for (int c : data.contents) contents = std::max(contents, c + 1);
  std::vector<std::vector<int>> by_content(static_cast<std::size_t>(contents));
  for (std::size_t w = 0; w < data.contents.size(); ++w) {
    auto& v = by_content[static_cast<std::size_t>(data.contents[w])];
    if (v.size() < kCentroidWindows) v.push_back(static_cast<int>(w));
  }
  std::vector<Vector> means(static_cast<std::size_t>(contents));
  Index rows = 0;
  for (std::size_t c = 0; c < by_content.size(); ++c) {
    const auto& ids = by_content[c];
    Index columns = 0;
    for (std::size_t from = 0; from < ids.size(); from += kChunk) {
      const auto first = ids.begin() + static_cast<std::ptrdiff_t>(from);
      const auto last =
          ids.begin() + static_cast<std::ptrdiff_t>(std::min(ids.size(), from + kChunk));
      const Matrix x = data.train_batch(std::vector<int>(first, last));  // D x (T * chunk)
      if (means[c].size() == 0) means[c] = Vector::Zero(x.rows());
      means[c] += x.rowwise().sum();
      columns += x.cols();
    }
    if (columns > 0) {
      means[c] /= static_cast<Scalar>(columns);
      rows = means[c].size();
    }
  }
  Matrix out(rows, contents);
  for (std::size_t c = 0; c < means.size(); ++c) {
    if (means[c].size() > 0)
      out.col(static_cast<Index>(c)) = means[c];
    else
      out.col(static_cast<Index>(c)).setConstant(std::numeric_limits<Scalar>::quiet_NaN());
  }
  return out;
}

}  // namespace

TrainingRun::TrainingRun(TrainingData data, const NmdConfig& config, const TrainOptions& options,
                         const std::string& resume_from)
    : data_(std::move(data)), options_(options) {
  if (data_.styles.size() != data_.contents.size() || data_.styles.empty())
    throw ValueError(cat("training: ", data_.styles.size(), " style labels and ",
                         data_.contents.size(), " content labels for the training windows"));
  if (!data_.train_batch) throw ValueError("training: no batch source");
  NmdConfig cfg = config;
  if (!resume_from.empty()) {
    LoadedModel loaded = load_checkpoint(resume_from);
    if (!loaded.state)
      throw IoError(cat("checkpoint ", resume_from,
                        ": has no training state to resume from "
                        "(it is a model only)"));
    // The data must be the features the checkpoint was trained on.
    const ModelData& had = loaded.data;
    const ModelData& now = data_.model_data;
    if (had.mean.size() != now.mean.size() || (had.mean - now.mean).cwiseAbs().maxCoeff() > 1e-6f ||
        (had.stddev - now.stddev).cwiseAbs().maxCoeff() > 1e-6f ||
        had.layout.canonical() != now.layout.canonical())
      throw ValueError(
          cat("checkpoint ", resume_from,
              ": its normalisation statistics differ from the data set's (another "
              "data set, split or feature option): it cannot be resumed on this data"));
    cfg = loaded.model->config();
    cfg.epochs = config.epochs;
    model_ = std::make_unique<Nmd>(cfg, 0);
    std::vector<ag::Param*> from = loaded.model->params(), to = model_->params();
    for (std::size_t i = 0; i < to.size(); ++i) to[i]->value = from[i]->value;
    state_ = *loaded.state;
    options_.seed = state_.seed;
  } else {
    // The style adversary tells apart the data set's styles (its vocabulary,
    // or 1 + the largest label when the data carry none).
    if (cfg.w_style_adv > 0 && cfg.style_classes == 0) {
      Index k = static_cast<Index>(data_.model_data.styles.size());
      for (int s : data_.styles) k = std::max<Index>(k, s + 1);
      cfg.style_classes = k;
    }
    cfg.validate();
    model_ = std::make_unique<Nmd>(cfg, options.seed);
    state_.seed = options.seed;
  }
  model_->set_num_threads(options_.threads);
  trainer_ = std::make_unique<TrainStep>(*model_);
  sampler_ = std::make_unique<BatchSampler>(data_.styles, data_.contents, cfg,
                                            options_.seed ^ 0x5a5a5a5aULL);
  noise_rng_.reseed(options_.seed ^ 0xa5a5a5a5ULL);
  if (cfg.confusable_contents) {
    content_partners_ = nearest_contents(content_centroids(data_));
    sampler_->set_content_partners(content_partners_);
  }
  // Data parallel: every process draws the same global batch and trains on its
  // part; the clustering partners are drawn within parts that no process spans.
  const std::int64_t n = processes();
  const std::int64_t groups = options_.triplet_groups == 0 ? n : options_.triplet_groups;
  if (groups < 1 || groups % n != 0)
    throw UsageError(
        cat("--triplet-groups ", groups, " must be a multiple of the ", n, " processes"));
  if (groups != 1) sampler_->set_triplet_groups(groups);
  if (n > 1) trainer_->set_reducer(options_.distributed);
  if (cfg.w_foot > 0) {
    if (!data_.train_contacts)
      throw UsageError(
          "training: the foot-speed term (w_foot > 0) needs the data set's foot contacts "
          "(add_foot_contacts)");
    trainer_->set_foot_skeleton(&data_.foot);
  }
  if (!resume_from.empty()) {
    trainer_->optimizer().set_state(state_.adam);
    trainer_->scheduler().set_state(state_.scheduler);
    sampler_->set_rng_state(state_.sampler_rng);
    noise_rng_.set_state(state_.noise_rng);
  }
  state_.command_line = options_.command_line;
  state_.ranks = n;
}

double TrainingRun::validation_loss() {
  if (data_.validation.empty()) return -1;
  const Index t = model_->config().frames;
  double sum = 0;
  Index count = 0;
  for (const Matrix& m : data_.validation) {
    eval_tape_.clear();
    ag::NoGradGuard no_grad(eval_tape_);
    const Index b = m.cols() / t;
    const ag::Var x = eval_tape_.constant(m);
    const ag::Var mu = model_->encode_content(x, b).mu;
    const ag::Var zs = model_->encode_style(x, b);
    const ag::Var y = model_->decode_main(mu, zs);
    sum += static_cast<double>(ag::mse(y, x).item()) * static_cast<double>(m.size());
    count += m.size();
  }
  return sum / static_cast<double>(count);
}

double TrainingRun::validation_loss_average() {
  if (state_.average.empty() || data_.validation.empty()) return -1;
  const AveragedWeights averaged(model_->params(), state_.average);
  return validation_loss();
}

void TrainingRun::save(const std::string& path) {
  if (!root()) return;  // process 0 alone writes
  state_.adam = trainer_->optimizer().state();
  state_.scheduler = trainer_->scheduler().state();
  state_.sampler_rng = sampler_->rng_state();
  state_.noise_rng = noise_rng_.state();
  save_checkpoint(path, *model_, data_.model_data, &state_);
  if (on_checkpoint) on_checkpoint(path);
}

// One iteration of process r of N: its part of the global batch and of the
// global noise (column k*B + b of eps is segment k of clip b), the gradients
// averaged inside TrainStep, and the losses (and any stop request) summed so
// every process reports the global batch's means and stops at the same step.
IterationLosses TrainingRun::distributed_iteration(const Batch& batch,
                                                   const std::atomic<bool>* stop) {
  const NmdConfig& c = model_->config();
  const Index b = c.batch, part = b / processes(), start = options_.distributed->rank() * part;
  const Index segments = c.content_segments;
  const std::vector<int> windows(batch.windows.begin() + start,
                                 batch.windows.begin() + start + part);
  const Matrix x = data_.train_batch(windows);  // D x (T*B/N)
  eps_.resize(c.content_dim, segments * b);     // C x (n*B), as one process draws it
  noise_rng_.fill_normal(eps_);
  Matrix eps(c.content_dim, segments * part);  // C x (n*B/N)
  for (Index k = 0; k < segments; ++k)
    eps.middleCols(k * part, part) = eps_.middleCols(k * b + start, part);
  Matrix contacts;  // F x (T*B/N), the part's foot contacts (w_foot > 0)
  if (c.w_foot > 0) contacts = data_.train_contacts(windows);
  IterationLosses l = trainer_->train_iteration(x, eps, slice_triplets(batch.triplets, start, part),
                                                c.w_foot > 0 ? &contacts : nullptr);
  const auto fields = loss_terms(l);
  std::vector<double> v;  // the loss terms, then the stop request
  for (const double* f : fields) v.push_back(*f);
  v.push_back(stop != nullptr && stop->load() ? 1.0 : 0.0);
  options_.distributed->sum(v);
  for (std::size_t i = 0; i < kLossTerms; ++i) *fields[i] = v[i] / processes();
  stop_agreed_ = v[kLossTerms] > 0;
  return l;  // the norms were taken after the averaging: the same everywhere
}

void TrainingRun::check_parameters_agree() {
  if (processes() == 1) return;
  if (!options_.distributed->same_everywhere(parameter_hash(model_->params())))
    throw Error(cat("data-parallel training: the parameters of the ", processes(),
                    " processes differ after ", state_.iterations,
                    " iterations (a process was started with other options or data, or the "
                    "reduction is broken); stopping"));
}

RunEnd TrainingRun::run(const std::atomic<bool>* stop) {
  const NmdConfig& cfg = model_->config();
  const std::int64_t epochs = cfg.epochs;
  const std::int64_t steps = sampler_->batches_per_epoch();
  const Index b = cfg.batch;
  auto last_checkpoint = Clock::now();
  auto rate_start = Clock::now();
  std::int64_t rate_iterations = 0;
  double rate = 0;
  const auto run_start = Clock::now();
  const double elapsed_before = state_.elapsed_seconds;
  auto elapsed = [&] {
    return elapsed_before + std::chrono::duration<double>(Clock::now() - run_start).count();
  };

  const bool alone = processes() == 1;
  auto stop_requested = [&] { return alone ? stop != nullptr && stop->load() : stop_agreed_; };
  check_parameters_agree();  // the same start everywhere (seed, resume file, options)

  while (state_.epoch < epochs) {
    IterationLosses sum;
    std::int64_t done_in_epoch = 0;
    const auto epoch_start = Clock::now();
    while (state_.step < steps) {
      if (stop_requested()) {
        state_.elapsed_seconds = elapsed();
        if (!options_.out.empty()) save(options_.out);
        return RunEnd::Stopped;
      }
      if (options_.max_iterations >= 0 && state_.iterations >= options_.max_iterations) {
        state_.elapsed_seconds = elapsed();
        if (!options_.out.empty()) save(options_.out);
        return RunEnd::IterationLimit;
      }
      const Batch batch = sampler_->next();
      IterationLosses losses;
      if (alone) {
        const Matrix x = data_.train_batch(batch.windows);
        Matrix contacts;  // F x (T*B) (w_foot > 0)
        if (cfg.w_foot > 0) contacts = data_.train_contacts(batch.windows);
        losses = trainer_->train_iteration(x, batch.triplets, noise_rng_,
                                           cfg.w_foot > 0 ? &contacts : nullptr);
      } else {
        losses = distributed_iteration(batch, stop);
      }
      accumulate(sum, losses);
      ++done_in_epoch;
      ++state_.step;
      ++state_.iterations;
      if (cfg.ema_decay > 0)  // every process alike: their parameters agree
        update_average(state_.average, model_->params(), cfg.ema_decay, state_.iterations);
      ++rate_iterations;
      if (options_.check_every > 0 && state_.iterations % options_.check_every == 0)
        check_parameters_agree();
      const double window = std::chrono::duration<double>(Clock::now() - rate_start).count();
      if (window > 0) rate = static_cast<double>(rate_iterations * b) / window;
      if (window > 10) {  // a rate over the last ~10 s
        rate_start = Clock::now();
        rate_iterations = 0;
      }
      if (on_progress && root()) {
        Progress p;
        p.epoch = state_.epoch;
        p.epochs = epochs;
        p.step = state_.step;
        p.steps = steps;
        p.iterations = state_.iterations;
        p.clips_per_second = rate;
        const double remaining =
            static_cast<double>((epochs - state_.epoch) * steps - state_.step) *
            static_cast<double>(b);
        p.eta_seconds = rate > 0 ? remaining / rate : 0;
        p.losses = losses;
        on_progress(p);
      }
      if (options_.checkpoint_minutes > 0 && !options_.out.empty() &&
          std::chrono::duration<double>(Clock::now() - last_checkpoint).count() >
              60.0 * options_.checkpoint_minutes) {
        state_.elapsed_seconds = elapsed();
        // One failed write (disk full, a folder in the way) must not cost the
        // run: the last good checkpoint stays (the write is atomic) and the
        // next period tries again; only the final or stop checkpoint must land.
        try {
          save(options_.out);
        } catch (const IoError& e) {
          ++failed_checkpoints_;
          if (on_checkpoint_failed) on_checkpoint_failed(options_.out, e.what());
        }
        last_checkpoint = Clock::now();
      }
    }
    trainer_->end_epoch();
    EpochSummary summary;
    summary.epoch = state_.epoch;
    summary.mean = divided(sum, static_cast<double>(done_in_epoch));
    summary.validation_rec = root() ? validation_loss() : -1;
    summary.validation_rec_average = root() ? validation_loss_average() : -1;
    summary.seconds = std::chrono::duration<double>(Clock::now() - epoch_start).count();
    ++state_.epoch;
    state_.step = 0;
    if (on_epoch && root()) on_epoch(summary);
  }
  state_.elapsed_seconds = elapsed();
  if (!options_.out.empty()) save(options_.out);
  return RunEnd::Finished;
}

}  // namespace nmd

namespace nmd {

TrainingData training_data_from(const io::Dataset& dataset, const std::string& data_set_key,
                                Index validation_batch) {
  TrainingData data;
  const std::vector<Index> train = dataset.window_ids(io::Split::Train);
  if (train.empty()) throw ValueError("training: the data set has no training windows");
  for (Index id : train) {
    const io::WindowLabel l = dataset.label(id);
    data.styles.push_back(l.style);
    data.contents.push_back(l.content);
  }
  const io::Dataset* ds = &dataset;
  data.train_batch = [ds, train](const std::vector<int>& windows) {
    std::vector<Index> ids;
    ids.reserve(windows.size());
    for (int w : windows) ids.push_back(train[static_cast<std::size_t>(w)]);
    return ds->batch(ids, true);
  };
  const std::vector<Index> val = dataset.window_ids(io::Split::Validation);
  for (std::size_t i = 0; i < val.size(); i += static_cast<std::size_t>(validation_batch)) {
    const std::size_t end = std::min(val.size(), i + static_cast<std::size_t>(validation_batch));
    data.validation.push_back(
        dataset.batch(std::vector<Index>(val.begin() + static_cast<long>(i),
                                         val.begin() + static_cast<long>(end)),
                      true));
  }
  data.model_data.layout = dataset.layout();
  data.model_data.mean = dataset.mean();
  data.model_data.stddev = dataset.stddev();
  data.model_data.std_floor = dataset.options().std_floor;
  data.model_data.styles = dataset.styles();
  data.model_data.contents = dataset.contents();
  data.model_data.data_set = data_set_key;
  return data;
}

}  // namespace nmd
