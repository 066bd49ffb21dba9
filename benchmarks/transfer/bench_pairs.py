"""Throughput of `nmd transfer --pairs` on Bandai-Namco set-2 clips, and where the time goes.

Generates a pairs file of N heterogeneous set-2 pairs (content and style from
different action groups: walk/run, wave, raise; the styles drawn from K
distinct style clips, as a batch that performs many contents in a few styles
is), then times `nmd transfer --pairs --no-viewer --timings` RUNS times at each
of --threads 1 and 2, with the foot lock (the default) and with --no-foot-lock,
and prints the median pairs/s and frames/s (the command's own wall time of the
pairs, model loading and the viewer pages excluded) and the breakdown of the
median run. Then:
  - the reference: a `--reference` nmd binary (e.g. one built from the commit
    before the batch path) on the same pairs file, run interleaved with the
    runs above so that both see the same load, so the figure is also a ratio
    (its viewer pages are switched off by pointing NMD_VIEWER_BUNDLE at a
    missing file, which the command reports and skips); without --reference,
    no ratio;
  - the one-pair-at-a-time path: the first M pairs, each a separate
    `nmd transfer --content --style --out` process (model loading included);
  - one run with the viewer pages (the default of --pairs), for their cost.
The machine is shared: the load average is printed at start and end; quote ratios.

Usage: /usr/bin/python3 benchmarks/transfer/bench_pairs.py [--nmd PATH] [--reference PATH]
       [--pairs N] [--styles K] [--runs R] [--alone M] [--seed S] [--work DIR]
"""
import argparse
import glob
import os
import random
import re
import shutil
import statistics
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def group(path):
    # dataset-2_<action>_<style>_<NNN>.bvh -> walk (walk, walk-turn-*), run, wave, raise
    action = os.path.basename(path).split("_")[1]
    return action.split("-")[0]


def make_pairs(clips, n, k, seed, path):
    rng = random.Random(seed)
    styles = rng.sample(clips, k)
    rows = []
    for i in range(n):
        style = styles[i % k]
        while True:
            content = rng.choice(clips)
            if group(content) != group(style):
                break
        rows.append((content, style, f"{i:04d}.bvh"))
    with open(path, "w") as f:
        f.write("content,style,out\n")
        for row in rows:
            f.write(",".join(row) + "\n")
    return rows


def load_average():
    return open("/proc/loadavg").read().split()[:3]


def run_new(nmd, model, csv, out_dir, threads, extra):
    shutil.rmtree(out_dir, ignore_errors=True)
    cmd = [nmd, "transfer", "--model", model, "--pairs", csv, "--out-dir", out_dir,
           "--threads", str(threads), "--log-level", "warn", "--no-viewer", "--timings"] + extra
    r = subprocess.run(cmd, capture_output=True, text=True, check=True)
    m = re.search(r"pairs: ([0-9.]+) s wall", r.stdout)
    return float(m.group(1)), r.stdout


