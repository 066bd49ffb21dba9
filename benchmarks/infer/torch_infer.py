"""The inference library next to PyTorch's CPU forward of the same model, in one run.

Runs nmd_bench_infer --json (one thread), then builds the same modules in
PyTorch (nn.LSTM, nn.GRU, nn.Linear with the checkpoint's weights, read by the
independent reader tests/reference/safetensors_py.py), and times, with torch.set_num_threads(1) under no_grad, batch 1:
  - transfer of one T-frame clip (z-scores, E_C, G_M, de-normalisation and
    quaternion normalisation: the work of one window);
  - the style code of one T-frame clip;
  - a stream frame, done the way the C++ stream does it (the content LSTM of the
    ceil(T/hop) windows in flight steps once per frame as one batch, a window's
    decoder runs the frame it ends), amortised over a hop (the median over
    hop-frame cycles of their mean cost);
  - the same for N = 1, 8, 64, 256 characters at once (nmd::infer::StreamBatch):
    one LSTM step over the N ceil(T/hop) windows in flight, and the N windows
    that end on a frame decoded as one GRU batch (the characters' windows in
    step: PyTorch's best case, one call per hop), per character.
Prints both medians and the ratio PyTorch / NMD. The machine is shared: quote ratios.

Usage: /usr/bin/python3 benchmarks/infer/torch_infer.py [--bench PATH] [--model PATH] [--reps N]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time

import torch

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "tests", "reference"))
from safetensors_py import load  # noqa: E402


class TorchNmd(torch.nn.Module):
    """E_C (mu head), E_S and G_M of the NMD model, PyTorch's modules and names."""

    def __init__(self, path):
        super().__init__()
        tensors, meta = load(path)
        cfg = lambda k, d=None: int(meta.get("config." + k, d))  # noqa: E731
        self.D, self.T, self.H = cfg("features"), cfg("frames"), cfg("hidden")
        self.C, self.S, self.n = cfg("content_dim"), cfg("style_dim"), cfg("content_segments", 1)
        D, H, C, S = self.D, self.H, self.C, self.S
        self.content_lstm = torch.nn.LSTM(D, H)
        self.mu = torch.nn.Linear(H, C)
        self.style_lstm = torch.nn.LSTM(D, H)
        self.style_out = torch.nn.Linear(H, S)
        self.init = torch.nn.Linear(C + S, H)
        self.gru = torch.nn.GRU(C + S, H)
        self.out = torch.nn.Linear(H, D)
        names = {"content_lstm": "content_encoder.lstm", "mu": "content_encoder.mu",
                 "style_lstm": "style_encoder.lstm", "style_out": "style_encoder.out",
                 "init": "main_decoder.init", "gru": "main_decoder.gru", "out": "main_decoder.out"}
        with torch.no_grad():
            for module, prefix in names.items():
                for pname, p in getattr(self, module).named_parameters():
                    p.copy_(tensors[prefix + "." + pname].reshape(p.shape))
        self.mean = tensors["normalization.mean"].reshape(D)
        self.std = tensors["normalization.std"].reshape(D)

    def encode_style(self, clip):  # T x D raw quaternions -> S
        y, _ = self.style_lstm(((clip - self.mean) / self.std)[:, None, :])
        z = self.style_out(y[-1, 0])
        return z / z.norm().clamp_min(1e-12)

    def content_codes(self, hidden):  # hidden states at the segment ends, n x H -> n x C
        return self.mu(hidden)

    def decode(self, codes, style):  # n x C, S -> T x D unit quaternions
        L = self.T // self.n
        inp = torch.cat([codes, style.expand(self.n, self.S)], 1).repeat_interleave(L, 0)
        h0 = torch.tanh(self.init(inp[:1]))[None]
        y, _ = self.gru(inp[:, None, :], h0)
        q = (self.out(y[:, 0]) * self.std + self.mean).view(self.T, -1, 4)
        return (q / q.norm(dim=2, keepdim=True)).view(self.T, self.D)

    def decode_batch(self, codes, style):  # N x n x C, N x S -> T x N x D, N windows at once
        N, L = codes.shape[0], self.T // self.n
        inp = torch.cat([codes, style[:, None, :].expand(N, self.n, self.S)], 2)
        inp = inp.repeat_interleave(L, 1).transpose(0, 1)  # T x N x (C+S)
        h0 = torch.tanh(self.init(inp[:1]))
        y, _ = self.gru(inp, h0)
        q = (self.out(y) * self.std + self.mean).view(self.T, N, -1, 4)
        return (q / q.norm(dim=3, keepdim=True)).view(self.T, N, self.D)

    def transfer(self, clip, style):  # one window, T x D -> T x D
        y, _ = self.content_lstm(((clip - self.mean) / self.std)[:, None, :])
        L = self.T // self.n
        return self.decode(self.content_codes(y[L - 1::L, 0]), style)


