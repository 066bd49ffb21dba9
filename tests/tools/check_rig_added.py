#!/usr/bin/env python3
"""Checks that a re-saved checkpoint only gained the rig (issue 12).

  check_rig_added.py OLD.safetensors NEW.safetensors [OLD NEW ...]

For each pair: every tensor of OLD is in NEW with the same dtype, shape and
bytes; every metadata key of OLD has the same value in NEW; whatever NEW has
beyond that is a rig entry (rig.*), or data.std_floor = 0.0001 where OLD had
none (the value a checkpoint without it is read with). Standard library only (json + struct), so
it runs without numpy or torch. Exit 0 when every pair passes, 1 otherwise.
"""
import json
import struct
import sys


def read(path):
    with open(path, "rb") as f:
        data = f.read()
    (n,) = struct.unpack("<Q", data[:8])
    header = json.loads(data[8:8 + n])
    meta = header.pop("__metadata__", {})
    body = data[8 + n:]
    tensors = {}
    for name, t in header.items():
        b, e = t["data_offsets"]
        tensors[name] = (t["dtype"], tuple(t["shape"]), body[b:e])
    return tensors, meta


def check(old_path, new_path):
    old, old_meta = read(old_path)
    new, new_meta = read(new_path)
    problems = []
    for name, t in old.items():
        if name not in new:
            problems.append(f"tensor {name} is gone")
        elif new[name] != t:
            problems.append(f"tensor {name} differs")
    for key, value in old_meta.items():
        if new_meta.get(key) != value:
            problems.append(f"metadata {key} differs")
    added = sorted(set(new) - set(old)) + sorted(set(new_meta) - set(old_meta))
    for name in added:
        # nmd export writes the std floor a checkpoint without it is read with
        # (io::read_feature_options: 1e-4, the old default): the same meaning, spelled out.
        if name == "data.std_floor" and name not in old and new_meta.get(name) == "0.0001":
            continue
        if not name.startswith("rig."):
            problems.append(f"{name} is new and not a rig entry")
    print(f"{new_path}: {len(old)} tensors and {len(old_meta)} metadata keys byte-identical; "
          f"added {', '.join(added) if added else 'nothing'}")
    for p in problems:
        print(f"  {p}")
    return not problems


def main(argv):
    if len(argv) < 2 or len(argv) % 2:
        print(__doc__.strip())
        return 1
    ok = all([check(argv[i], argv[i + 1]) for i in range(0, len(argv), 2)])
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
