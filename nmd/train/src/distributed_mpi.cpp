// Distributed over MPI (NMD_MPI on): gradients averaged with one MPI_Allreduce
// per phase on a flat buffer, scalars and hashes reduced the same way.
// Dimensions: P parameters (floats) of one phase, N processes.
#include <mpi.h>

#include <chrono>
#include <cstdlib>
#include <type_traits>

#include "nmd/core/error.hpp"
#include "nmd/train/distributed.hpp"

namespace nmd {
namespace {

// Started by an MPI launcher: Open MPI's mpirun, or a PMI/PMIx one (Slurm's srun).
// Without one, nmd train stays a plain process and never initialises MPI.
bool launched_by_mpi() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE"})
    if (std::getenv(v) != nullptr) return true;
  return false;
}

MPI_Datatype scalar_type() {
  return std::is_same_v<Scalar, float> ? MPI_FLOAT : MPI_DOUBLE;
}

}  // namespace

Distributed::Distributed(int* argc, char*** argv) {
  if (!launched_by_mpi()) return;
  int provided = 0;
  if (MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS)
    throw Error("MPI_Init_thread failed");
  joined_ = true;
  // The default, said once: any MPI error ends the whole job instead of returning.
  MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_ARE_FATAL);
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
}

Distributed::~Distributed() {
  if (joined_) MPI_Finalize();
}

bool Distributed::built_with_mpi() {
  return true;
}

void Distributed::average_gradients(const std::vector<ag::Param*>& params) {
  if (size_ == 1) return;
  const auto start = std::chrono::steady_clock::now();
  std::size_t total = 0;
  for (const ag::Param* p : params)
    if (p->requires_grad) total += static_cast<std::size_t>(p->grad.size());
  buffer_.resize(total);  // P; grows once, then reused
  std::size_t at = 0;
  for (const ag::Param* p : params) {
    if (!p->requires_grad) continue;
    std::copy(p->grad.data(), p->grad.data() + p->grad.size(), buffer_.data() + at);
    at += static_cast<std::size_t>(p->grad.size());
  }
  MPI_Allreduce(MPI_IN_PLACE, buffer_.data(), static_cast<int>(total), scalar_type(), MPI_SUM,
                MPI_COMM_WORLD);
  const Scalar inv = Scalar(1) / static_cast<Scalar>(size_);  // the mean of N equal-sized parts
  at = 0;
  for (ag::Param* p : params) {
    if (!p->requires_grad) continue;
    for (Index i = 0; i < p->grad.size(); ++i) p->grad.data()[i] = buffer_[at + i] * inv;
    at += static_cast<std::size_t>(p->grad.size());
  }
  ++stats_.calls;
  stats_.bytes += static_cast<std::int64_t>(total * sizeof(Scalar));
  stats_.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

double Distributed::average(double local) {
  if (size_ == 1) return local;
  double sum = local;
  MPI_Allreduce(MPI_IN_PLACE, &sum, 1, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
  return sum / size_;
}

void Distributed::sum(std::vector<double>& values) {
  if (size_ == 1 || values.empty()) return;
  MPI_Allreduce(MPI_IN_PLACE, values.data(), static_cast<int>(values.size()), MPI_DOUBLE, MPI_SUM,
                MPI_COMM_WORLD);
}

bool Distributed::same_everywhere(std::uint64_t value) {
  if (size_ == 1) return true;
  std::uint64_t v[2] = {value, ~value};  // max(~v) = ~min(v)
  MPI_Allreduce(MPI_IN_PLACE, v, 2, MPI_UINT64_T, MPI_MAX, MPI_COMM_WORLD);
  return v[0] == value && ~v[1] == value;
}

void Distributed::abort_job(int code) {
  if (joined_ && size_ > 1) MPI_Abort(MPI_COMM_WORLD, code);
}

}  // namespace nmd