def time_us(fn, reps):
    for _ in range(10):
        fn()
    us = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        us.append((time.perf_counter() - t0) * 1e6)
    return statistics.median(us), min(us)


def torch_stream_frame_us(m, clip, hop, frames):
    """Per-frame cost of the C++ stream's algorithm in PyTorch, amortised over a
    hop as nmd_bench_infer does it: the median over hop-frame cycles of their mean."""
    T, n, L = m.T, m.n, m.T // m.n
    slots = -(-T // hop)
    h = torch.zeros(1, slots, m.H)
    c = torch.zeros(1, slots, m.H)
    seg = torch.zeros(slots, n, m.H)
    starts = [-1] * slots
    style = m.encode_style(clip[:T])
    per_frame = []
    for t in range(frames):
        frame = clip[t % clip.shape[0]]
        t0 = time.perf_counter()
        if t % hop == 0:
            w = (t // hop) % slots
            starts[w] = t
            h[0, w] = 0
            c[0, w] = 0
        x = ((frame - m.mean) / m.std).expand(1, slots, m.D)
        y, (h, c) = m.content_lstm(x, (h, c))
        for w in range(slots):
            if starts[w] < 0:
                continue
            p = t - starts[w]
            if (p + 1) % L == 0:
                seg[w, (p + 1) // L - 1] = h[0, w]
            if p == T - 1:
                m.decode(m.content_codes(seg[w]), style)
        if t >= T:
            per_frame.append((time.perf_counter() - t0) * 1e6)
    cycles = [sum(per_frame[i:i + hop]) / hop for i in range(0, len(per_frame) - hop + 1, hop)]
    return statistics.median(cycles)


def torch_batch_frame_us(m, clip, hop, frames, N):
    """torch_stream_frame_us for N characters stepped together, per character:
    window q = i slots + w of character i in one LSTM batch, the N windows that
    end on a frame decoded as one GRU batch. Character i plays the clip from
    frame 5 i, as nmd_bench_infer's batches do."""
    T, n, L = m.T, m.n, m.T // m.n
    slots = -(-T // hop)
    h = torch.zeros(1, N * slots, m.H)
    c = torch.zeros(1, N * slots, m.H)
    seg = torch.zeros(N, slots, n, m.H)
    starts = [-1] * slots
    style = m.encode_style(clip[:T]).expand(N, m.S)
    rows = torch.arange(N) * 5
    per_frame = []
    for t in range(frames):
        frames_now = clip[(rows + t) % clip.shape[0]]  # N x D
        t0 = time.perf_counter()
        if t % hop == 0:
            w = (t // hop) % slots
            starts[w] = t
            h[0, w::slots] = 0
            c[0, w::slots] = 0
        x = ((frames_now - m.mean) / m.std).repeat_interleave(slots, 0)[None]
        y, (h, c) = m.content_lstm(x, (h, c))
        hv = h[0].view(N, slots, m.H)
        for w in range(slots):
            if starts[w] < 0:
                continue
            p = t - starts[w]
            if (p + 1) % L == 0:
                seg[:, w, (p + 1) // L - 1] = hv[:, w]
            if p == T - 1:
                m.decode_batch(m.content_codes(seg[:, w]), style)
        if t >= T:
            per_frame.append((time.perf_counter() - t0) * 1e6 / N)
    cycles = [sum(per_frame[i:i + hop]) / hop for i in range(0, len(per_frame) - hop + 1, hop)]
    return statistics.median(cycles)


def find_bench(path):
    if path:
        return path
    for build in ("release", "infer", "bench"):
        p = os.path.join(ROOT, "build", build, "benchmarks", "infer", "nmd_bench_infer")
        if os.path.exists(p):
            return p
    sys.exit("torch_infer.py: nmd_bench_infer not found; build it or pass --bench PATH")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bench", default="")
    ap.add_argument("--model", default=os.path.join(ROOT, "docs", "models", "nmd-bandai2.safetensors"))
    ap.add_argument("--reps", type=int, default=2000)
    args = ap.parse_args()

    ours = json.loads(subprocess.run(
        [find_bench(args.bench), "--json", "--model", args.model, "--reps", str(args.reps)],
        check=True, capture_output=True, text=True).stdout)

    torch.set_num_threads(1)
    m = TorchNmd(args.model).eval()
    torch.manual_seed(0)
    q = torch.nn.functional.normalize(torch.randn(400, m.D // 4, 4), dim=2)
    clip = q.view(400, m.D)
    with torch.no_grad():
        style = m.encode_style(clip[:m.T])
        t_transfer = time_us(lambda: m.transfer(clip[:m.T], style), args.reps)
        t_style = time_us(lambda: m.encode_style(clip[:m.T]), args.reps)
        t_frame = torch_stream_frame_us(m, clip, ours["hop"], max(400, args.reps // 2))
        t_batches = {b["characters"]: torch_batch_frame_us(m, clip, ours["hop"], 12 * m.T, b["characters"])
                     for b in ours.get("batches", [])}

    print(f"NMD inference, batch 1, one thread: {os.path.basename(args.model)} "
          f"(D={m.D} T={m.T} H={m.H} n={m.n}); PyTorch {torch.__version__} set_num_threads(1), no_grad; "
          f"{args.reps} reps, medians")
    hdr = f"{'':34} | {'PyTorch us':>10} | {'NMD us':>8} | {'x faster':>8}"
    print(hdr)
    print("-" * len(hdr))
    rows = [(f"transfer of one {m.T}-frame clip", t_transfer[0], ours["transfer_clip_us"]),
            (f"style code of one {m.T}-frame clip", t_style[0], ours["style_clip_us"]),
            (f"stream, per frame (hop {ours['hop']})", t_frame, ours["stream_frame_amortised_us"])]
    for name, t, n in rows:
        print(f"{name:34} | {t:>10.1f} | {n:>8.1f} | {t / n:>7.1f}x")
    for b in ours.get("batches", []):
        N = b["characters"]
        t, n = t_batches[N], b["character_amortised_us"]
        print(f"{'stream batch, N = ' + str(N) + ', per char':34} | {t:>10.2f} | {n:>8.2f} | {t / n:>7.1f}x")
    for b in ours.get("batches", []):
        print(f"NMD stream batch of {b['characters']}: per character per frame median "
              f"{b['character_median_us']:.2f} us, p99 {b['character_p99_us']:.2f} us, "
              f"max {b['character_max_us']:.2f} us; per push median {b['frame_median_us']:.1f} us, "
              f"p99 {b['frame_p99_us']:.1f} us, max {b['frame_max_us']:.1f} us; {b['bytes'] / 1e6:.2f} MB")
    print(f"NMD stream frames (delay {ours['delay']}): median {ours['stream_frame_median_us']:.2f} us, "
          f"mean {ours['stream_frame_mean_us']:.2f} us, "
          f"frames that decode a window {ours['stream_window_frame_us']:.1f} us, "
          f"p99 {ours['stream_frame_p99_us']:.1f} us, max {ours['stream_frame_max_us']:.1f} us; "
          f"300-frame clip {ours['transfer_300_us'] / 1e3:.2f} ms")
    if "burst_frame_median_us" in ours:
        # The same stream decoding each window on its last frame (StreamOptions::spread = false).
        print(f"NMD stream, each window decoded on its last frame: median {ours['burst_frame_median_us']:.2f} us, "
              f"amortised {ours['burst_frame_amortised_us']:.2f} us, "
              f"frames that decode a window {ours['burst_window_frame_us']:.1f} us, "
              f"p99 {ours['burst_frame_p99_us']:.1f} us, max {ours['burst_frame_max_us']:.1f} us")
    if "stream_frame_phase_us" in ours:
        # The mean per frame estimated by phase (the mean over frame phases mod hop of each phase's
        # median): robust to pushes the loaded machine deschedules; and the ungathered stream.
        phases = ", ".join(f"N = {b['characters']} {b['character_phase_us']:.2f}" for b in ours["batches"])
        print(f"NMD mean per frame by phase: stream {ours['stream_frame_phase_us']:.2f} us; "
              f"batches, per character: {phases} us; products {ours.get('product_isa', '?')}")
        print(f"NMD stream, at most ceil(n / hop) segments a frame (gather_below = 0): median "
              f"{ours['even_frame_median_us']:.2f} us, amortised {ours['even_frame_amortised_us']:.2f} us, "
              f"by phase {ours['even_frame_phase_us']:.2f} us, p99 {ours['even_frame_p99_us']:.1f} us, "
              f"max {ours['even_frame_max_us']:.1f} us")
    if ours.get("lock_frame_median_us", 0) > 0:
        # The stream's foot lock, both legs locked on every frame (its worst case).
        print(f"NMD stream foot lock: per frame median {ours['lock_frame_median_us']:.2f} us, "
              f"p99 {ours['lock_frame_p99_us']:.2f} us, max {ours['lock_frame_max_us']:.1f} us; "
              f"stream + lock per frame median {ours['locked_stream_frame_median_us']:.2f} us, "
              f"p99 {ours['locked_stream_frame_p99_us']:.1f} us")
    print(f"NMD memory: model {ours['weight_bytes'] / 1e6:.2f} MB, a session {ours['session_bytes'] / 1e3:.0f} kB, "
          f"a stream {ours['stream_bytes'] / 1e3:.0f} kB")


if __name__ == "__main__":
    main()
