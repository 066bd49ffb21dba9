#!/usr/bin/python3
"""Writes the fixtures of whole NMD training iterations (tests/fixtures/nmd/) that
tests/nmd/train_step_test.cpp replays in the C++ engine: a tiny model in float64,
its initial weights, two iterations' batches, eps and triplets (our layout),
every loss term, every pre-clip gradient of the first iteration, the pre-clip
gradient norms and the parameters after each iteration.

  /usr/bin/python3 tests/reference/gen_nmd_step.py [--out-dir tests/fixtures/nmd]

Files: step_tiny.txt (the full model, two iterations, both phases clipped, the
clamp of the adversarial term not active), step_tiny_no_neutral.txt (ablation
without G_N), step_tiny_no_clustering.txt (ablation without L_sty/L_cont, with
tau small enough that the clamp is active and the adversarial term sends no
gradient), step_tiny_segments.txt (4 content codes per window), step_tiny_levers.txt (4
codes, the supervised contrastive L_cont, the velocity term and the KL per
window), step_tiny_cross_style.txt (4 codes, that L_cont with its positives in
other styles only), step_tiny_swap.txt (4 codes, the swapped-code term with the
supervised contrastive L_cont), step_tiny_swap_keep.txt (the same with its
keep-the-content part weighed 0.25, --swap-keep), step_tiny_swap_fixed.txt (the
swap with its re-encoders fixed, --swap-fixed-encoders), step_tiny_style_partner.txt
(each window decoded with the style code of a same-style window, with the
velocity term, --rec-style-partner), step_tiny_style_adv.txt (4 codes, the style
adversary's phase and confusion term, with the supervised contrastive L_cont),
step_tiny_style_adv_steps.txt (the same with three steps of D per iteration),
step_tiny_foot.txt (the foot-speed term: a two-legged skeleton over the 3
rotating joints, its statistics, and each iteration's contacts, with 4 codes
and the supervised contrastive L_cont; two iterations and the Adam steps).
step_tiny_contacts.txt (4 codes, the contact rows' own MSE, --w-contact).
The ablations, the segments, the levers, the cross-style, the swap and the
style-adversary cases start from step_tiny.txt's initial weights (the last
also stores the initial weights of its classifier D).
"""
import argparse
import dataclasses
import os
import sys

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from fixture_io import write_fixture  # noqa: E402
from nmd_reference import (Nmd, NmdConfig, make_optimizers, make_style_optimizer,
                           random_triplets,  # noqa: E402
                           to_columns, train_iteration)

# Odd, distinct sizes so a swapped dimension cannot pass unnoticed.
TINY = dict(features=12, frames=8, hidden=8, content_dim=10, style_dim=6, triplets=2)
BATCH = 8
# A 2 styles x 2 contents grid, two windows per cell (what the batch sampler yields).
STYLES = [0, 0, 1, 1, 0, 0, 1, 1]
CONTENTS = [0, 1, 0, 1, 1, 0, 1, 0]
LOSS_KEYS = ["neutral", "rec", "kl", "adv", "sty", "cont", "vel", "swap", "style_clf",
             "style_adv", "foot", "contact", "total"]
CONFIG_KEYS = ["features", "frames", "hidden", "content_dim", "style_dim", "triplets", "w_kl",
               "lambda_adv", "tau", "beta", "lr", "lr_neutral", "clip_norm",
               "use_neutral_decoder", "use_clustering", "content_segments",
               "content_temperature", "w_vel", "kl_per_window", "content_cross_style", "w_swap",
               "swap_keep", "swap_fixed_encoders", "rec_style_partner", "w_style_adv",
               "style_adv_steps", "style_classes", "w_foot", "contact_channels", "w_contact"]