def run_reference(nmd, model, csv, out_dir, threads, extra):
    # The old command logs "N pairs in S s" at info level; its viewer pages are
    # skipped through a bundle path that does not exist.
    shutil.rmtree(out_dir, ignore_errors=True)
    env = dict(os.environ, NMD_VIEWER_BUNDLE=os.path.join(out_dir, "no-bundle.js"))
    cmd = [nmd, "transfer", "--model", model, "--pairs", csv, "--out-dir", out_dir,
           "--threads", str(threads), "--log-level", "info"] + extra
    r = subprocess.run(cmd, capture_output=True, text=True, check=True, env=env)
    m = re.search(r"(\d+) pairs in ([0-9.]+) s", r.stdout + r.stderr)
    return float(m.group(2))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--nmd", default=None, help="nmd binary (default: build/release, then build/dev)")
    ap.add_argument("--reference", default=None, help="an older nmd binary to compare with")
    ap.add_argument("--model", default=os.path.join(ROOT, "docs/models/nmd-bandai2.safetensors"))
    ap.add_argument("--data", default=os.path.join(ROOT, "data/bandai-namco-2/data"))
    ap.add_argument("--pairs", type=int, default=500)
    ap.add_argument("--styles", type=int, default=20, help="distinct style clips")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--alone", type=int, default=20, help="pairs run one process each")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--work", default="/tmp/nmd-bench-pairs")
    a = ap.parse_args()
    nmd = a.nmd
    if nmd is None:
        for b in ("build/release", "build/dev"):
            if os.path.exists(os.path.join(ROOT, b, "bin/nmd")):
                nmd = os.path.join(ROOT, b, "bin/nmd")
                break
    if nmd is None:
        sys.exit("no nmd binary found: give --nmd")
    clips = sorted(glob.glob(os.path.join(os.path.abspath(a.data), "*.bvh")))
    if not clips:
        sys.exit(f"no BVH files in {a.data}: run tools/extract-data.sh")
    os.makedirs(a.work, exist_ok=True)
    csv = os.path.join(a.work, "pairs.csv")
    rows = make_pairs(clips, a.pairs, a.styles, a.seed, csv)
    print(f"{a.pairs} pairs, {a.styles} distinct styles, seed {a.seed}: {csv}")
    print(f"nmd: {nmd}" + (f"\nreference: {a.reference}" if a.reference else ""))
    print(f"load average at start: {' '.join(load_average())}")
    out = os.path.join(a.work, "out")
    configs = [(t, lock) for lock in (True, False) for t in (1, 2)]
    new = {c: [] for c in configs}
    ref = {c: [] for c in configs}
    for _ in range(a.runs):
        for c in configs:
            extra = [] if c[1] else ["--no-foot-lock"]
            new[c].append(run_new(nmd, a.model, csv, out, c[0], extra))
            if a.reference:
                ref[c].append(run_reference(a.reference, a.model, csv, out + "-ref", c[0], extra))
    frames = None
    print()
    print("| threads | foot lock | pairs/s (median) | frames/s | runs (s) | reference pairs/s | ratio |")
    print("|---|---|---|---|---|---|---|")
    for c in configs:
        times = [t for t, _ in new[c]]
        med = statistics.median(times)
        stdout = min(new[c], key=lambda r: abs(r[0] - med))[1]
        frames = int(re.search(r"(\d+) content frames", stdout).group(1))
        cells = [str(c[0]), "on" if c[1] else "off", f"{a.pairs / med:.1f}",
                 f"{frames / med:.0f}", " ".join(f"{t:.2f}" for t in times)]
        if a.reference:
            rmed = statistics.median(ref[c])
            cells += [f"{a.pairs / rmed:.1f}", f"{rmed / med:.2f}x"]
        else:
            cells += ["-", "-"]
        print("| " + " | ".join(cells) + " |")
    for c in configs:
        times = [t for t, _ in new[c]]
        med = statistics.median(times)
        stdout = min(new[c], key=lambda r: abs(r[0] - med))[1]
        print(f"\nbreakdown, --threads {c[0]}, foot lock {'on' if c[1] else 'off'} (median run):")
        print(stdout.rstrip())

    # One process per pair: model loading, one pair, the atomic write.
    start = time.perf_counter()
    for i, (content, style, name) in enumerate(rows[: a.alone]):
        subprocess.run([nmd, "transfer", "--model", a.model, "--content", content, "--style",
                        style, "--out", os.path.join(a.work, f"alone-{name}"), "--log-level",
                        "warn"], check=True)
    alone = time.perf_counter() - start
    print(f"\none process per pair ({a.alone} pairs, model loading included): "
          f"{a.alone / alone:.1f} pairs/s")

    # The default of --pairs: the index page and a viewer page per pair too.
    shutil.rmtree(out, ignore_errors=True)
    start = time.perf_counter()
    r = subprocess.run([nmd, "transfer", "--model", a.model, "--pairs", csv, "--out-dir", out,
                        "--threads", "2", "--log-level", "warn", "--timings"],
                       capture_output=True, text=True, check=True)
    whole = time.perf_counter() - start
    pages = re.search(r"viewer pages: ([0-9.]+) s", r.stdout)
    print(f"with the viewer pages (--threads 2, foot lock on): {whole:.2f} s for the whole "
          f"command, of which the pages {float(pages.group(1)) if pages else float('nan'):.2f} s "
          f"({a.pairs / whole:.1f} pairs/s end to end)")
    shutil.rmtree(out, ignore_errors=True)
    print(f"load average at end: {' '.join(load_average())}")


if __name__ == "__main__":
    main()
