// The one place the layers start threads: run body(k) for k in [0, n) on n
// OpenMP threads (sequentially when built without OpenMP), and the batch split.
#pragma once

#ifdef NMD_HAVE_OPENMP
#include <omp.h>
#endif

#include "nmd/core/types.hpp"

namespace nmd::layers::detail {

template <typename Body>
void run_threads(int n, Body&& body) {
  if (n <= 1) {
    body(0);
    return;
  }
#ifdef NMD_HAVE_OPENMP
#pragma omp parallel num_threads(n)
  {
    // The runtime may grant fewer threads (nested regions, OMP_THREAD_LIMIT):
    // the granted ones then share the n parts.
    for (int k = omp_get_thread_num(); k < n; k += omp_get_num_threads()) body(k);
  }
#else
  for (int k = 0; k < n; ++k) body(k);
#endif
}

// first(k) for every k, then, once all have finished, then(k) for every k: one
// parallel region with one barrier (sequential without OpenMP or with n = 1).
template <typename First, typename Then>
void run_threads_then(int n, First&& first, Then&& then) {
#ifdef NMD_HAVE_OPENMP
  if (n > 1) {
#pragma omp parallel num_threads(n)
    {
      for (int k = omp_get_thread_num(); k < n; k += omp_get_num_threads()) first(k);
#pragma omp barrier
      for (int k = omp_get_thread_num(); k < n; k += omp_get_num_threads()) then(k);
    }
    return;
  }
#endif
  for (int k = 0; k < n; ++k) first(k);
  for (int k = 0; k < n; ++k) then(k);
}

// [begin, end) of part k of n equal (to one) parts of count items.
struct Range {
  Index begin, size;
};
inline Range split(Index count, int n, int k) {
  const Index b = count * k / n, e = count * (k + 1) / n;
  return {b, e - b};
}

}  // namespace nmd::layers::detail
