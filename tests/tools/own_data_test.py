"""The README's "Train on your own data" example, run as written: the files
and commands under the `<!-- own-data: NAME -->` markers are taken from
README.md itself (so the README cannot drift from what is tested), with
`build/release/bin/nmd` replaced by the binary under test and `../shared/data`
by the data folder. Then the outputs are checked with an independent BVH reader
(bvh_reader.py): the transfer is on the 31-joint CMU skeleton with the content
clip's frames; and a transfer with `--rig` onto a Mixamo-named copy of the rig
in metres at 30 fps has the rig's names, joint count and frame count, and
the same joint positions (in centimetres) as the plain transfer.
Usage: own_data_test.py NMD REPO DATA_DIR WORK_DIR"""
import os
import re
import shlex
import shutil
import subprocess
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bvh_reader  # noqa: E402

nmd, repo, data, work = (os.path.abspath(a) for a in sys.argv[1:5])
shutil.rmtree(work, ignore_errors=True)
os.makedirs(os.path.join(work, "out"))
readme = open(os.path.join(repo, "README.md")).read()
blocks = dict(re.findall(r"<!-- own-data: (\S+) -->\n```\w*\n(.*?)```", readme, re.S))
assert set(blocks) == {"labels.csv", "joints.csv", "commands"}, sorted(blocks)
for name in ("labels.csv", "joints.csv"):
    open(os.path.join(work, name), "w").write(blocks[name])


def run(line):
    args = [a.replace("../shared/data", data) for a in shlex.split(line)]
    if args[0] == "build/release/bin/nmd":
        args[0] = nmd
    r = subprocess.run(args, cwd=work, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"{line}: exit {r.returncode}\n{r.stdout}{r.stderr}")
    return r.stdout


outputs = [run(line) for line in blocks["commands"].strip().splitlines()]
assert len(outputs) == 3
assert "takes (rows: style, columns: content)" in outputs[0], outputs[0]
assert "joint map (--joints" in outputs[0] or "joint map (joints.csv" in outputs[0], outputs[0]

content = bvh_reader.read(os.path.join(data, "xia-test", "neutral_01_000.bvh"))
out = bvh_reader.read(os.path.join(work, "out", "neutral-walk-as-old.bvh"))
assert len(out.names) == 31 and out.names == content.names, len(out.names)
assert out.frames.shape == content.frames.shape, (out.frames.shape, content.frames.shape)
assert abs(out.frame_time - content.frame_time) < 1e-9
assert np.isfinite(out.frames).all()
# The transfer changed the motion (a model that returns its input fails here).
assert np.abs(out.frames - content.frames).max() > 1.0

# The same transfer written on a Mixamo-named rig in metres at 30 fps.
rig = bvh_reader.read(os.path.join(data, "xia-test", "neutral_01_000.bvh"))
rig.names = ["mixamorig:" + n for n in rig.names]
rig.offsets = [0.01 * o for o in rig.offsets]
rig.frame_time = 1.0 / 30.0
rig.frames = rig.frames[:1].copy()
rig.frames[0, :3] *= 0.01
rig_path = os.path.join(work, "my-rig.bvh")
bvh_reader.write(rig_path, rig)
line = blocks["commands"].strip().splitlines()[2]
on_rig = os.path.join("out", "neutral-walk-as-old-on-my-rig.bvh")
run(line.replace("out/neutral-walk-as-old.bvh", on_rig) + f" --rig {rig_path}")
r = bvh_reader.read(os.path.join(work, on_rig))
assert r.names == rig.names and len(r.names) == 31
assert abs(r.frame_time - 1.0 / 30.0) < 1e-12
duration = (content.frames.shape[0] - 1) * content.frame_time
assert abs(r.frames.shape[0] - (round(duration * 30) + 1)) <= 1, r.frames.shape
# Frame k at 30 fps is frame 4k of the 120 fps output (Frame Time 0.008333:
# within a millisecond), in metres.
p_rig = 100 * bvh_reader.positions(r)
p_out = bvh_reader.positions(out)[::4][:p_rig.shape[0]]
n = min(p_rig.shape[0], p_out.shape[0])
err = np.linalg.norm(p_rig[:n] - p_out[:n], axis=2)
print(f"--rig: {len(r.names)} joints, {r.frames.shape[0]} frames at 30 fps; "
      f"median joint difference {np.median(err):.3f} cm, max {err.max():.3f} cm")
assert np.median(err) < 0.5, np.median(err)
print("ok")
