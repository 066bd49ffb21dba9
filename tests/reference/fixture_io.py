"""Writer of the text fixtures read by tests/common/fixture.hpp.

Each tensor is written as a header line `tensor <name> <rows> <cols>` followed by
its values in row-major order with 17 significant digits (exact for float32 and
float64). 0-D tensors are 1 x 1, 1-D tensors of n entries are n x 1.
"""
import os


def _as_2d(t):
    import torch
    t = torch.as_tensor(t).detach().to("cpu")
    if t.dim() == 0:
        t = t.reshape(1, 1)
    elif t.dim() == 1:
        t = t.reshape(-1, 1)
    elif t.dim() > 2:
        raise ValueError(f"fixture tensors are 2-D at most, got shape {tuple(t.shape)}")
    return t.double()


def write_fixture(path, tensors, comment=""):
    """tensors: a dict name -> tensor (or number); written in insertion order."""
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    with open(path, "w") as f:
        f.write("# nmd fixture v1\n")
        for line in comment.splitlines():
            f.write(f"# {line}\n")
        for name, value in tensors.items():
            if any(c.isspace() for c in name):
                raise ValueError(f"fixture tensor names cannot contain spaces: {name!r}")
            t = _as_2d(value)
            rows, cols = t.shape
            f.write(f"tensor {name} {rows} {cols}\n")
            for r in range(rows):
                f.write(" ".join(f"{float(v):.17g}" for v in t[r].tolist()) + "\n")
