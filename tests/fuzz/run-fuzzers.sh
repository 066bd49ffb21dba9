#!/usr/bin/env bash
# Builds the libFuzzer targets with clang in a build folder of their own and
# runs each for N seconds (default 60) from its committed seeds, plus seeds
# cut from the real data when it is there. New corpus entries and crash files
# go below the build folder, never into the tree.
#   tests/fuzz/run-fuzzers.sh [SECONDS] [FUZZER...]     (e.g. 300 fuzz_bvh)
set -euo pipefail

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
seconds="${1:-60}"
shift || true
build="$repo/build/fuzz"
data="${NMD_DATA:-$repo/../shared/data}"

cmake -S "$repo" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
  -DNMD_BUILD_FUZZERS=ON -DNMD_BUILD_TESTS=ON -DNMD_BUILD_TOOLS=OFF -DNMD_BUILD_BENCHMARKS=OFF \
  -DNMD_OPENMP=OFF >/dev/null

fuzzers=("$@")
if [[ ${#fuzzers[@]} -eq 0 ]]; then
  fuzzers=()
  for src in "$repo"/tests/fuzz/fuzz_*.cpp; do fuzzers+=("$(basename "$src" .cpp)"); done
fi
cmake --build "$build" -j2 --target "${fuzzers[@]}"

for f in "${fuzzers[@]}"; do
  kind="${f#fuzz_}"
  corpus="$build/corpus/$kind"
  mkdir -p "$corpus" "$build/crashes/$kind"
  cp -n "$repo/tests/fuzz/corpus/$kind/"* "$corpus/" 2>/dev/null || true
  if [[ "$kind" == bvh ]]; then
    # Real hierarchies with their first two frames: seeds of a few kilobytes.
    for bvh in "$data/xia-test/angry_01_000.bvh" "$repo/data/bandai-namco-2/data/dataset-2_walk_normal_001.bvh"; do
      [[ -f "$bvh" ]] || continue
      awk '/^Frames:/ {print "Frames: 2"; next} /^Frame Time/ {print; n = 1; next} n && n++ > 2 {exit} {print}' \
        "$bvh" > "$corpus/head_$(basename "$bvh")"
    done
  fi
  dict=()
  [[ -f "$repo/tests/fuzz/$kind.dict" ]] && dict=(-dict="$repo/tests/fuzz/$kind.dict")
  echo "== $f: ${seconds}s, corpus $corpus"
  # The whole log stays below the build folder; the summary is the last
  # coverage line and the final statistics.
  mkdir -p "$build/logs"
  log="$build/logs/$f.log"
  status=0
  "$build/tests/fuzz/$f" "$corpus" "${dict[@]}" -max_total_time="$seconds" -max_len=8192 \
    -artifact_prefix="$build/crashes/$kind/" -print_final_stats=1 >"$log" 2>&1 || status=$?
  grep -E '^#[0-9]+[[:space:]]+(DONE|pulse|NEW|REDUCE)' "$log" | tail -n 1 || true
  grep -E '^(stat::|Done |==[0-9]+==ERROR|SUMMARY)' "$log" || true
  echo "exit $status; log $log; findings in $build/crashes/$kind/: $(ls "$build/crashes/$kind" | wc -l)"
done
