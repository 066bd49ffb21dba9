"""Writes the PyTorch reference fixtures of the LSTM, GRU and Linear layers.

Run with Debian's python3-torch:  /usr/bin/python3 tests/reference/gen_rnn.py
Writes tests/fixtures/rnn/<case>.txt. Each holds the parameters (PyTorch names),
the input, the initial states, the outputs, the final states, the weights of a
fixed random reduction L = sum(y*wy) + sum(h_n*wh) [+ sum(c_n*wc)] and the
gradient of L with respect to every parameter, the input and the initial states.
Sequences are stored in our column layout: X[:, t*B + b] = torch_x[t, b, :]
(I x (T*B)); states H x B. Parameters are drawn in float32 with PyTorch's default
initialisation and the computation runs in float64, so the C++ side reads the
same float inputs and compares with an exact reference.
"""
import os

import torch

from fixture_io import write_fixture

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "fixtures", "rnn")


def seq_to_cols(x):  # [T, B, D] -> D x (T*B)
    T, B, D = x.shape
    return x.reshape(T * B, D).t()


def rnn_case(kind, name, I, H, B, T, with_state, constant=False, seed=0):
    torch.manual_seed(seed)
    cls = torch.nn.LSTM if kind == "lstm" else torch.nn.GRU
    m = cls(I, H, num_layers=1, batch_first=False).double()
    # Draw the input as float32 values so both sides start from identical numbers.
    if constant:
        xc = torch.randn(B, I).float().double().requires_grad_(True)
        x = xc.unsqueeze(0).expand(T, B, I)
    else:
        xc = torch.randn(T, B, I).float().double().requires_grad_(True)
        x = xc
    h0 = torch.randn(1, B, H).float().double().requires_grad_(True)
    c0 = torch.randn(1, B, H).float().double().requires_grad_(True)
    with torch.no_grad():
        for p in m.parameters():
            p.copy_(p.float().double())
    if kind == "lstm":
        out, (hn, cn) = m(x, (h0, c0)) if with_state else m(x)
    else:
        out, hn = m(x, h0) if with_state else m(x)
        cn = None
    wy = torch.randn(T, B, H).double()
    wh = torch.randn(1, B, H).double()
    wc = torch.randn(1, B, H).double()
    loss = (out * wy).sum() + (hn * wh).sum()
    if cn is not None:
        loss = loss + (cn * wc).sum()
    loss.backward()
    t = {}
    for pname, p in m.named_parameters():
        t[pname] = p.detach() if p.dim() == 2 else p.detach().reshape(-1, 1)
    t["x"] = xc.detach().t() if constant else seq_to_cols(xc.detach())
    if with_state:
        t["h0"] = h0[0].detach().t()
        if kind == "lstm":
            t["c0"] = c0[0].detach().t()
    t["y"] = seq_to_cols(out.detach())
    t["h_n"] = hn[0].detach().t()
    if cn is not None:
        t["c_n"] = cn[0].detach().t()
    t["wy"] = seq_to_cols(wy)
    t["wh"] = wh[0].t()
    if cn is not None:
        t["wc"] = wc[0].t()
    for pname, p in m.named_parameters():
        t["grad_" + pname] = p.grad if p.dim() == 2 else p.grad.reshape(-1, 1)
    t["grad_x"] = xc.grad.t() if constant else seq_to_cols(xc.grad)
    if with_state:
        t["grad_h0"] = h0.grad[0].t()
        if kind == "lstm":
            t["grad_c0"] = c0.grad[0].t()
    shape = torch.tensor([[I, H, B, T, int(with_state), int(constant)]]).double()
    t = {"shape": shape, **t}
    write_fixture(os.path.join(OUT, name + ".txt"), t,
                  comment=f"{kind} I={I} H={H} B={B} T={T} with_state={with_state} "
                          f"constant_input={constant}; shape = [I, H, B, T, with_state, constant]")


def linear_case(name, I, O, N, seed=0):
    torch.manual_seed(seed)
    m = torch.nn.Linear(I, O).double()
    with torch.no_grad():
        for p in m.parameters():
            p.copy_(p.float().double())
    x = torch.randn(N, I).float().double().requires_grad_(True)
    y = m(x)
    wy = torch.randn(N, O).double()
    (y * wy).sum().backward()
    write_fixture(os.path.join(OUT, name + ".txt"), {
        "shape": torch.tensor([[I, O, N]]).double(),
        "weight": m.weight.detach(), "bias": m.bias.detach().reshape(-1, 1),
        "x": x.detach().t(), "y": y.detach().t(), "wy": wy.t(),
        "grad_weight": m.weight.grad, "grad_bias": m.bias.grad.reshape(-1, 1),
        "grad_x": x.grad.t(),
    }, comment=f"linear I={I} O={O} N={N}; shape = [I, O, N]; L = sum(y * wy)")


def main():
    cases = [  # (name suffix, I, H, B, T, with_state, constant)
        ("I5_H7_B3_T4_state", 5, 7, 3, 4, True, False),
        ("I5_H7_B1_T4_state", 5, 7, 1, 4, True, False),
        ("I4_H6_B2_T1_state", 4, 6, 2, 1, True, False),
        ("I3_H5_B2_T32", 3, 5, 2, 32, False, False),
        ("I6_H8_B4_T5", 6, 8, 4, 5, False, False),
        ("I5_H7_B3_T6_const_state", 5, 7, 3, 6, True, True),
    ]
    for kind in ("lstm", "gru"):
        for k, (suffix, I, H, B, T, st, const) in enumerate(cases):
            rnn_case(kind, f"{kind}_{suffix}", I, H, B, T, st, const, seed=10 * k + (kind == "gru"))
    linear_case("linear_I5_O7_N3", 5, 7, 3, seed=1)
    linear_case("linear_I1_O4_N1", 1, 4, 1, seed=2)
    linear_case("linear_I16_O9_N10", 16, 9, 10, seed=3)


if __name__ == "__main__":
    main()
