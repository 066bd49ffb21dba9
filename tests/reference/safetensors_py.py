"""An independent safetensors reader and writer in plain Python (json + struct +
torch), standing in for the `safetensors` package, which Debian does not ship.
Written from the format description, not from our C++ code, so the C++ reader
and writer are checked against a second implementation.
"""
import json
import struct

import torch

DTYPES = {"F32": (torch.float32, "<f", 4), "F64": (torch.float64, "<d", 8), "I64": (torch.int64, "<q", 8)}
NAMES = {torch.float32: "F32", torch.float64: "F64", torch.int64: "I64"}


def load(path):
    """Returns (tensors: dict name -> torch tensor, metadata: dict)."""
    with open(path, "rb") as f:
        raw = f.read()
    (n,) = struct.unpack("<Q", raw[:8])
    header = json.loads(raw[8:8 + n].decode("utf-8"))
    data = raw[8 + n:]
    metadata = header.pop("__metadata__", {})
    tensors = {}
    covered = 0
    for name, info in sorted(header.items(), key=lambda kv: kv[1]["data_offsets"][0]):
        begin, end = info["data_offsets"]
        assert begin == covered, f"{name}: gap or overlap at {begin}"
        covered = end
        dtype, fmt, size = DTYPES[info["dtype"]]
        count = 1
        for d in info["shape"]:
            count *= d
        assert end - begin == count * size, f"{name}: byte length"
        values = struct.unpack("<" + fmt[1] * count, data[begin:end])
        tensors[name] = torch.tensor(values, dtype=dtype).reshape(info["shape"])
    assert covered == len(data), "data area not covered exactly"
    return tensors, metadata


def save(path, tensors, metadata=None):
    """tensors: dict name -> torch tensor (F32, F64, I64), written in sorted name order."""
    header = {}
    if metadata:
        header["__metadata__"] = metadata
    blobs = []
    offset = 0
    for name in sorted(tensors):
        t = tensors[name].contiguous()
        fmt = DTYPES[NAMES[t.dtype]][1]
        blob = struct.pack("<" + fmt[1] * t.numel(), *t.flatten().tolist())
        header[name] = {"dtype": NAMES[t.dtype], "shape": list(t.shape),
                        "data_offsets": [offset, offset + len(blob)]}
        blobs.append(blob)
        offset += len(blob)
    text = json.dumps(header, ensure_ascii=False).encode("utf-8")
    text += b" " * (-len(text) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(text)))
        f.write(text)
        for b in blobs:
            f.write(b)
