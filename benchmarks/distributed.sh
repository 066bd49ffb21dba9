#!/usr/bin/env bash
# Data-parallel training on one machine (docs/distributed.md): 1 process x 2
# threads against mpirun -np 2 x 1 thread, the same run (spec defaults, set 2,
# seed 1, ITERATIONS iterations) RUNS times each, interleaved, with the load
# average before each run. Prints each run's clips/s (training time only, the
# data set's loading excluded), the 2-process runs' allreduce bytes and time per
# iteration, and the medians.
#   benchmarks/distributed.sh [NMD] [ITERATIONS] [RUNS]
set -euo pipefail
nmd=${1:-build/release/bin/nmd} iterations=${2:-300} runs=${3:-3}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
common=(train --seed 1 --max-iterations "$iterations" --checkpoint-minutes 0 --no-progress
        --out "$out/c.safetensors")
rate() { sed -n 's/.*this session: .* s, \([0-9.]*\) clips\/s.*/\1/p'; }
median() { sort -g | awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }
for r in $(seq "$runs"); do
  echo "run $r, load average before 1 x 2: $(cut -d' ' -f1-3 /proc/loadavg)"
  "$nmd" "${common[@]}" --threads 2 > "$out/one.$r.log" 2>&1
  echo "  1 process x 2 threads: $(rate < "$out/one.$r.log") clips/s"
  echo "run $r, load average before 2 x 1: $(cut -d' ' -f1-3 /proc/loadavg)"
  mpirun --oversubscribe -np 2 "$nmd" "${common[@]}" --threads 1 > "$out/two.$r.log" 2>&1
  echo "  2 processes x 1 thread: $(rate < "$out/two.$r.log") clips/s; $(grep -o 'gradient allreduce.*' "$out/two.$r.log")"
done
echo "median 1 x 2: $(cat "$out"/one.*.log | rate | median) clips/s"
echo "median 2 x 1: $(cat "$out"/two.*.log | rate | median) clips/s"
echo "median allreduce ms per iteration: $(cat "$out"/two.*.log | sed -n 's/.* bytes and \([0-9.]*\) ms per iteration.*/\1/p' | median)"
# The reduction alone (no waiting for another process's compute): the sizes of
# the two phases' buffers of the default model (G_N, then E_C + E_S + G_M).
if command -v mpicc > /dev/null; then
  mpicc -O2 "$(dirname "$0")/mpi_allreduce.c" -o "$out/mpi_allreduce"
  for floats in 126420 460628; do
    mpirun --oversubscribe -np 2 "$out/mpi_allreduce" "$floats" 200
  done
fi
