// The parameter hash of data-parallel training (distributed.hpp), the same in
// builds with and without MPI.
#include <cstring>

#include "nmd/train/distributed.hpp"

namespace nmd {

std::uint64_t parameter_hash(const std::vector<ag::Param*>& params) {
  std::uint64_t h = 1469598103934665603ULL;  // FNV-1a 64 offset basis
  for (const ag::Param* p : params) {
    const auto* bytes = reinterpret_cast<const unsigned char*>(p->value.data());
    const std::size_t n = static_cast<std::size_t>(p->value.size()) * sizeof(Scalar);
    for (std::size_t i = 0; i < n; ++i) {
      h ^= bytes[i];
      h *= 1099511628211ULL;  // FNV-1a 64 prime
    }
  }
  return h;
}

}  // namespace nmd
