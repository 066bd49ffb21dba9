"""Two nmd_bench_infer binaries (e.g. this build and one of an earlier commit) run
alternately, so both see the same machine: the shared machine's load moves the
absolute figures, the ratio of the medians over the runs is the figure to quote.

Prints, per figure, each binary's median over the runs and the ratio
reference / candidate (above 1: the candidate is faster), and the load average
before and after.

Usage: /usr/bin/python3 benchmarks/infer/compare_infer.py --bench build/dev/benchmarks/infer/nmd_bench_infer \
           --reference /tmp/ref/nmd_bench_infer [--runs 5] [--reps 500]
"""
import argparse
import json
import os
import statistics
import subprocess

FIGURES = [
    ("stream, per frame amortised over a hop (us)", lambda j: j["stream_frame_amortised_us"]),
    ("stream, per frame mean by phase (us)", lambda j: j.get("stream_frame_phase_us", float("nan"))),
    ("stream, per frame median (us)", lambda j: j["stream_frame_median_us"]),
    ("stream, p99 of every frame (us)", lambda j: j["stream_frame_p99_us"]),
    ("stream, frames that end a window (us)", lambda j: j["stream_window_frame_us"]),
    ("transfer of one T-frame clip (us)", lambda j: j["transfer_clip_us"]),
]


def batch_figure(n, key):
    def get(j):
        for b in j["batches"]:
            if b["characters"] == n:
                return b.get(key, float("nan"))
        return float("nan")
    return get


for n in (1, 8, 64, 256):
    FIGURES.append((f"batch N = {n}, per character amortised (us)", batch_figure(n, "character_amortised_us")))
    FIGURES.append((f"batch N = {n}, per character mean by phase (us)", batch_figure(n, "character_phase_us")))
    FIGURES.append((f"batch N = {n}, per push p99 (us)", batch_figure(n, "frame_p99_us")))


def run(binary, reps):
    out = subprocess.run([binary, "--json", "--reps", str(reps)], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bench", required=True)
    ap.add_argument("--reference", required=True)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--reps", type=int, default=500)
    args = ap.parse_args()
    print("load average before:", " ".join(f"{x:.2f}" for x in os.getloadavg()))
    res = {"ref": [], "new": []}
    for _ in range(args.runs):
        res["ref"].append(run(args.reference, args.reps))
        res["new"].append(run(args.bench, args.reps))
    print("load average after: ", " ".join(f"{x:.2f}" for x in os.getloadavg()))
    print(f"candidate products: {res['new'][0].get('product_isa', '?')}; {args.runs} runs each, alternating")
    hdr = f"{'figure':48} | {'reference':>10} | {'candidate':>10} | {'ratio':>6}"
    print(hdr)
    print("-" * len(hdr))
    for name, get in FIGURES:
        r = statistics.median(get(j) for j in res["ref"])
        c = statistics.median(get(j) for j in res["new"])
        print(f"{name:48} | {r:>10.2f} | {c:>10.2f} | {r / c:>5.2f}x")


if __name__ == "__main__":
    main()
