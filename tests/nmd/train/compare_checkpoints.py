#!/usr/bin/env python3
"""Compares the tensors of two NMD checkpoints (safetensors) for the MPI tests.

usage: compare_checkpoints.py A B TOL [--differ]
       compare_checkpoints.py --meta A KEY VALUE
       compare_checkpoints.py --losses LOG_A LOG_B TOL ITERATIONS
Every tensor of A must be in B with the same shape, the integer ones (counters,
generator states, Adam's steps) equal, the wall time aside; without --differ the
largest |a - b| over all tensors (weights and Adam moments) must be <= TOL,
with --differ it must be > TOL (the files are not the same run).
Prints the largest difference and the tensor it is in; exits 1 on failure.
--meta: A's metadata KEY must be VALUE. --losses: the per-iteration loss lines
of two `nmd train --log-level debug` logs ("iteration i: rec ...") must exist
for iterations 1..ITERATIONS and agree to TOL, term by term."""
import re
import array
import json
import struct
import sys

FLOATS = {"F32": "f", "F64": "d"}  # array typecodes (little-endian hosts)


def read(path):
    with open(path, "rb") as f:
        raw = f.read()
    (n,) = struct.unpack("<Q", raw[:8])
    header = json.loads(raw[8 : 8 + n])
    data = raw[8 + n :]
    meta = header.pop("__metadata__", {})
    tensors = {}
    for name, t in header.items():
        lo, hi = t["data_offsets"]
        values = array.array(FLOATS.get(t["dtype"], "B"))
        values.frombytes(data[lo:hi])
        tensors[name] = (t["dtype"], t["shape"], values)
    return tensors, meta


def loss_lines(path):
    out = {}
    with open(path, errors="replace") as f:
        for line in f:
            m = re.search(r"iteration (\d+): (.*)$", line)
            if m:
                words = m.group(2).split()
                out[int(m.group(1))] = {k: float(v) for k, v in zip(words[::2], words[1::2])}
    return out


def compare_losses(log_a, log_b, tol, iterations):
    a, b = loss_lines(log_a), loss_lines(log_b)
    worst = 0.0
    for i in range(1, iterations + 1):
        if i not in a or i not in b:
            print(f"iteration {i}: no loss line in {log_a if i not in a else log_b}")
            return 1
        for k, v in a[i].items():
            worst = max(worst, abs(v - b[i][k]))
    print(f"losses of {iterations} iterations: largest difference {worst:.3g} (tolerance {tol:g})")
    return 0 if worst <= tol else 1


def main():
    if sys.argv[1] == "--meta":
        _, meta = read(sys.argv[2])
        got = meta.get(sys.argv[3])
        print(f"{sys.argv[3]} = {got}")
        return 0 if got == sys.argv[4] else 1
    if sys.argv[1] == "--losses":
        return compare_losses(sys.argv[2], sys.argv[3], float(sys.argv[4]), int(sys.argv[5]))
    a, _ = read(sys.argv[1])
    b, _ = read(sys.argv[2])
    tol = float(sys.argv[3])
    differ = "--differ" in sys.argv[4:]
    worst, where = 0.0, ""
    for name, (dtype, shape, x) in a.items():
        if name not in b or b[name][1] != shape:
            print(f"{name}: missing or shaped differently in {sys.argv[2]}")
            return 1
        if name == "train.elapsed_seconds" or (differ and name.startswith("train.")):
            continue  # --differ: the weights alone must have moved
        if dtype not in FLOATS:  # counters, generator states, Adam steps: exactly equal
            if not differ and x != b[name][2]:
                print(f"{name} differs")
                return 1
            continue
        d = max((abs(u - v) for u, v in zip(x, b[name][2])), default=0.0)
        if d > worst:
            worst, where = d, name
    print(f"largest difference {worst:.3g} in {where or '-'} (tolerance {tol:g})")
    ok = worst > tol if differ else worst <= tol
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
