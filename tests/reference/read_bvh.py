"""An independent BVH reader (plain Python, no project code) used by the tests to
check that files the project writes are well-formed: it parses the hierarchy,
counts channels, checks that every frame has exactly that many finite numbers and
that `Frames:` matches. Prints `ok <joints> <channels> <frames> <frame_time>` or
exits 1 with the reason.

usage: read_bvh.py FILE.bvh
"""
import math
import sys


def read(path):
    with open(path) as f:
        tokens_lines = f.read().split("\n")
    words = []
    motion_at = None
    for i, line in enumerate(tokens_lines):
        if line.strip() == "MOTION":
            motion_at = i
            break
        words.extend(line.split())
    if motion_at is None:
        raise ValueError("no MOTION section")
    joints, channels, depth, i = [], 0, 0, 0
    if not words or words[0] != "HIERARCHY":
        raise ValueError("no HIERARCHY")
    i = 1
    while i < len(words):
        w = words[i]
        if w in ("ROOT", "JOINT"):
            joints.append(words[i + 1])
            i += 2
        elif w == "End":
            if words[i + 1] != "Site":
                raise ValueError("End without Site")
            i += 2
        elif w == "OFFSET":
            [float(x) for x in words[i + 1:i + 4]]
            i += 4
        elif w == "CHANNELS":
            n = int(words[i + 1])
            names = words[i + 2:i + 2 + n]
            for c in names:
                if c not in ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"):
                    raise ValueError(f"unknown channel {c}")
            channels += n
            i += 2 + n
        elif w == "{":
            depth += 1
            i += 1
        elif w == "}":
            depth -= 1
            i += 1
        else:
            raise ValueError(f"unexpected word {w!r} in the hierarchy")
    if depth != 0:
        raise ValueError("unbalanced braces")
    rest = [l for l in tokens_lines[motion_at + 1:] if l.strip()]
    frames = int(rest[0].split(":")[1])
    frame_time = float(rest[1].split(":")[1])
    data = rest[2:]
    if len(data) != frames:
        raise ValueError(f"Frames: {frames} but {len(data)} frame lines")
    for k, line in enumerate(data):
        vals = [float(x) for x in line.split()]
        if len(vals) != channels:
            raise ValueError(f"frame {k}: {len(vals)} values, {channels} channels")
        if not all(math.isfinite(v) for v in vals):
            raise ValueError(f"frame {k}: a value is not finite")
    return len(joints), channels, frames, frame_time


if __name__ == "__main__":
    try:
        j, c, f, t = read(sys.argv[1])
    except Exception as e:  # noqa: BLE001 - any failure is a malformed file
        print(f"bad {sys.argv[1]}: {e}")
        sys.exit(1)
    print(f"ok {j} {c} {f} {t:.9g}")
