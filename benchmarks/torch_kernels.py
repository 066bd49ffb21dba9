"""PyTorch next to nmd_bench_kernels on the same shapes, in one run.

Runs the C++ benchmark with --json, then PyTorch's nn.LSTM / nn.GRU
(batch_first=False; forward under no_grad, and forward+backward of
loss = (out * w).sum()) at its best on this machine: torch.set_num_threads(1)
with OpenBLAS on 1 and on 2 threads (the better of the two is kept), each in a
fresh subprocess whose environment has OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE
unset and MALLOC_MMAP_THRESHOLD_ / MALLOC_TRIM_THRESHOLD_ raised to 4294967296.
Prints one table with both medians and the ratio PyTorch / NMD.

With --op nmd (or all) it also times one whole NMD training iteration at the
spec's defaults (nmd_bench_kernels --op nmd on 1 and 2 threads, against
benchmarks/torch_nmd_iteration.py --json, which sets up PyTorch's best
environment the same way) and prints clips/s and the ratio.

Usage: /usr/bin/python3 benchmarks/torch_kernels.py [--bench PATH] [--reps N]
       [--op lstm|gru|nmd|all] [--batch 1,16,32,64,256]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHAPES = {"lstm": (124, 128), "gru": (256, 128)}  # op -> (I, H)
MALLOC_ENV = {"MALLOC_MMAP_THRESHOLD_": "4294967296", "MALLOC_TRIM_THRESHOLD_": "4294967296"}


def torch_worker(ops, batches, T, reps):
    """Runs in the subprocess: prints a JSON list of timings."""
    import torch
    torch.set_num_threads(1)
    torch.manual_seed(0)
    rows = []
    for op in ops:
        I, H = SHAPES[op]
        m = (torch.nn.LSTM if op == "lstm" else torch.nn.GRU)(I, H, batch_first=False)
        for B in batches:
            x = torch.randn(T, B, I)
            w = torch.randn(T, B, H)

            def fwd():
                with torch.no_grad():
                    m(x)

            def fwd_bwd():
                m.zero_grad(set_to_none=False)
                out, _ = m(x)
                (out * w).sum().backward()

            for name, fn in (("fwd", fwd), ("fwd_bwd", fwd_bwd)):
                for _ in range(3):
                    fn()
                ms = []
                for _ in range(reps):
                    t0 = time.perf_counter()
                    fn()
                    ms.append((time.perf_counter() - t0) * 1e3)
                rows.append({"op": op, "pass": name, "B": B, "median_ms": statistics.median(ms),
                             "min_ms": min(ms)})
    print(json.dumps(rows))


def run_torch(args, blas_threads):
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")}
    env.update(MALLOC_ENV)
    env["OPENBLAS_NUM_THREADS"] = str(blas_threads)
    env["OMP_NUM_THREADS"] = "1"
    cmd = [sys.executable, os.path.abspath(__file__), "--worker", "--op", args.op, "--batch", args.batch,
           "--reps", str(args.reps), "--steps", str(args.steps)]
    out = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def run_torch_nmd(reps):
    """PyTorch's NMD iteration via torch_nmd_iteration.py: {"best": ..., "runs": [...]}."""
    script = os.path.join(ROOT, "benchmarks", "torch_nmd_iteration.py")
    out = subprocess.run([sys.executable, script, "--json", "--iters", str(reps)],
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def print_nmd(ours, torch_nmd, reps):
    rows = sorted((r for r in ours if r["op"] == "nmd"), key=lambda r: r["threads"])
    best = torch_nmd["best"]
    print(f"NMD training iteration (neutral + coupled phase), D={best['features']} T={best['frames']} "
          f"B={best['batch']} H={best['hidden']}, reps={reps}; PyTorch {best['torch']}: set_num_threads(1), "
          f"best of OpenBLAS 1/2 threads")
    hdr = f"{'side':18} | {'median ms':>9} {'min ms':>9} | {'clips/s':>8} | {'x PyTorch':>9} | {'GFLOP/s':>7}"
    print(hdr)
    print("-" * len(hdr))
    for t in torch_nmd["runs"]:
        print(f"{'torch blas ' + str(t['openblas_threads']):18} | {t['median_ms']:>9.2f} {t['min_ms']:>9.2f} | "
              f"{t['clips_per_s']:>8.1f} | {best['median_ms'] / t['median_ms']:>8.2f}x | {'':>7}")
    for r in rows:
        print(f"{'nmd ' + str(r['threads']) + ' thread(s)':18} | {r['median_ms']:>9.2f} {r['min_ms']:>9.2f} | "
              f"{r['clips_per_s']:>8.1f} | {best['median_ms'] / r['median_ms']:>8.2f}x | {r['gflops']:>7.1f}")


def find_bench(path):
    if path:
        return path
    for build in ("release", "kernels", "bench"):
        p = os.path.join(ROOT, "build", build, "benchmarks", "nmd_bench_kernels")
        if os.path.exists(p):
            return p
    sys.exit("torch_kernels.py: nmd_bench_kernels not found; build it or pass --bench PATH")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bench", default="")
    ap.add_argument("--op", default="all")
    ap.add_argument("--batch", default="1,16,32,64,256")
    ap.add_argument("--reps", type=int, default=50)
    ap.add_argument("--steps", type=int, default=32)
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    ops = ["lstm", "gru", "nmd"] if args.op == "all" else [args.op]
    batches = [int(b) for b in args.batch.split(",")]
    kernel_ops = [op for op in ops if op != "nmd"]
    if args.worker:
        torch_worker(kernel_ops, batches, args.steps, args.reps)
        return

    bench = find_bench(args.bench)
    ours = json.loads(subprocess.run(
        [bench, "--json", "--op", args.op, "--batch", args.batch, "--threads", "1,2",
         "--reps", str(args.reps), "--steps", str(args.steps)],
        check=True, capture_output=True, text=True).stdout)
    torch_nmd = run_torch_nmd(args.reps) if "nmd" in ops else None
    best = {}
    for blas in ((1, 2) if kernel_ops else ()):
        for r in run_torch(args, blas):
            key = (r["op"], r["pass"], r["B"])
            if key not in best or r["median_ms"] < best[key]["median_ms"]:
                best[key] = dict(r, blas=blas)
    if torch_nmd:
        print_nmd(ours, torch_nmd, args.reps)
        if not kernel_ops:
            return
        print()
    nmd = {(r["op"], r["pass"], r["B"], r["threads"]): r for r in ours}
    peak2 = next((r["peak_gflops"] for r in ours if r["threads"] == 2 and r["op"] != "nmd"), float("nan"))
    print(f"T={args.steps}, reps={args.reps}; PyTorch: set_num_threads(1), best of OpenBLAS 1/2 threads; "
          f"NMD 2-thread matrix-product peak {peak2:.1f} GFLOP/s")
    hdr = (f"{'op':5} {'pass':8} {'B':>4} | {'torch ms':>9} {'blas':>4} | {'nmd 1t ms':>9} {'nmd 2t ms':>9}"
           f" | {'x (1t)':>7} {'x (2t)':>7} | {'GFLOP/s 2t':>10} {'%peak 2t':>8}")
    print(hdr)
    print("-" * len(hdr))
    for (op, pas, B), t in sorted(best.items(), key=lambda kv: (kv[0][0], kv[0][1], kv[0][2])):
        n1, n2 = nmd.get((op, pas, B, 1)), nmd.get((op, pas, B, 2))
        if not n1 or not n2:
            continue
        print(f"{op:5} {pas:8} {B:>4} | {t['median_ms']:>9.3f} {t['blas']:>4} | {n1['median_ms']:>9.3f} "
              f"{n2['median_ms']:>9.3f} | {t['median_ms'] / n1['median_ms']:>6.2f}x "
              f"{t['median_ms'] / n2['median_ms']:>6.2f}x | {n2['gflops']:>10.1f} "
              f"{100 * n2['peak_share']:>7.1f}%")


if __name__ == "__main__":
    main()
