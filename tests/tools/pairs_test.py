"""`nmd transfer --pairs` from outside: on 2 threads, with styles that repeat
(one of them named two ways) and each output in its own sub-folder, every
output must be byte for byte the file `nmd transfer --content --style --out`
writes for that pair alone, with and without the foot lock. Then a pair
whose style file is missing: the command exits 1 naming it, as before the
style cache; and --no-viewer writes the outputs without the index page.
Usage: pairs_test.py NMD REPO DATA_DIR WORK_DIR"""
import os
import shutil
import subprocess
import sys

nmd, repo, data, work = sys.argv[1:5]
model = os.path.join(repo, "docs", "models", "nmd-bandai2.safetensors")
clips = os.path.join(repo, "data", "bandai-namco-2", "data")
if not os.path.exists(os.path.join(repo, "data", "bandai-namco-2", ".extracted")):
    subprocess.run([os.path.join(repo, "tools", "extract-data.sh"), data], check=True,
                   stdout=subprocess.DEVNULL)
shutil.rmtree(work, ignore_errors=True)
os.makedirs(work)


def clip(stem):
    return os.path.join(clips, f"dataset-2_{stem}.bvh")


# (content, style): five pairs over three styles, contents longer and shorter.
PAIRS = [
    ("walk_normal_001", "raise-up-right-hand_feminine_001"),
    ("run_active_002", "wave-left-hand_elderly_002"),
    ("wave-both-hands_exhausted_001", "raise-up-right-hand_feminine_001"),
    ("walk-turn-left_masculine_001", "walk_youthful_002"),
    ("raise-up-left-hand_normal_002", "wave-left-hand_elderly_002"),
]


def write_pairs(path, rows):
    with open(path, "w") as f:
        f.write("content,style,out\n")
        for content, style, out in rows:
            f.write(f"{content},{style},{out}\n")


def run(args, expect=0):
    r = subprocess.run([nmd, "transfer", "--model", model, "--log-level", "warn"] + args,
                       capture_output=True, text=True)
    if r.returncode != expect:
        sys.exit(f"nmd transfer {' '.join(args)}: exit {r.returncode}, expected {expect}\n"
                 f"{r.stdout}{r.stderr}")
    return r


def same(a, b):
    return open(a, "rb").read() == open(b, "rb").read()


failures = 0
for extra in ([], ["--no-foot-lock"]):
    tag = "unlocked" if extra else "locked"
    rows = []
    for i, (content, style) in enumerate(PAIRS):
        style_path = clip(style)
        if i == 2:  # the first pair's style again, through another spelling of its path
            style_path = os.path.join(clips, "..", "data", os.path.basename(style_path))
        rows.append((clip(content), style_path, f"sub{i % 2}/{i}-{content}.bvh"))
    csv = os.path.join(work, f"pairs-{tag}.csv")
    write_pairs(csv, rows)
    out_dir = os.path.join(work, f"batch-{tag}")
    run(["--pairs", csv, "--out-dir", out_dir, "--threads", "2", "--no-viewer"] + extra)
    if os.path.exists(os.path.join(out_dir, "index.html")):
        sys.exit("--no-viewer wrote an index page")
    for content, style, out in rows:
        alone = os.path.join(work, f"alone-{tag}-{os.path.basename(out)}")
        run(["--content", content, "--style", style, "--out", alone] + extra)
        batch = os.path.join(out_dir, out)
        if not same(batch, alone):
            print(f"{tag}: {out} differs from the pair transferred alone")
            failures += 1

# A missing style file fails its pair and the command, naming the file.
missing = os.path.join(work, "no-such-style.bvh")
rows = [(clip(PAIRS[0][0]), clip(PAIRS[0][1]), "a.bvh"), (clip(PAIRS[1][0]), missing, "b.bvh"),
        (clip(PAIRS[2][0]), clip(PAIRS[0][1]), "c.bvh")]
csv = os.path.join(work, "pairs-missing.csv")
write_pairs(csv, rows)
r = run(["--pairs", csv, "--out-dir", os.path.join(work, "missing"), "--threads", "2"], expect=1)
if "no-such-style.bvh" not in r.stderr:
    print(f"the error does not name the missing style file: {r.stderr}")
    failures += 1
if os.path.exists(os.path.join(work, "missing", "b.bvh")):
    print("the failed pair wrote an output")
    failures += 1

if failures:
    sys.exit(f"{failures} failure(s)")
print("pairs test: every --pairs output equals its pair transferred alone")
