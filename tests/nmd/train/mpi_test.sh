#!/usr/bin/env bash
# Data-parallel `nmd train` from outside (docs/distributed.md), one case per call:
#   mpi_test.sh CASE NMD REPO DATA OUT
# CASE: equivalence  2 processes of B/2 equal 1 process of B (with --triplet-groups 2)
#                    to float tolerance: every iteration's losses, the weights and
#                    Adam's moments (both phases) after 5 iterations; and with the
#                    foot-speed term (--w-foot 1), whose mean over planted pairs
#                    each process divides by the processes' mean count;
#       resume       2 processes -> 1 and 1 -> 2 continue the run exactly;
#       kill         a rank killed by SIGKILL after iteration 2 ends the job,
#                    non-zero, well within 60 s;
#       stop         SIGTERM to mpirun: an orderly stop and a checkpoint;
#       usage        a batch that cannot be split into whole grids (64 over 3, or
#                    48 over 2: 3 clips per cell) is refused with exit 2.
# A small model (H = 8) on set 2 (the cached features), one thread per process.
set -euo pipefail
case_name=$1 nmd=$2 repo=$3 data=$4 out=$5/$1
compare="python3 $repo/tests/nmd/train/compare_checkpoints.py"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1  # CI runs as root
export OMPI_MCA_rmaps_base_oversubscribe=1                      # 2 ranks on any machine
mpirun="mpirun --oversubscribe -np"
rm -rf "$out" && mkdir -p "$out"
if [[ ! -f $repo/data/bandai-namco-2/.extracted ]]; then  # a fresh clone: extract set 2
  NMD_DATA=$data bash "$repo/tools/extract-data.sh" > /dev/null
fi
common=(--data "$data" --hidden 8 --seed 3 --threads 1 --checkpoint-minutes 0 --no-progress
        --log-level debug)
fail() { echo "mpi_test $case_name: $*" >&2; exit 1; }

