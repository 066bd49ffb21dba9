"""Reference run of torch.optim.Adam + StepLR + clip_grad_norm_ for the C++ optimiser test.

A tiny regression in float64, laid out as the C++ side lays it out (features in
rows, samples in columns): P = W2 tanh(W1 X + b1) + b2, loss = mse(P, Y).
Two parameter groups: {W1, b1} with lr 1e-3 and no weight decay, {W2, b2} with
lr 5e-3 and L2 weight decay 0.01. Each step: zero_grad, backward, clip_grad_norm_
(max_norm chosen so some steps clip and some do not), Adam step, StepLR step.

Writes tests/fixtures/optim/adam_steplr.txt. Usage: /usr/bin/python3 tests/reference/gen_optim.py
"""
import os
import sys

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from fixture_io import write_fixture  # noqa: E402

STEPS = 20
SNAPSHOT_EVERY = 5
LRS = (1e-3, 5e-3)
WEIGHT_DECAY = (0.0, 0.01)
BETAS = (0.9, 0.999)
EPS = 1e-8
STEP_SIZE = 4
GAMMA = 0.7  # not a power of two, so the chained and the closed-form lrs differ in the last bits
MAX_NORM = 3.6
D, H, O, N = 3, 4, 2, 16


def main():
    torch.manual_seed(0)
    dt = torch.float64
    x = torch.randn(D, N, dtype=dt)
    y = torch.sin(torch.randn(O, D, dtype=dt) @ x) + 0.1 * torch.randn(O, N, dtype=dt)
    params = {
        "W1": torch.randn(H, D, dtype=dt) * 0.8,
        "b1": torch.randn(H, 1, dtype=dt) * 0.1,
        "W2": torch.randn(O, H, dtype=dt) * 0.8,
        "b2": torch.randn(O, 1, dtype=dt) * 0.1,
    }
    out = {"X": x, "Y": y}
    for name, p in params.items():
        out[f"init_{name}"] = p.clone()
        p.requires_grad_(True)
    out["hyper"] = torch.tensor([LRS[0], LRS[1], WEIGHT_DECAY[0], WEIGHT_DECAY[1], BETAS[0], BETAS[1],
                                 EPS, STEP_SIZE, GAMMA, MAX_NORM, STEPS], dtype=dt)

    opt = torch.optim.Adam(
        [
            {"params": [params["W1"], params["b1"]], "lr": LRS[0], "weight_decay": WEIGHT_DECAY[0]},
            {"params": [params["W2"], params["b2"]], "lr": LRS[1], "weight_decay": WEIGHT_DECAY[1]},
        ],
        betas=BETAS,
        eps=EPS,
    )
    sched = torch.optim.lr_scheduler.StepLR(opt, step_size=STEP_SIZE, gamma=GAMMA)

    losses, norms, lrs = [], [], []
    for step in range(1, STEPS + 1):
        opt.zero_grad()
        pred = params["W2"] @ torch.tanh(params["W1"] @ x + params["b1"]) + params["b2"]
        loss = torch.mean((pred - y) ** 2)
        loss.backward()
        total = torch.nn.utils.clip_grad_norm_(list(params.values()), MAX_NORM)
        opt.step()
        sched.step()
        losses.append(loss.item())
        norms.append(total.item())
        lrs.append([g["lr"] for g in opt.param_groups])
        if step % SNAPSHOT_EVERY == 0:
            for name, p in params.items():
                out[f"step{step}_{name}"] = p.detach().clone()
    clipped = sum(n > MAX_NORM for n in norms)
    if not 0 < clipped < STEPS:
        raise SystemExit(f"max_norm {MAX_NORM} clips {clipped} of {STEPS} steps; pick one that clips some")
    out["loss"] = torch.tensor(losses, dtype=dt)
    out["total_norm"] = torch.tensor(norms, dtype=dt)
    out["lr"] = torch.tensor(lrs, dtype=dt)  # STEPS x 2: the group lrs after each scheduler step
    for name, p in params.items():
        st = opt.state[p]
        out[f"exp_avg_{name}"] = st["exp_avg"]
        out[f"exp_avg_sq_{name}"] = st["exp_avg_sq"]
        out[f"adam_step_{name}"] = torch.tensor(float(st["step"]), dtype=dt)

    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "fixtures", "optim", "adam_steplr.txt")
    write_fixture(os.path.normpath(path), out,
                  comment=f"gen_optim.py, torch {torch.__version__}: Adam (2 groups) + StepLR + clip_grad_norm_, "
                          f"{STEPS} steps, {clipped} clipped")
    print(f"wrote {os.path.normpath(path)}: {clipped}/{STEPS} steps clipped, final loss {losses[-1]:.6g}")


if __name__ == "__main__":
    main()
