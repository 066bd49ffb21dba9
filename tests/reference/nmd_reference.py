"""The NMD model and its two-phase training iteration in PyTorch: the outside
reference the C++ engine is checked against (tests/reference/gen_nmd_step.py)
and timed against (benchmarks/torch_nmd_iteration.py). Never a runtime dependency.

Dimensions: D features, T frames, B batch, H hidden, C content code, S style
code, K triplets per anchor. Torch sequences are (T, B, D); the project's layout
is D x (T*B) with step t in columns [t*B, (t+1)*B) (to_columns / from_columns).
The module tree is built so that model.state_dict() keys are the checkpoint
names: content_encoder.lstm.weight_ih_l0, ..., neutral_decoder.out.bias.
"""
import copy
import dataclasses

import torch
import torch.nn as nn
import torch.nn.functional as F


@dataclasses.dataclass
class NmdConfig:
    """Every size and choice of the model and the iteration (docs/model.md)."""
    features: int = 84          # D = 4 J (set 2: J = 21)
    frames: int = 32            # T
    hidden: int = 128           # H of every LSTM / GRU
    content_dim: int = 128      # C
    style_dim: int = 128        # S
    content_segments: int = 1   # n content codes per window (a divisor of T)
    triplets: int = 4           # K partners per anchor and loss
    w_kl: float = 1e-3
    lambda_adv: float = 1.0
    tau: float = 1.0            # clamp of the adversarial term
    beta: float = 1.0           # weight of L_sty + L_cont
    lr: float = 1e-3            # encoders + main decoder
    lr_neutral: float = 5e-3    # neutral decoder
    clip_norm: float = 1.0      # global-norm clip, per phase
    use_neutral_decoder: bool = True
    use_clustering: bool = True
    content_temperature: float = 0.0  # > 0: L_cont is the supervised contrastive loss
    content_cross_style: bool = False  # its positives in other styles only
    w_vel: float = 0.0                # weight of the velocity (frame-difference) MSE
    kl_per_window: bool = False       # the KL summed over a window's n codes
    w_swap: float = 0.0               # weight of the swapped-code term
    swap_keep: float = 1.0            # weight of its keep-the-content part
    swap_fixed_encoders: bool = False  # its re-encoders take no gradient from it
    rec_style_partner: bool = False   # decode each window with a same-style window's code
    w_style_adv: float = 0.0          # weight of the style adversary's confusion term
    style_adv_steps: int = 1          # D's steps per iteration on the same means
    style_classes: int = 0            # K styles of the style classifier D (0: no D)
    w_foot: float = 0.0               # weight of the foot-speed term (foot_velocity_loss)
    contact_channels: int = 0         # the last rows of the D features are 0/1 contacts
    w_contact: float = 0.0            # weight of the MSE over the contact rows alone


class ContentEncoder(nn.Module):
    """LSTM over the clip; its hidden state at the last frame of each of the n
    segments -> mu, logvar heads."""

    def __init__(self, cfg):
        super().__init__()
        self.segments = cfg.content_segments
        self.lstm = nn.LSTM(cfg.features, cfg.hidden)
        self.mu = nn.Linear(cfg.hidden, cfg.content_dim)
        self.logvar = nn.Linear(cfg.hidden, cfg.content_dim)

    def forward(self, x):  # x: (T, B, D) -> mu, logvar: (n*B, C), row k*B + b
        y, _ = self.lstm(x)
        length = x.shape[0] // self.segments
        ends = y[length - 1::length].reshape(-1, y.shape[2])  # (n*B, H)
        return self.mu(ends), self.logvar(ends)


class StyleEncoder(nn.Module):
    """LSTM over the clip; last hidden state -> linear -> unit style code."""

    def __init__(self, cfg):
        super().__init__()
        self.lstm = nn.LSTM(cfg.features, cfg.hidden)
        self.out = nn.Linear(cfg.hidden, cfg.style_dim)

    def forward(self, x):  # x: (T, B, D) -> z_s: (B, S), unit rows
        _, (h, _) = self.lstm(x)
        return F.normalize(self.out(h[-1]), dim=1)