case $case_name in
  equivalence)
    "$nmd" train "${common[@]}" --max-iterations 0 --out "$out/init.st" > "$out/init.log" 2>&1
    "$nmd" train "${common[@]}" --triplet-groups 2 --max-iterations 5 --out "$out/one.st" \
      > "$out/one.log" 2>&1 || fail "1 process: $(tail -3 "$out/one.log")"
    $mpirun 2 "$nmd" train "${common[@]}" --max-iterations 5 --check-every 1 --out "$out/two.st" \
      > "$out/two.log" 2>&1 || fail "2 processes: $(tail -5 "$out/two.log")"
    $compare --losses "$out/one.log" "$out/two.log" 2e-5 5
    $compare "$out/one.st" "$out/two.st" 2e-5 || fail "1 and 2 processes differ"
    $compare "$out/init.st" "$out/two.st" 1e-3 --differ || fail "the parameters did not move"
    $compare --meta "$out/two.st" train.ranks 2
    $compare --meta "$out/one.st" train.ranks 1
    # Only process 0 reports: one line per iteration in the 2-process log.
    [[ $(grep -c "iteration 3:" "$out/two.log") == 1 ]] || fail "not exactly one report of iteration 3"
    "$nmd" train "${common[@]}" --w-foot 1 --triplet-groups 2 --max-iterations 5 \
      --out "$out/one_foot.st" > "$out/one_foot.log" 2>&1 || fail "1 process, --w-foot"
    $mpirun 2 "$nmd" train "${common[@]}" --w-foot 1 --max-iterations 5 --out "$out/two_foot.st" \
      > "$out/two_foot.log" 2>&1 || fail "2 processes, --w-foot: $(tail -5 "$out/two_foot.log")"
    $compare "$out/one_foot.st" "$out/two_foot.st" 2e-5 || fail "1 and 2 processes differ, --w-foot"
    $compare "$out/one.st" "$out/one_foot.st" 1e-6 --differ || fail "--w-foot changed nothing"
    ;;
  resume)
    "$nmd" train "${common[@]}" --triplet-groups 2 --max-iterations 6 --out "$out/one6.st" > /dev/null 2>&1
    $mpirun 2 "$nmd" train "${common[@]}" --max-iterations 6 --out "$out/two6.st" > /dev/null 2>&1
    # 2 processes for 3 iterations, then 1 process (the same triplet parts) to 6.
    $mpirun 2 "$nmd" train "${common[@]}" --max-iterations 3 --out "$out/a.st" > /dev/null 2>&1
    $compare --meta "$out/a.st" train.ranks 2
    "$nmd" train "${common[@]}" --triplet-groups 2 --max-iterations 6 --resume "$out/a.st" \
      --out "$out/a.st" > "$out/a.log" 2>&1 || fail "resume with 1: $(tail -3 "$out/a.log")"
    $compare --meta "$out/a.st" train.ranks 1
    $compare "$out/one6.st" "$out/a.st" 2e-5 || fail "2 -> 1 is not the uninterrupted run"
    # 1 process for 3 iterations, then 2 processes to 6.
    "$nmd" train "${common[@]}" --triplet-groups 2 --max-iterations 3 --out "$out/b.st" > /dev/null 2>&1
    $mpirun 2 "$nmd" train "${common[@]}" --max-iterations 6 --resume "$out/b.st" --out "$out/b.st" \
      > "$out/b.log" 2>&1 || fail "resume with 2: $(tail -5 "$out/b.log")"
    $compare --meta "$out/b.st" train.ranks 2
    $compare "$out/two6.st" "$out/b.st" 2e-5 || fail "1 -> 2 is not the uninterrupted run"
    grep -q "resuming .*(3 iterations done)" "$out/b.log" || fail "the 2-process run did not resume"
    ;;
  kill)
    # Each rank records its pid, then becomes nmd (exec keeps the pid).
    start=$(date +%s)
    timeout 60 $mpirun 2 bash -c 'echo $$ > "$0/pid.$OMPI_COMM_WORLD_RANK"; exec "$@"' "$out" \
      "$nmd" train "${common[@]}" --max-iterations 1000000 --out "$out/k.st" > "$out/k.log" 2>&1 &
    job=$!
    for _ in $(seq 600); do  # up to 60 s for iteration 2 (the data set loads first)
      grep -q "iteration 2:" "$out/k.log" 2>/dev/null && break
      sleep 0.1
    done
    grep -q "iteration 2:" "$out/k.log" || { kill "$job" 2>/dev/null; fail "no iteration 2: $(tail -5 "$out/k.log")"; }
    kill -KILL "$(cat "$out/pid.1")"
    set +e
    wait "$job"
    code=$?
    set -e
    took=$(( $(date +%s) - start ))
    echo "mpirun exited $code, $took s after the start"
    [[ $code != 0 ]] || fail "mpirun exited 0 after a rank was killed"
    [[ $code != 124 ]] || fail "the job hung: timeout ended it after 60 s"
    [[ ! -e $out/k.st ]] || fail "a checkpoint was written by a broken job"
    grep -q "exited on signal 9" "$out/k.log" || fail "mpirun did not say which rank died: $(tail -5 "$out/k.log")"
    ;;
  stop)
    # SIGTERM to mpirun, which forwards it: the processes agree to stop at the
    # next iteration and process 0 writes the checkpoint.
    timeout 60 $mpirun 2 "$nmd" train "${common[@]}" --max-iterations 1000000 --out "$out/s.st" \
      > "$out/s.log" 2>&1 &
    job=$!
    for _ in $(seq 600); do
      grep -q "iteration 3:" "$out/s.log" 2>/dev/null && break
      sleep 0.1
    done
    kill -TERM "$(pgrep -P "$job" -x mpirun)"  # mpirun itself, not timeout's process group
    set +e
    wait "$job"
    code=$?
    set -e
    [[ $code != 124 ]] || fail "the job hung after SIGTERM"
    grep -q "training interrupted after" "$out/s.log" || fail "no orderly stop: $(tail -5 "$out/s.log")"
    $compare --meta "$out/s.st" train.ranks 2 || fail "no checkpoint after SIGTERM"
    ;;
  usage)
    set +e
    $mpirun 3 "$nmd" train "${common[@]}" --max-iterations 1 --out "$out/u.st" > "$out/u.log" 2>&1
    code=$?
    set -e
    [[ $code == 2 ]] || fail "B = 64 over 3 processes: exit $code, expected 2: $(tail -5 "$out/u.log")"
    grep -q "cannot be split into 3 equal parts" "$out/u.log" || fail "no clear message: $(cat "$out/u.log")"
    set +e
    $mpirun 2 "$nmd" train "${common[@]}" --batch 48 --max-iterations 1 --out "$out/v.st" > "$out/v.log" 2>&1
    code=$?
    set -e
    [[ $code == 2 ]] || fail "B = 48 over 2 processes (3 clips per cell): exit $code, expected 2"
    grep -q "multiple of 2 \* 16 = 32" "$out/v.log" || fail "no clear message: $(cat "$out/v.log")"
    ;;
  *) fail "unknown case" ;;
esac
echo "mpi_test $case_name: passed"
