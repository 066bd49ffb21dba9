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
  body(omp_get_thread_num());
#else
  for (int k = 0; k < n; ++k) body(k);
#endif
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
