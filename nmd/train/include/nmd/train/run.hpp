// The training run: epochs of sampled batches through TrainStep, validation
// after every epoch, checkpoints every few minutes, on a stop request and at the
// end (atomically), and exact resumption from a checkpoint's training state.
// Dimensions: D features, T frames, B batch.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "nmd/model/config.hpp"
#include "nmd/model/train_step.hpp"
#include "nmd/train/checkpoint.hpp"
#include "nmd/train/distributed.hpp"

namespace nmd::io {
class Dataset;
}

namespace nmd {

// The windows a run trains and validates on, independent of where they come from.
struct TrainingData {
  std::vector<int> styles;    // per training window
  std::vector<int> contents;  // per training window
  // D x (T*B) z-scored features of the given training windows.
  std::function<Matrix(const std::vector<int>& windows)> train_batch;
  // D x (T*B) batches of the validation windows (may be empty).
  std::vector<Matrix> validation;
  ModelData model_data;  // written into every checkpoint
  // The foot-speed term's data (NmdConfig::w_foot > 0; foot_contacts.hpp,
  // add_foot_contacts): F x (T*B) contacts of the given training windows, and
  // the feet's kinematic chain. Empty when the term is off.
  std::function<Matrix(const std::vector<int>& windows)> train_contacts;
  FootSkeleton foot;
};

// The training and validation windows of a data set (borrowed: it must outlive
// the result). Validation windows come in batches of at most validation_batch.
TrainingData training_data_from(const io::Dataset& dataset, const std::string& data_set_key,
                                Index validation_batch = 256);

struct TrainOptions {
  std::string out;                 // checkpoint path (written at the end and periodically)
  double checkpoint_minutes = 10;  // 0: only at the end and on a stop request
  std::uint64_t seed = 0;
  int threads = 2;
  std::int64_t max_iterations = -1;  // stop (and checkpoint) after this many in total; -1: no limit
  std::string command_line;          // recorded in the checkpoint
  // Data parallel (docs/distributed.md): borrowed, must outlive the run; null
  // or a job of one process: train alone. With N processes every process
  // draws the same global batch of B and trains on its part of B/N (process r:
  // members [r B/N, (r+1) B/N)), the gradients are averaged, process 0 alone
  // validates, reports and writes checkpoints.
  Distributed* distributed = nullptr;
  std::int64_t check_every = 100;  // iterations between the checks that all parameters agree
  // Parts of the batch whose members draw their clustering partners among
  // themselves: 0 means one per process; a multiple of N. A single process with
  // N here takes the same steps as N processes.
  std::int64_t triplet_groups = 0;
};

// One line of progress, after every iteration.
struct Progress {
  std::int64_t epoch = 0, epochs = 0;  // epoch is 0-based
  std::int64_t step = 0, steps = 0;    // step within the epoch, 1-based once done
  std::int64_t iterations = 0;         // done in total
  double clips_per_second = 0;         // over the last iterations
  double eta_seconds = 0;
  IterationLosses losses;
};

struct EpochSummary {
  std::int64_t epoch = 0;      // 0-based
  IterationLosses mean;        // mean of each term over the epoch's iterations
  double validation_rec = -1;  // MSE(G_M(mu, z_s), M) on the validation split, -1 without one
  double validation_rec_average = -1;  // the same with the weight average; -1 without one
  double seconds = 0;
};

enum class RunEnd { Finished, Stopped, IterationLimit };

class TrainingRun {
 public:
  // A fresh run of `config`, or the continuation of `resume_from` (a checkpoint
  // with training state: its config replaces `config`, except `epochs`).
  TrainingRun(TrainingData data, const NmdConfig& config, const TrainOptions& options,
              const std::string& resume_from = "");

  std::function<void(const Progress&)> on_progress;
  std::function<void(const EpochSummary&)> on_epoch;
  std::function<void(const std::string&)> on_checkpoint;  // path written
  // A periodic checkpoint that could not be written (disk full, a folder in the
  // way): the run goes on, the last good file stays, the next period retries.
  // Without a handler the failure is only counted (failed_checkpoints()).
  std::function<void(const std::string& path, const std::string& why)> on_checkpoint_failed;

  // Trains until the schedule ends, *stop becomes true (then checkpoints and
  // returns Stopped), or max_iterations. A non-finite loss throws ValueError
  // (the last checkpoint on disk stays the last good one). A failed periodic
  // checkpoint does not stop the run (on_checkpoint_failed); a failed final or
  // stop checkpoint throws IoError.
  RunEnd run(const std::atomic<bool>* stop = nullptr);

  Nmd& model() { return *model_; }
  const TrainState& state() const { return state_; }
  std::int64_t failed_checkpoints() const { return failed_checkpoints_; }
  // With NmdConfig::confusable_contents: the partner of every content label
  // (-1: none), from the training windows' content centroids; else empty.
  const std::vector<int>& content_partners() const { return content_partners_; }
  // MSE of G_M(mu(E_C(M)), E_S(M)) against M over the validation batches.
  double validation_loss();
  // The same with the weight average in place of the trained weights (-1
  // without an average or validation batches).
  double validation_loss_average();
  void save(const std::string& path);

 private:
  // Processes of the job (1 without a Distributed) and whether this one reports.
  int processes() const { return options_.distributed ? options_.distributed->size() : 1; }
  bool root() const { return options_.distributed == nullptr || options_.distributed->root(); }
  IterationLosses distributed_iteration(const Batch& batch, const std::atomic<bool>* stop);
  void check_parameters_agree();

  TrainingData data_;
  TrainOptions options_;
  std::unique_ptr<Nmd> model_;
  std::unique_ptr<TrainStep> trainer_;
  std::unique_ptr<BatchSampler> sampler_;
  Rng noise_rng_;
  TrainState state_;
  ag::Tape eval_tape_;
  Matrix eps_;                // C x (n*B): the global batch's noise, drawn by every process
  bool stop_agreed_ = false;  // a stop request seen by any process (data parallel)
  std::int64_t failed_checkpoints_ = 0;
  std::vector<int> content_partners_;
};

}  // namespace nmd