def tiny_foot_skeleton(cfg, gen):
    """A root (quaternion 0) with two legs: upper leg (quaternion 1 left, 2 right),
    then an ankle and a toe that do not rotate (fixed pre-rotations); every joint
    with a random pre-rotation and offset; each quaternion's mean a random unit
    quaternion, its std in [0.15, 0.35]. Outputs: left ankle, left toe, right
    ankle, right toe."""
    def unit():
        q = torch.randn(4, generator=gen, dtype=torch.float64)
        return q / q.norm()
    parents = [-1, 0, 1, 2, 0, 4, 5]
    features = [0, 1, -1, -1, 2, -1, -1]
    pre = torch.stack([unit() for _ in parents])
    offsets = 0.5 * torch.randn(len(parents), 3, generator=gen, dtype=torch.float64)
    offsets[0] = 0
    mean = torch.cat([unit() for _ in range(cfg.features // 4)])
    std = 0.15 + 0.2 * torch.rand(cfg.features, generator=gen, dtype=torch.float64)
    return dict(parents=parents, features=features, pre=pre, offsets=offsets,
                outputs=[2, 3, 5, 6], mean=mean, std=std, velocity_scale=1.0)


def make_case(cfg, seed, iterations, full):
    torch.manual_seed(seed)
    model = Nmd(cfg).double()
    # Non-zero biases everywhere (PyTorch's init already draws them uniform).
    opt_n, opt_r = make_optimizers(model, cfg)
    opt_s = make_style_optimizer(model, cfg) if cfg.style_classes > 0 else None
    gen = torch.Generator().manual_seed(seed + 1)
    t = {}
    foot = None
    if cfg.w_foot > 0:
        # Its own generator: the batches, noise and triplets are drawn as in the other cases.
        foot_gen = torch.Generator().manual_seed(seed + 2)
        foot = tiny_foot_skeleton(cfg, foot_gen)
        for k in ("parents", "features", "outputs"):
            t["foot." + k] = torch.tensor(foot[k], dtype=torch.float64).reshape(1, -1)
        t["foot.pre"] = foot["pre"]                    # J x 4, (w, x, y, z)
        t["foot.offsets"] = foot["offsets"]            # J x 3
        t["foot.mean"] = foot["mean"].reshape(-1, 1)   # D x 1
        t["foot.std"] = foot["std"].reshape(-1, 1)
        t["foot.velocity_scale"] = torch.tensor([[foot["velocity_scale"]]])
    for k in CONFIG_KEYS:
        t["config." + k] = float(getattr(cfg, k))
    t["config.batch"] = float(BATCH)
    if full:
        for name, p in model.state_dict().items():
            t["param." + name] = p.clone()
    elif cfg.style_classes > 0:
        # D's initial weights (the rest are step_tiny.txt's).
        for name, p in model.style_classifier.state_dict().items():
            t["param.style_classifier." + name] = p.clone()

    for it in range(1, iterations + 1):
        # Data on the scale of z-scored features, shrunk so L_neutral stays under tau = 1.
        batch = 0.6 * torch.randn(cfg.frames, BATCH, cfg.features, generator=gen, dtype=torch.float64)
        eps = torch.randn(cfg.content_segments * BATCH, cfg.content_dim, generator=gen,
                          dtype=torch.float64)
        trip = random_triplets(STYLES, CONTENTS, cfg.triplets, gen)
        contacts = None
        if foot is not None:  # (T, B, F), planted on about 60% of the frames
            contacts = (torch.rand(cfg.frames, BATCH, 4, generator=foot_gen) < 0.6).double()
        res = train_iteration(model, opt_n, opt_r, batch, eps, trip, cfg, opt_s, foot, contacts)
        p = f"it{it}."
        if contacts is not None:
            t[p + "contacts"] = contacts.reshape(cfg.frames * BATCH, 4).t()  # F x (T*B)
        t[p + "batch"] = to_columns(batch)  # D x (T*B)
        t[p + "eps"] = eps.t()              # C x (n*B)
        for k, v in trip.items():
            # K x B, row k, column = anchor; contents, styles: 1 x B labels
            t[p + k] = v.double().reshape(1, -1) if k in ("contents", "styles") else v.double()
        for k in LOSS_KEYS:
            if k in res:
                t[p + "loss." + k] = res[k]
        if "neutral_coupled" in res:
            t[p + "loss.neutral_coupled"] = res["neutral_coupled"]
        for k in ("norm_neutral", "norm_rest", "norm_style"):
            if k in res:
                t[p + k] = res[k]
        if it == 1:
            for name, g in res["grads"].items():
                t[p + "grad." + name] = g
        if full:
            for name, v in model.state_dict().items():
                t[p + "after." + name] = v.clone()
    return t


def describe(name, t):
    losses = {k: float(v) for k, v in t.items() if ".loss." in k or ".norm_" in k}
    return f"{name}: " + ", ".join(f"{k}={v:.6g}" for k, v in losses.items())


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    here = os.path.dirname(os.path.abspath(__file__))
    ap.add_argument("--out-dir", default=os.path.join(here, "..", "fixtures", "nmd"))
    args = ap.parse_args()
    torch.set_default_dtype(torch.float64)
    # The full case clips both phases (their norms are about 0.2 to 0.5) and runs two
    # iterations, so Adam's second step and the reuse of the tape are covered. The
    # ablations start from the same weights (same seed; they are not repeated in
    # their files, which hold one iteration's data, losses and gradients) and keep
    # the default clip, which is then inactive.
    seed = 5
    cases = {
        "step_tiny": (NmdConfig(**TINY, clip_norm=0.1), 2, True),
        "step_tiny_no_neutral": (NmdConfig(**TINY, use_neutral_decoder=False), 1, False),
        "step_tiny_no_clustering": (NmdConfig(**TINY, tau=0.3, use_clustering=False), 1, False),
        "step_tiny_segments": (NmdConfig(**TINY, content_segments=4), 1, False),
        # The training levers of docs/training.md, all on.
        "step_tiny_levers": (NmdConfig(**TINY, content_segments=4, content_temperature=0.5,
                                       w_vel=0.7, kl_per_window=True), 1, False),
        # The supervised contrastive L_cont with its positives in other styles only.
        "step_tiny_cross_style": (NmdConfig(**TINY, content_segments=4, content_temperature=0.5,
                                            content_cross_style=True), 1, False),
        # The swapped-code term, with the supervised contrastive L_cont.
        "step_tiny_swap": (NmdConfig(**TINY, content_segments=4, content_temperature=0.5,
                                     w_swap=0.5), 1, False),
        # Its keep-the-content part weighed down (docs/training.md, --swap-keep).
        "step_tiny_swap_keep": (NmdConfig(**TINY, content_segments=4, content_temperature=0.5,
                                          w_swap=0.5, swap_keep=0.25), 1, False),
        # Each window reconstructed with a same-style window's style code, with the
        # velocity term on the same decode (--rec-style-partner).
        "step_tiny_style_partner": (NmdConfig(**TINY, content_segments=4,
                                              content_temperature=0.5, w_vel=0.7,
                                              rec_style_partner=True), 1, False),
        # Its re-encoders fixed judges (--swap-fixed-encoders).
        "step_tiny_swap_fixed": (NmdConfig(**TINY, content_segments=4, content_temperature=0.5,
                                           w_swap=0.5, swap_fixed_encoders=True), 1, False),
        # The style adversary D (its phase and the confusion term), K = the 2 styles.
        "step_tiny_style_adv": (NmdConfig(**TINY, content_segments=4, content_temperature=0.5,
                                          w_style_adv=0.5, style_classes=2), 1, False),
        # D with three steps per iteration (--style-adv-steps).
        "step_tiny_style_adv_steps": (NmdConfig(**TINY, content_segments=4,
                                                content_temperature=0.5, w_style_adv=0.5,
                                                style_classes=2, style_adv_steps=3), 1, False),
        # The contact rows' own MSE: the last 3 of the 12 features are contacts.
        "step_tiny_contacts": (NmdConfig(**TINY, content_segments=4, contact_channels=3,
                                         w_contact=2.5), 1, False),
    }
    # The foot-speed term, beside the supervised contrastive L_cont; two
    # iterations (the second on its own contacts) and the Adam steps.
    cases["step_tiny_foot"] = (NmdConfig(**TINY, content_segments=4, content_temperature=0.5,
                                         w_foot=0.5), 2, True)
    for name, (cfg, iterations, full) in cases.items():
        t = make_case(cfg, seed, iterations, full)
        comment = (f"{name}: generated by tests/reference/gen_nmd_step.py (torch {torch.__version__},"
                   f" float64, seed {seed})\nconfig {dataclasses.asdict(cfg)}, batch {BATCH}")
        write_fixture(os.path.join(args.out_dir, name + ".txt"), t, comment)
        print(describe(name, t))


if __name__ == "__main__":
    main()
