"""Checks a safetensors file written by the C++ test "safetensors files written
by C++ read in Python": the tensors hold known functions of their indices, so
this script recomputes them in PyTorch's row-major convention and exits 1 on any
difference. Usage: python3 read_safetensors.py FILE
"""
import sys

import torch

from safetensors_py import load


def main(path):
    tensors, metadata = load(path)
    # weight[i, j] = 0.25 * (i * cols + j) - 1: PyTorch's arange in row-major order.
    expected = {
        "main_decoder.out.weight": (torch.arange(5 * 3, dtype=torch.float32) * 0.25 - 1).reshape(5, 3),
        "main_decoder.out.bias": torch.arange(5, dtype=torch.float32) * -0.5,
        "stats.mean": (torch.arange(2 * 4, dtype=torch.float64) / 3).reshape(2, 4),
        "step": torch.tensor([7, -3, 1 << 40], dtype=torch.int64),
    }
    ok = True
    for name, want in expected.items():
        got = tensors.get(name)
        if got is None or got.dtype != want.dtype or got.shape != want.shape or not torch.equal(got, want):
            print(f"{name}: got {got}, expected {want}")
            ok = False
    if set(tensors) != set(expected):
        print(f"tensor names {sorted(tensors)}")
        ok = False
    want_meta = {"config": '{"hidden": 128}', "styles": "normal,\u00e9l\u00e9gant\n\"quoted\""}
    if metadata != want_meta:
        print(f"metadata {metadata!r}, expected {want_meta!r}")
        ok = False
    print("ok" if ok else "MISMATCH")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