class Decoder(nn.Module):
    """GRU whose input at step t is the code of t's segment, h0 = tanh(init(code
    of segment 0)), then a linear layer on every step's output."""

    def __init__(self, code_dim, cfg):
        super().__init__()
        self.segments = cfg.content_segments
        self.init = nn.Linear(code_dim, cfg.hidden)
        self.gru = nn.GRU(code_dim, cfg.hidden)
        self.out = nn.Linear(cfg.hidden, cfg.features)

    def forward(self, code, frames):  # code: (n*B, I) -> (T, B, D)
        n = self.segments
        seg = code.reshape(n, code.shape[0] // n, code.shape[1])  # (n, B, I)
        h0 = torch.tanh(self.init(seg[0])).unsqueeze(0)
        y, _ = self.gru(seg.repeat_interleave(frames // n, dim=0), h0)
        return self.out(y)


class Nmd(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        self.cfg = cfg
        self.content_encoder = ContentEncoder(cfg)
        self.style_encoder = StyleEncoder(cfg)
        self.main_decoder = Decoder(cfg.content_dim + cfg.style_dim, cfg)
        self.neutral_decoder = Decoder(cfg.content_dim, cfg)
        if cfg.style_classes > 0:
            # D, drawn after the rest: the other modules' initial weights do not change.
            self.style_classifier = nn.Linear(cfg.content_segments * cfg.content_dim,
                                              cfg.style_classes)

    def neutral_params(self):
        return list(self.neutral_decoder.parameters())

    def style_params(self):
        return list(self.style_classifier.parameters()) if self.cfg.style_classes > 0 else []

    def coupled_params(self):
        return (list(self.content_encoder.parameters()) + list(self.style_encoder.parameters())
                + list(self.main_decoder.parameters()))


def make_optimizers(model, cfg):
    """Adam for G_N (lr_neutral) and for the rest (lr); Adam keeps its state per
    parameter, so two optimisers equal one with two param groups stepped apart."""
    return (torch.optim.Adam(model.neutral_params(), lr=cfg.lr_neutral),
            torch.optim.Adam(model.coupled_params(), lr=cfg.lr))


def make_style_optimizer(model, cfg):
    """Adam for the style classifier D, at G_N's rate (its own group in the engine)."""
    return torch.optim.Adam(model.style_params(), lr=cfg.lr_neutral)


def to_columns(x):
    """(T, B, D) -> D x (T*B), column t*B + b = x[t, b]."""
    t, b, d = x.shape
    return x.reshape(t * b, d).t().contiguous()


def from_columns(m, frames):
    """D x (T*B) -> (T, B, D)."""
    d, tb = m.shape
    return m.t().reshape(frames, tb // frames, d).contiguous()


def flatten_segments(z, n):
    """(n*B, C), row k*B + b -> (B, n*C), a clip's segment codes side by side."""
    return z.reshape(n, z.shape[0] // n, z.shape[1]).permute(1, 0, 2).reshape(z.shape[0] // n, -1)


def kl_normal(mu, logvar):
    """KL(N(mu, exp(logvar)) || N(0, I)), summed over the code, mean over the batch."""
    return (-0.5 * (1 + logvar - mu.pow(2) - logvar.exp()).sum(dim=1)).mean()


def clustering_loss(z, pos, neg):
    """mean over anchors a and k of -cos(z_a, z_pos[k,a]) + cos(z_a, z_neg[k,a]).
    z: (B, C); pos, neg: (K, B) batch indices (row k, column a)."""
    k, b = pos.shape
    anchor = z.repeat(k, 1)  # row k*B + a is z[a]
    cp = F.cosine_similarity(anchor, z[pos.reshape(-1)], dim=1)
    cn = F.cosine_similarity(anchor, z[neg.reshape(-1)], dim=1)
    return (-cp + cn).mean()


def supervised_contrastive_loss(z, labels, temperature, groups=None):
    """Khosla et al. 2020, L_out: z (B, C) unit rows, labels (B,). Anchors with at
    least one positive; the anchor left out of its softmax by lowering its logit
    by 2 / t + 200 (as the C++ loss does). With groups (B,): the other members of
    the anchor's label and group are left out the same way and are no positives."""
    b = z.shape[0]
    eye = torch.eye(b, dtype=z.dtype)
    same = (labels.unsqueeze(0) == labels.unsqueeze(1)).to(z.dtype)
    dropped = eye
    if groups is not None:
        dropped = torch.clamp(eye + same * (groups.unsqueeze(0) == groups.unsqueeze(1)).to(z.dtype),
                              max=1.0)
    logits = z @ z.t() / temperature - (2.0 / temperature + 200.0) * dropped
    logp = F.log_softmax(logits, dim=1)  # row a: log p(j | a)
    pos = same * (1 - dropped)
    count = pos.sum(dim=1)
    anchors = count > 0
    per_anchor = -(pos * logp).sum(dim=1)[anchors] / count[anchors]
    return per_anchor.mean()


def velocity_mse(y, x):
    """MSE of frame differences; y, x: (T, B, D)."""
    return F.mse_loss(y[1:] - y[:-1], x[1:] - x[:-1])


def quaternion_matrix(q):
    """(..., 4) unit quaternions (w, x, y, z) -> (..., 3, 3) rotation matrices."""
    w, x, y, z = q.unbind(-1)
    rows = [torch.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            torch.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            torch.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)]
    return torch.stack(rows, -2)


def foot_positions(x, skel):
    """Forward kinematics of z-scored quaternion features x (T, B, D) to the
    root-centred positions of the skeleton's foot joints, (T, B, F, 3). skel:
    parents, features (quaternion index or -1), pre (J, 4), offsets (J, 3),
    outputs (F,), mean and std (D,): u = x * std + mean per quaternion,
    normalised; L_j = R(pre_j) R(q_j); G_j = G_parent L_j; p_j = p_parent + G_parent t_j."""
    u = x * skel["std"] + skel["mean"]
    g, p = [], []
    for j, parent in enumerate(skel["parents"]):
        local = quaternion_matrix(skel["pre"][j]).expand(x.shape[0], x.shape[1], 3, 3)
        k = skel["features"][j]
        if k >= 0:
            local = local @ quaternion_matrix(F.normalize(u[..., 4 * k:4 * k + 4], dim=-1))
        if parent < 0:
            g.append(local)
            p.append(torch.zeros(x.shape[0], x.shape[1], 3, dtype=x.dtype))
        else:
            g.append(g[parent] @ local)
            p.append(p[parent] + g[parent] @ skel["offsets"][j])
    return torch.stack([p[o] for o in skel["outputs"]], dim=2)


def foot_velocity_loss(y, x, contacts, skel):
    """The foot-speed term: y, x (T, B, D) decoded and target, contacts (T, B, F)
    the target's planted joints; the mean over the (t, b, f) planted on frames t
    and t + 1 of |s (v_y - v_x)|^2, v the frame difference of foot_positions and
    s skel["velocity_scale"]; 0 without a planted pair."""
    py, px = foot_positions(y, skel), foot_positions(x, skel)
    e = skel["velocity_scale"] * ((py[1:] - py[:-1]) - (px[1:] - px[:-1]))  # (T-1, B, F, 3)
    pair = contacts[1:] * contacts[:-1]
    if pair.sum() == 0:
        return torch.zeros((), dtype=y.dtype)
    return (pair * e.pow(2).sum(-1)).sum() / pair.sum()


def swap_partners(styles, contents):
    """The swapped-code partner of every batch member (as nmd::swap_partners, one
    part): the styles ordered by their first member; the m-th member of cell
    (s, c) takes the m-th member of (s', c), s' the first style after s
    (cyclically) whose cell of c has more than m members."""
    b = len(styles)
    order = []
    for s in styles:
        if s not in order:
            order.append(s)
    out = []
    for a in range(b):
        m = sum(1 for i in range(a) if styles[i] == styles[a] and contents[i] == contents[a])
        at = order.index(styles[a])
        partner = None
        for step in range(1, len(order)):
            s2 = order[(at + step) % len(order)]
            cell = [i for i in range(b) if styles[i] == s2 and contents[i] == contents[a]]
            if len(cell) > m:
                partner = cell[m]
                break
        if partner is None:
            raise ValueError(f"member {a} has no partner of another style")
        out.append(partner)
    return torch.tensor(out, dtype=torch.long)


def fixed(module):
    """A copy of module whose weights take no gradient, so that none reaches the
    module's own from what the copy computes (its input's still does). A copy,
    not torch.nn.utils.stateless.functional_call: nn.LSTM keeps references to its
    original weights, which that call does not replace."""
    frozen = copy.deepcopy(module)
    for p in frozen.parameters():
        p.requires_grad_(False)
    return frozen


def style_partners(styles, contents):
    """The style partner of every batch member (as nmd::style_partners, one part):
    swap_partners with the labels' roles exchanged, the same style and the next
    content, at the same place within its cell."""
    return swap_partners(contents, styles)


def swap_loss(model, batch, mu, zc, zs, partners, n, keep=1.0, fixed_encoders=False):
    """L_swap: decode a's content code with b(a)'s style code, re-encode (with
    fixed_encoders, by encoders whose weights take no gradient from it); keep the
    content (cos with mu, weighed by keep), take the style (cos with z_s[b]), and
    decode the re-encoded content with a's own style back to a (MSE)."""
    frames = batch.shape[0]
    zs_taken = zs[partners]
    y = model.main_decoder(torch.cat([zc, zs_taken.repeat(n, 1)], dim=1), frames)
    content_encoder, style_encoder = model.content_encoder, model.style_encoder
    if fixed_encoders:
        content_encoder, style_encoder = fixed(content_encoder), fixed(style_encoder)
    mu_y, _ = content_encoder(y)
    s_y = style_encoder(y)
    kept = F.cosine_similarity(flatten_segments(mu_y, n), flatten_segments(mu, n), dim=1)
    taken = F.cosine_similarity(s_y, zs_taken, dim=1)
    cycle = F.mse_loss(model.main_decoder(torch.cat([mu_y, zs.repeat(n, 1)], dim=1), frames),
                       batch)
    return keep * (1 - kept).mean() + (1 - taken).mean() + cycle


def _grads(params_by_name, names):
    return {n: params_by_name[n].grad.detach().clone() for n in names}


def train_iteration(model, opt_neutral, opt_rest, batch, eps, trip, cfg, opt_style=None,
                    foot=None, contacts=None):
    """One iteration: the neutral phase, the style phase (w_style_adv > 0: D
    alone learns the style labels from E_C's means, opt_style), then the coupled
    phase on one batch.

    batch: (T, B, D); eps: (n*B, C); trip: dict of (K, B) long tensors
    sty_pos, sty_neg, cont_pos, cont_neg. Returns a dict with every loss term,
    the pre-clip gradient norms, and the pre-clip gradients of each phase."""
    frames = batch.shape[0]
    named = dict(model.named_parameters())
    neutral_names = ["neutral_decoder." + n for n, _ in model.neutral_decoder.named_parameters()]
    style_names = [n for n in named if n.startswith("style_classifier.")]
    rest_names = [n for n in named if n not in neutral_names and n not in style_names]
    out = {"grads": {}}

    # Phase 1: G_N alone, E_C's sample a constant.
    if cfg.use_neutral_decoder:
        with torch.no_grad():
            mu, logvar = model.content_encoder(batch)
            zc = mu + eps * torch.exp(0.5 * logvar)
        opt_neutral.zero_grad(set_to_none=False)
        loss_n = F.mse_loss(model.neutral_decoder(zc, frames), batch)
        loss_n.backward()
        out["grads"].update(_grads(named, neutral_names))
        out["norm_neutral"] = nn.utils.clip_grad_norm_(model.neutral_params(), cfg.clip_norm)
        opt_neutral.step()
        out["neutral"] = loss_n.detach()

    n = cfg.content_segments
    # The style phase: D alone, on E_C's means (constants); cross-entropy of the styles.
    if cfg.w_style_adv > 0:
        with torch.no_grad():
            mu, _ = model.content_encoder(batch)
            flat = flatten_segments(mu, n)  # (B, n*C)
        for _ in range(cfg.style_adv_steps):  # the last step's figures are kept
            opt_style.zero_grad(set_to_none=False)
            loss_clf = F.cross_entropy(model.style_classifier(flat), trip["styles"])
            loss_clf.backward()
            out["grads"].update(_grads(named, style_names))
            out["norm_style"] = nn.utils.clip_grad_norm_(model.style_params(), cfg.clip_norm)
            opt_style.step()
            out["style_clf"] = loss_clf.detach()

    # Phase 2: encoders and G_M; G_N (and D) frozen after their update.
    for p in model.neutral_params() + model.style_params():
        p.requires_grad_(False)
    opt_rest.zero_grad(set_to_none=False)
    mu, logvar = model.content_encoder(batch)
    zc = mu + eps * torch.exp(0.5 * logvar)
    zs = model.style_encoder(batch)
    zs_decoded = zs
    if cfg.rec_style_partner:  # a's decode takes the style code of p(a): its style, another content
        zs_decoded = zs[style_partners(trip["styles"].tolist(), trip["contents"].tolist())]
    decoded = model.main_decoder(torch.cat([zc, zs_decoded.repeat(n, 1)], dim=1), frames)
    rec = F.mse_loss(decoded, batch)
    kl = kl_normal(mu, logvar)
    total = rec + cfg.w_kl * (n if cfg.kl_per_window else 1) * kl
    zero = torch.zeros((), dtype=batch.dtype)
    adv, sty, cont, vel, swap, style_adv, foot_term = zero, zero, zero, zero, zero, zero, zero
    if cfg.w_vel > 0:
        vel = velocity_mse(decoded, batch)
        total = total + cfg.w_vel * vel
    if cfg.w_foot > 0:  # foot: the skeleton (foot_positions); contacts: (T, B, F)
        foot_term = foot_velocity_loss(decoded, batch, contacts, foot)
        total = total + cfg.w_foot * foot_term
    if cfg.w_contact > 0:
        k = cfg.contact_channels
        contact = F.mse_loss(decoded[..., -k:], batch[..., -k:])
        total = total + cfg.w_contact * contact
        out["contact"] = contact.detach()
    if cfg.w_swap > 0:
        swap = swap_loss(model, batch, mu, zc, zs, swap_partners(trip["styles"].tolist(),
                                                                 trip["contents"].tolist()), n,
                         cfg.swap_keep, cfg.swap_fixed_encoders)
        total = total + cfg.w_swap * swap
    if cfg.w_style_adv > 0:
        # Cross-entropy of D's softmax against the uniform distribution over the K styles.
        style_adv = -F.log_softmax(model.style_classifier(flatten_segments(mu, n)), dim=1).mean()
        total = total + cfg.w_style_adv * style_adv
    if cfg.use_neutral_decoder:
        loss_n2 = F.mse_loss(model.neutral_decoder(zc, frames), batch)
        adv = -cfg.lambda_adv * torch.clamp(loss_n2, max=cfg.tau)
        total = total + adv
        out["neutral_coupled"] = loss_n2.detach()
    if cfg.use_clustering:
        sty = clustering_loss(zs, trip["sty_pos"], trip["sty_neg"])
        clip_codes = F.normalize(flatten_segments(mu, n), dim=1)
        if cfg.content_temperature > 0:
            cont = supervised_contrastive_loss(
                clip_codes, trip["contents"], cfg.content_temperature,
                trip["styles"] if cfg.content_cross_style else None)
        else:
            cont = clustering_loss(clip_codes, trip["cont_pos"], trip["cont_neg"])
        total = total + cfg.beta * (sty + cont)
    total.backward()
    out["grads"].update(_grads(named, rest_names))
    out["norm_rest"] = nn.utils.clip_grad_norm_(model.coupled_params(), cfg.clip_norm)
    opt_rest.step()
    for p in model.neutral_params() + model.style_params():
        p.requires_grad_(True)
    out.setdefault("style_clf", zero)
    out.update(rec=rec.detach(), kl=kl.detach(), adv=adv.detach(), sty=sty.detach(),
               cont=cont.detach(), vel=vel.detach(), swap=swap.detach(), foot=foot_term.detach(),
               style_adv=style_adv.detach(), total=total.detach())
    return out


def random_triplets(styles, contents, k, gen):
    """Partners for every anchor, uniform among valid batch members (as the C++
    batch sampler draws them): sty_pos / cont_neg same style, other content;
    sty_neg / cont_pos same content, other style. styles, contents: (B,) labels."""
    b = len(styles)
    same_style = [[j for j in range(b) if styles[j] == styles[a] and contents[j] != contents[a]]
                  for a in range(b)]
    same_content = [[j for j in range(b) if contents[j] == contents[a] and styles[j] != styles[a]]
                    for a in range(b)]

    def draw(cands):
        m = torch.empty(k, b, dtype=torch.long)
        for a in range(b):
            idx = torch.randint(len(cands[a]), (k,), generator=gen)
            m[:, a] = torch.tensor([cands[a][i] for i in idx.tolist()])
        return m

    return {"sty_pos": draw(same_style), "sty_neg": draw(same_content),
            "cont_pos": draw(same_content), "cont_neg": draw(same_style),
            "contents": torch.tensor(contents, dtype=torch.long),
            "styles": torch.tensor(styles, dtype=torch.long)}
