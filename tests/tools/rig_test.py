"""`nmd convert --rig` checked from outside with an independent BVH reader
(bvh_reader.py): a Bandai-Namco clip renamed to Mixamo names, converted to
metres and to ZYX channels without position channels below the hips
(generated here), goes through the automatic joint maps back onto the
Bandai-Namco rig, and its joint positions must come back within 0.1 cm; the
other way, the result must be on the Mixamo rig (names, channels, frame time)
with the positions in metres. Then a rig of another topology is refused.
Usage: rig_test.py NMD DATA_DIR WORK_DIR"""
import os
import subprocess
import sys
import tarfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bvh_reader  # noqa: E402

nmd, data, work = sys.argv[1:4]
os.makedirs(work, exist_ok=True)

# A set-1 walk, taken from the archive every checkout has.
bandai = os.path.join(work, "bandai_walk.bvh")
with tarfile.open(os.path.join(data, "bandai-namco-1.tar.xz")) as tar:
    member = tar.getmember("bandai-namco-1/data/dataset-1_walk_normal_001.bvh")
    open(bandai, "wb").write(tar.extractfile(member).read())

MIXAMO = {"joint_Root": "mixamorig:Root", "Hips": "mixamorig:Hips", "Spine": "mixamorig:Spine",
          "Chest": "mixamorig:Spine1", "Neck": "mixamorig:Neck", "Head": "mixamorig:Head"}
for side, word in (("L", "Left"), ("R", "Right")):
    for b, m in (("Shoulder", "Shoulder"), ("UpperArm", "Arm"), ("LowerArm", "ForeArm"),
                 ("Hand", "Hand"), ("UpperLeg", "UpLeg"), ("LowerLeg", "Leg"), ("Foot", "Foot"),
                 ("Toes", "ToeBase")):
        MIXAMO[f"{b}_{side}"] = f"mixamorig:{word}{m}"

src = bvh_reader.read(bandai)
J, F = len(src.names), src.frames.shape[0]
# The Mixamo rig: metres, ZYX rotations, position channels on the two joints
# above the legs only (joint_Root and Hips), as exporters write them.
mix = bvh_reader.Bvh()
mix.names = [MIXAMO[n] for n in src.names]
mix.parents = list(src.parents)
mix.offsets = [0.01 * o for o in src.offsets]
mix.frame_time = src.frame_time
mix.channels = [(["Xposition", "Yposition", "Zposition"] if j < 2 else []) +
                ["Zrotation", "Yrotation", "Xrotation"] for j in range(J)]
rows = []
for f in range(F):
    row, col = [], 0
    for j in range(J):
        t, r = src.offsets[j].copy(), np.eye(3)
        for ch in src.channels[j]:
            v = src.frames[f, col]
            col += 1
            if ch.endswith("position"):
                t["XYZ".index(ch[0])] = v
            else:
                r = r @ bvh_reader.axis_matrix(ch[0], v)
        if j < 2:
            row += list(0.01 * t)
        row += list(bvh_reader.euler_from_matrix(r, "ZYX"))
    rows.append(row)
mix.frames = np.array(rows)
mixamo = os.path.join(work, "mixamo_metres.bvh")
bvh_reader.write(mixamo, mix)
p_src = bvh_reader.positions(src)
# The generator itself: the Mixamo file is the same motion in metres.
gen_err = np.abs(100 * bvh_reader.positions(bvh_reader.read(mixamo)) - p_src).max()
# (1e-5 cm: set 1's position channels below the hips differ from its OFFSETs by that much,
# and the Mixamo rig keeps the OFFSETs.)
assert gen_err < 1e-3, f"the generated Mixamo clip differs from the original by {gen_err} cm"


def run(*args, code=0):
    r = subprocess.run([nmd, "convert", *args], capture_output=True, text=True)
    if r.returncode != code:
        sys.exit(f"nmd convert {' '.join(args)}: exit {r.returncode}, expected {code}\n"
                 f"{r.stdout}{r.stderr}")
    return r.stderr


# Mixamo metres -> the Bandai-Namco rig.
back = os.path.join(work, "back_on_bandai.bvh")
run(mixamo, back, "--rig", bandai)
out = bvh_reader.read(back)
assert out.names == src.names, out.names[:5]
assert out.channels == src.channels
assert out.frames.shape == src.frames.shape, (out.frames.shape, src.frames.shape)
assert abs(out.frame_time - src.frame_time) < 1e-12
err = np.linalg.norm(bvh_reader.positions(out) - p_src, axis=2).max()
print(f"Mixamo metres -> Bandai-Namco rig: {J} joints, {F} frames, max joint error {err:.2e} cm")
assert err < 0.1, f"joint positions {err} cm from the original"

# Bandai-Namco -> the Mixamo rig at 60 fps: its names, channels and frame time.
mix60 = bvh_reader.read(mixamo)
mix60.frame_time = 1.0 / 60.0
mix60.frames = mix60.frames[:1]
rig60 = os.path.join(work, "mixamo_rig_60fps.bvh")
bvh_reader.write(rig60, mix60)
onto = os.path.join(work, "on_mixamo.bvh")
run(bandai, onto, "--rig", rig60)
m = bvh_reader.read(onto)
assert m.names == mix.names and m.channels == mix.channels
assert abs(m.frame_time - 1.0 / 60.0) < 1e-12
expect = round((F - 1) * src.frame_time * 60) + 1  # the clip's duration at 60 fps
assert abs(m.frames.shape[0] - expect) <= 1, (m.frames.shape[0], expect)
# Every other 60 fps frame is a 30 fps frame of the source: in metres.
p_m = 100 * bvh_reader.positions(m)[::2][:F]
err2 = np.linalg.norm(p_m - p_src[:p_m.shape[0]], axis=2).max()
print(f"Bandai-Namco -> Mixamo rig at 60 fps: {m.frames.shape[0]} frames, max joint error "
      f"{err2:.2e} cm")
assert err2 < 0.1, err2

# A rig of another topology is refused, naming the joint.
xia_rig = os.path.join(data, "xia-test", "angry_01_000.bvh")
msg = run(bandai, os.path.join(work, "no.bvh"), "--rig", xia_rig, code=1)
assert "joints" in msg and "same topology" in msg, msg
print("ok")
