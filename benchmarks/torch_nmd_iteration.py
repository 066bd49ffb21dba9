#!/usr/bin/python3
"""Times one whole NMD training iteration (neutral phase + coupled phase, Adam,
clipping) in PyTorch at the spec's defaults, the yardstick for the C++ engine.

  /usr/bin/python3 benchmarks/torch_nmd_iteration.py [--iters 30] [--json]

PyTorch is given its best setting on this machine: torch.set_num_threads(1)
(its intra-op threads only slow these small GEMMs down) and OpenBLAS with 1 and
with 2 threads, each in a fresh subprocess with the environment set before
start-up (OpenBLAS reads it only then); the faster one is reported. The malloc
thresholds keep glibc from returning and re-mapping the same buffers every
iteration. Prints the median ms per iteration and clips/s (B / median).
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "reference"))

MALLOC_ENV = {"MALLOC_MMAP_THRESHOLD_": "4294967296", "MALLOC_TRIM_THRESHOLD_": "4294967296"}


def run_child(args):
    import torch
    from nmd_reference import Nmd, NmdConfig, make_optimizers, random_triplets, train_iteration

    torch.set_num_threads(1)
    torch.manual_seed(0)
    cfg = NmdConfig(features=args.features, frames=args.frames, hidden=args.hidden)
    model = Nmd(cfg)
    opt_n, opt_r = make_optimizers(model, cfg)
    gen = torch.Generator().manual_seed(1)
    # A 4 styles x 4 contents grid with B/16 windows per cell, as the batch sampler draws.
    cells = args.batch // 16
    styles = [(i // cells) // 4 for i in range(args.batch)]
    contents = [(i // cells) % 4 for i in range(args.batch)]
    batch = torch.randn(cfg.frames, args.batch, cfg.features, generator=gen)
    eps = torch.randn(args.batch, cfg.content_dim, generator=gen)
    trip = random_triplets(styles, contents, cfg.triplets, gen)
    times = []
    for i in range(args.warmup + args.iters):
        t0 = time.perf_counter()
        train_iteration(model, opt_n, opt_r, batch, eps, trip, cfg)
        t1 = time.perf_counter()
        if i >= args.warmup:
            times.append((t1 - t0) * 1e3)
    med = statistics.median(times)
    return {"openblas_threads": int(os.environ.get("OPENBLAS_NUM_THREADS", "0")),
            "median_ms": med, "min_ms": min(times), "clips_per_s": args.batch / (med / 1e3),
            "iters": args.iters, "batch": args.batch, "features": cfg.features,
            "frames": cfg.frames, "hidden": cfg.hidden, "torch": torch.__version__}


def main():
    ap = argparse.ArgumentParser(description="PyTorch NMD training-iteration benchmark")
    ap.add_argument("--iters", type=int, default=30)
    ap.add_argument("--warmup", type=int, default=5)
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--features", type=int, default=84)
    ap.add_argument("--frames", type=int, default=32)
    ap.add_argument("--hidden", type=int, default=128)
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.batch % 16 != 0:
        ap.error("--batch must be a multiple of 16 (a 4 x 4 grid of style/content cells)")
    if args.child:
        print(json.dumps(run_child(args)))
        return

    runs = []
    for threads in (1, 2):
        env = {k: v for k, v in os.environ.items()
               if k not in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")}
        env.update(MALLOC_ENV, OPENBLAS_NUM_THREADS=str(threads), OMP_NUM_THREADS="1")
        cmd = [sys.executable, os.path.abspath(__file__), "--child"] + sys.argv[1:]
        out = subprocess.run([c for c in cmd if c != "--json"], env=env, check=True,
                             capture_output=True, text=True).stdout
        runs.append(json.loads(out.strip().splitlines()[-1]))
    best = min(runs, key=lambda r: r["median_ms"])
    if args.json:
        print(json.dumps({"best": best, "runs": runs}))
        return
    for r in runs:
        print(f"OPENBLAS_NUM_THREADS={r['openblas_threads']}: median {r['median_ms']:.2f} ms/iter, "
              f"{r['clips_per_s']:.1f} clips/s (min {r['min_ms']:.2f} ms)")
    print(f"best: OPENBLAS_NUM_THREADS={best['openblas_threads']}, D={best['features']} "
          f"T={best['frames']} B={best['batch']} H={best['hidden']}: {best['median_ms']:.2f} ms per "
          f"iteration, {best['clips_per_s']:.1f} clips/s (torch {best['torch']})")


if __name__ == "__main__":
    main()
