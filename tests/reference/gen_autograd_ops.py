"""PyTorch reference values and gradients for the tape ops whose exact semantics
come from torch (bounds, eps clamps, stable softmax), for tests/autograd/ops_torch_test.cpp.

Each case stores its inputs (<case>_in<k>), fixed weights <case>_W, the output
<case>_y and the gradients <case>_g<k> of sum(W * y), in float64, laid out as the
C++ side lays them out (features in rows, samples in columns).

Writes tests/fixtures/autograd/ops_torch.txt.
Usage: /usr/bin/python3 tests/reference/gen_autograd_ops.py
"""
import os
import sys

import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from fixture_io import write_fixture  # noqa: E402

D, B = 4, 3


def main():
    torch.manual_seed(1)
    dt = torch.float64
    out = {}

    def case(name, fn, *inputs):
        leaves = [t.clone().requires_grad_(True) for t in inputs]
        y = fn(*leaves)
        y = y.reshape(1, 1) if y.dim() == 0 else (y.reshape(1, -1) if y.dim() == 1 else y)
        w = torch.randn_like(y)
        (w * y).sum().backward()
        for k, t in enumerate(inputs):
            out[f"{name}_in{k}"] = t
        out[f"{name}_W"] = w
        out[f"{name}_y"] = y.detach()
        for k, t in enumerate(leaves):
            out[f"{name}_g{k}"] = t.grad

    # clamp with entries exactly on both bounds (torch passes the gradient there).
    x = torch.randn(D, B, dtype=dt)
    x[0, 0], x[1, 1], x[2, 2] = -0.5, 0.75, 0.75
    case("clamp", lambda a: torch.clamp(a, -0.5, 0.75), x)

    # normalize with an all-zero column and a column below eps.
    x = torch.randn(D, B, dtype=dt)
    x[:, 0] = 0
    x[:, 1] *= 0.1 / x[:, 1].norm()
    case("normalize", lambda a: F.normalize(a, dim=0, eps=0.5), x)
    case("normalize_default", lambda a: F.normalize(a, dim=0), torch.randn(D, B, dtype=dt))

    # cosine similarity: a normal column, one column of a below eps, one of b below eps.
    a, b = torch.randn(D, B, dtype=dt), torch.randn(D, B, dtype=dt)
    a[:, 1] *= 1e-9
    b[:, 2] *= 1e-9
    case("cosine", lambda p, q: F.cosine_similarity(p, q, dim=0, eps=1e-8), a, b)
    case("cosine_big_eps", lambda p, q: F.cosine_similarity(p, q, dim=0, eps=2.0), torch.randn(D, B, dtype=dt),
         torch.randn(D, B, dtype=dt))

    # log_softmax and cross_entropy over classes in rows, with large logits.
    logits = 30 * torch.randn(D, B, dtype=dt)
    case("log_softmax", lambda z: torch.log_softmax(z, dim=0), logits)
    labels = torch.tensor([3, 0, 2])
    out["cross_entropy_labels"] = labels.to(dt)
    case("cross_entropy", lambda z: F.cross_entropy(z.t(), labels), logits)

    case("mse", lambda p, t: F.mse_loss(p, t), torch.randn(D, B, dtype=dt), torch.randn(D, B, dtype=dt))
    # The VAE terms, as the NMD reference writes them.
    mu, logvar, eps = torch.randn(D, B, dtype=dt), torch.randn(D, B, dtype=dt), torch.randn(D, B, dtype=dt)
    case("kl_normal", lambda m, lv: -0.5 * torch.sum(1 + lv - m.pow(2) - lv.exp()) / m.shape[1], mu, logvar)
    case("reparameterize", lambda m, lv, e: m + e * torch.exp(0.5 * lv), mu, logvar, eps)
    case("sigmoid", torch.sigmoid, 8 * torch.randn(D, B, dtype=dt))

    path = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "fixtures",
                                         "autograd", "ops_torch.txt"))
    write_fixture(path, out, comment=f"gen_autograd_ops.py, torch {torch.__version__}, float64")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
