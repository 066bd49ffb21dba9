// Data-parallel training across processes (docs/distributed.md): the one place
// that knows about MPI. Built with NMD_MPI and started by mpirun (or srun), it
// joins the job; otherwise it is one process of one, every collective a no-op,
// so the rest of the code has no #ifdef and a single process runs as before.
// Dimensions: P parameters (floats) of one phase, N processes.
#pragma once

#include <cstdint>
#include <vector>

#include "nmd/model/gradient_reducer.hpp"

namespace nmd {

// Bytes and time spent in the gradient reductions so far (for docs/distributed.md).
struct ReduceStats {
  std::int64_t calls = 0;  // one per phase and iteration
  std::int64_t bytes = 0;  // payload of those calls (each process's buffer)
  double seconds = 0;      // wall time inside them, copies to and from the buffer included
};

class Distributed final : public GradientReducer {
 public:
  // Joins the MPI job when built with NMD_MPI and started by an MPI launcher
  // (MPI_Init_thread, funnelled: only the main thread calls MPI), with
  // MPI_ERRORS_ARE_FATAL on the world communicator; otherwise rank 0 of 1.
  // argc/argv may be null.
  Distributed(int* argc, char*** argv);
  ~Distributed() override;  // MPI_Finalize when it joined
  Distributed(const Distributed&) = delete;
  Distributed& operator=(const Distributed&) = delete;

  // Whether this build has MPI at all (NMD_MPI).
  static bool built_with_mpi();

  int rank() const { return rank_; }
  int size() const { return size_; }
  bool root() const { return rank_ == 0; }

  // The mean over the processes of every trainable gradient, through one
  // MPI_Allreduce on one flat buffer of all of them (P floats).
  void average_gradients(const std::vector<ag::Param*>& params) override;
  double average(double local) override;
  // Sums `values` element-wise over the processes, in place, in one call.
  void sum(std::vector<double>& values);
  // True when every process passed the same value (one call: the max of
  // (v, ~v) gives the largest and the smallest).
  bool same_everywhere(std::uint64_t value);
  // Ends the whole job with `code` (MPI_Abort): the way out for a process that
  // fails on its own, which would leave the others waiting in a collective.
  // Alone, it returns and the caller exits as usual.
  void abort_job(int code);

  const ReduceStats& stats() const { return stats_; }

 private:
  int rank_ = 0, size_ = 1;
  bool joined_ = false;
  std::vector<Scalar> buffer_;  // P, reused by every reduction
  ReduceStats stats_;
};

// FNV-1a over the bytes of every parameter value, in order: equal on every
// process as long as their parameters are bit for bit equal.
std::uint64_t parameter_hash(const std::vector<ag::Param*>& params);

}  // namespace nmd
