#!/usr/bin/env bash
# Builds and runs the whole test suite: a Release build with warnings as errors,
# then an AddressSanitizer + UndefinedBehaviorSanitizer build (tests tagged [slow]
# are left out there). Usage: bash tools/run-tests.sh   (from anywhere)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
bash tools/install-deps.sh
jobs="$(nproc)"
# The tests read the real data; extract it once before they run in parallel.
bash tools/extract-data.sh

echo "== release build (warnings are errors)"
cmake -S . -B build/release -DCMAKE_BUILD_TYPE=Release -DNMD_WERROR=ON >/dev/null
cmake --build build/release -j "$jobs"
ctest --test-dir build/release --output-on-failure -j "$jobs"

echo "== sanitizer build (address, undefined)"
# -O1 -g1: sanitizer reports keep function names and lines, and it compiles
# faster than RelWithDebInfo (-O2 -g) on two cores. NMD_MPI=OFF: Open MPI's own
# allocations at MPI_Init/MPI_Finalize are reported as leaks by LeakSanitizer,
# so this build compiles the one-process distributed_single.cpp instead (the
# mpirun tests run in the release build only; docs/distributed.md).
cmake -S . -B build/sanitize -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE="-O1 -g1" \
  -DNMD_SANITIZE=ON -DNMD_WERROR=ON -DNMD_BUILD_BENCHMARKS=OFF -DNMD_MPI=OFF >/dev/null
cmake --build build/sanitize -j "$jobs"
ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
  ctest --test-dir build/sanitize --output-on-failure -j "$jobs"
