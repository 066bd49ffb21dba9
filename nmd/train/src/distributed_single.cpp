// Distributed without MPI (NMD_MPI off): one process, every collective a no-op.
#include "nmd/train/distributed.hpp"

namespace nmd {

Distributed::Distributed(int*, char***) {}
Distributed::~Distributed() = default;
bool Distributed::built_with_mpi() {
  return false;
}
void Distributed::average_gradients(const std::vector<ag::Param*>&) {}
double Distributed::average(double local) {
  return local;
}
void Distributed::sum(std::vector<double>&) {}
bool Distributed::same_everywhere(std::uint64_t) {
  return true;
}
void Distributed::abort_job(int) {}

}  // namespace nmd
