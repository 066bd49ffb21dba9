// Counts heap allocations of a test executable: replaces malloc, calloc and
// realloc with counting wrappers around glibc's own. Include it in exactly ONE
// translation unit per test executable (it defines those functions). Only
// active with glibc and without AddressSanitizer (which owns malloc itself):
// then NMD_COUNT_ALLOCS is defined and tests guard themselves with it.
#pragma once

#if defined(__GLIBC__) && !defined(__SANITIZE_ADDRESS__)
#define NMD_COUNT_ALLOCS 1

#include <atomic>
#include <cstdlib>

extern "C" void* __libc_malloc(std::size_t);
extern "C" void* __libc_calloc(std::size_t, std::size_t);
extern "C" void* __libc_realloc(void*, std::size_t);

namespace nmd::test {
inline std::atomic<long> g_allocs{0};
inline std::atomic<bool> g_counting{false};
inline void count_alloc() {
  if (g_counting.load(std::memory_order_relaxed)) g_allocs.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace nmd::test

extern "C" void* malloc(std::size_t n) noexcept {
  nmd::test::count_alloc();
  return __libc_malloc(n);
}
extern "C" void* calloc(std::size_t n, std::size_t size) noexcept {
  nmd::test::count_alloc();
  return __libc_calloc(n, size);
}
extern "C" void* realloc(void* p, std::size_t n) noexcept {
  nmd::test::count_alloc();
  return __libc_realloc(p, n);
}
#endif
