"""Intention recognition networks of Figure 3 (LSTM, transformer), the P&F baseline, and the ablations.

Read top to bottom: :class:`ModelConfig` holds every hyperparameter; the
modules follow.  All networks map a (normalised) trajectory ``(B, T, 3)`` to
class logits; what "the output for prefix n" means is spelled out per class.

Preprocessing module (Figure 3, left), ``mode="centred"`` as in the paper:

* two 1-D convolutions, kernel 3, replicate padding 1 on both sides,
  3 -> 64 -> 192 channels, ReLU after each;
* average pooling with stride 1 and kernels 1, 3, 7, 15, 27 over the 192
  channels (centred windows; at the ends only the samples present are
  averaged), concatenated to 5 x 192 = 960 channels;
* a residual bypass FC(3 -> 960) + ReLU, added;
* one shared FC(960 -> 256) + ReLU.

Its right-hand receptive field: 1 + 1 (convolutions) + 13 (pool 27) = 15
future samples, so ``W = 16`` outputs change when a sample arrives, the
paper's figure.  ``mode="causal"`` shifts every window to end at the current
sample (left padding only): no output ever changes, so the network's output
at step n of one pass *is* its output for prefix n.

Replicate padding (not zeros) means the module treats the unseen future as
"the hand stays where it was last seen".
"""

from __future__ import annotations

import math
import typing
from dataclasses import asdict, dataclass

import torch
from torch import nn

from hrc_viz.config import PrepMode, TfAttention
from hrc_viz.intent.baselines import minimum_jerk_rows
from hrc_viz.intent.inputs import VELOCITY_WINDOW

ARCHS = ("lstm", "transformer", "pf", "lstm-noprep", "transformer-noprep")


@dataclass(frozen=True)
class ModelConfig:
    """Every hyperparameter of the intention networks (defaults: the paper's sizes)."""

    arch: str = "lstm"
    n_classes: int = 4
    prep_mode: PrepMode = "centred"
    conv_channels: tuple[int, int] = (64, 192)
    conv_kernel: int = 3
    pool_kernels: tuple[int, ...] = (1, 3, 7, 15, 27)
    d_model: int = 256
    lstm_layers: int = 3
    dropout: float = 0.0  # LSTM: between its layers and before the output layer, while training
    end_point_prior: bool = False  # LSTM: the end-point rule's logits added (EndPointPrior)
    heading_prior: bool = False  # and the heading rule's (displacement inputs only; EndPointPrior)
    # the prior's end point: where a minimum-jerk reach would stop, not 0.1 s ahead (EndPointPrior)
    minimum_jerk_prior: bool = False
    tf_layers: int = 4
    tf_heads: int = 4
    tf_head_dim: int = 256  # the paper: full 256 x 256 Wq, Wk, Wv per head
    tf_ff: int = 256
    tf_attention: TfAttention = "full"
    # Pettersson & Falkman (2023) baseline: our choice, see README ("P&F baseline").
    pf_d_model: int = 64
    pf_heads: int = 4
    pf_ff: int = 128
    pf_layers: int = 4
    pf_mlp: int = 128
    input_dim: int = 3

    def __post_init__(self) -> None:
        if self.arch not in ARCHS:
            raise ValueError(f"arch must be one of {', '.join(ARCHS)}, got {self.arch!r}")
        for name, allowed in (("prep_mode", PrepMode), ("tf_attention", TfAttention)):
            value, choices = getattr(self, name), typing.get_args(allowed)
            if value not in choices:
                raise ValueError(f"{name} must be one of {', '.join(choices)}, got {value!r}")
        if self.n_classes < 2:
            raise ValueError(f"n_classes must be >= 2, got {self.n_classes}")
        if not 0.0 <= self.dropout < 1.0:
            raise ValueError(f"dropout must be in [0, 1), got {self.dropout}")
        if any(k % 2 == 0 for k in self.pool_kernels) or self.conv_kernel % 2 == 0:
            raise ValueError("conv and pool kernels must be odd")
        if self.end_point_prior and not self.arch.startswith("lstm"):
            raise ValueError(
                f"end_point_prior is built for the LSTM networks (lstm, lstm-noprep), not {self.arch!r}"
            )
        if self.end_point_prior and self.input_dim < 6:
            raise ValueError(
                "end_point_prior needs the hand's velocity among the inputs (normalisation velocity, "
                f"start-velocity(-world) or goals, 6 or more channels), got {self.input_dim} channels"
            )
        if self.heading_prior and not self.end_point_prior:
            raise ValueError(
                "heading_prior is a term of the end-point prior: it needs end_point_prior"
            )
        if self.minimum_jerk_prior and not self.end_point_prior:
            raise ValueError(
                "minimum_jerk_prior says how the end-point prior looks ahead: it needs end_point_prior"
            )

    @property
    def lookahead(self) -> int:
        """Future samples the preprocessing sees (0 when causal or absent)."""
        if self.arch.endswith("noprep") or self.arch == "pf" or self.prep_mode == "causal":
            return 0
        return 2 * (self.conv_kernel // 2) + max(self.pool_kernels) // 2

    @property
    def one_pass_prefixes(self) -> bool:
        """Whether one pass over a trajectory gives every prefix's output exactly (see ``training.py``)."""
        if self.arch.startswith("lstm"):
            return self.lookahead == 0
        if self.arch.startswith("transformer"):
            return self.lookahead == 0 and self.tf_attention == "causal"
        return False

    def as_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> ModelConfig:
        known = {f for f in cls.__dataclass_fields__}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"unknown model config key {unknown[0]!r}")
        fixed = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}
        return cls(**fixed)


# --------------------------------------------------------------------------- preprocessing


def window_mean(x: torch.Tensor, left: int, right: int) -> torch.Tensor:
    """Mean of ``x[:, max(0, t-left) : min(T, t+right+1)]`` for every t; ``x`` is ``(B, T, C)``."""
    B, T, C = x.shape
    cs = torch.cat([x.new_zeros(B, 1, C), torch.cumsum(x, dim=1)], dim=1)  # (B, T+1, C)
    t = torch.arange(T, device=x.device)
    lo = torch.clamp(t - left, min=0)
    hi = torch.clamp(t + right + 1, max=T)
    return (cs[:, hi] - cs[:, lo]) / (hi - lo).to(x.dtype)[None, :, None]


class Preprocessing(nn.Module):
    """Convolutions, multi-scale average pooling and a residual FC bypass: ``(B, T, 3) -> (B, T, 256)``."""

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        self.causal = cfg.prep_mode == "causal"
        c1, c2 = cfg.conv_channels
        self.k = cfg.conv_kernel
        self.conv1 = nn.Conv1d(cfg.input_dim, c1, cfg.conv_kernel)
        self.conv2 = nn.Conv1d(c1, c2, cfg.conv_kernel)
        self.pool_kernels = cfg.pool_kernels
        width = c2 * len(cfg.pool_kernels)
        self.bypass = nn.Linear(cfg.input_dim, width)
        self.out = nn.Linear(width, cfg.d_model)

    def _conv(self, conv: nn.Conv1d, x: torch.Tensor) -> torch.Tensor:
        # x (B, T, C) -> (B, T, C'); replicate padding keeps the length.
        half = self.k // 2
        pad = (self.k - 1, 0) if self.causal else (half, half)
        y = nn.functional.pad(x.transpose(1, 2), pad, mode="replicate")
        return torch.relu(conv(y)).transpose(1, 2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = self._conv(self.conv2, self._conv(self.conv1, x))  # (B, T, 192)
        pooled = [
            window_mean(h, k - 1, 0) if self.causal else window_mean(h, k // 2, k // 2)
            for k in self.pool_kernels
        ]
        z = torch.cat(pooled, dim=2) + torch.relu(self.bypass(x))  # (B, T, 960)
        return torch.relu(self.out(z))  # (B, T, 256)


class Embedding(nn.Module):
    """The ablations' stand-in for preprocessing: one per-sample FC(3 -> 256) + ReLU, no temporal context."""

    def __init__(self, cfg: ModelConfig, width: int) -> None:
        super().__init__()
        self.fc = nn.Linear(cfg.input_dim, width)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.relu(self.fc(x))


def front_end(cfg: ModelConfig) -> nn.Module:
    return Embedding(cfg, cfg.d_model) if cfg.arch.endswith("noprep") else Preprocessing(cfg)


# --------------------------------------------------------------------------- end-point prior


class EndPointPrior(nn.Module):
    """The end-point rule as logits: where the hand is heading, relative to how far it still is.

    From the input row of the prefix's last sample (``velocity`` or ``goals``
    normalisation: world position, then velocity per sample; ``start-velocity(-world)``:
    displacement from the reach's start, with end points as mean displacements) it takes the
    hand's position ``c`` moved ``lead`` samples ahead at its velocity ``v``,
    its distance ``d_k`` to each class's mean end point ``e_k`` and

        prior_k = -g (d_k - min_j d_j) / (min_j d_j + r)

    with a gain ``g`` and a radius ``r`` (metres), both learnt.  Its argmax is
    the end-point baseline's class (``baselines.py``), and since the
    differences between the ``d_k`` are bounded by how far apart the end
    points lie, the rule is unsure far from them and sure near one: dividing
    by ``min d + r`` is what makes it so.  ``set_geometry`` fills the end
    points and the normalisation's statistics (buffers: they travel in the
    checkpoint); ``training.fit_prior`` fits ``g`` and ``r`` to the training
    prefixes before the network trains.

    With ``minimum_jerk_prior``, ``c`` is moved instead to where a minimum-jerk
    reach would stop (:func:`~hrc_viz.intent.baselines.minimum_jerk_rows`, the
    ``minimum-jerk`` baseline's rule): that needs, for each row, the reach's first
    input row and how many samples ago it was (``first``, ``index``), which every
    caller passes (:meth:`LSTMNet.forward`, ``prefixes``, ``training``, streaming).

    With ``heading_prior`` (inputs whose first channels are displacements from
    the reach's start, so ``c`` is the displacement ``D`` and ``e_k`` the class's
    mean displacement) the heading rule's logits are added:

        heading_k = g_h (D . e_k / |e_k|) / (|D| + r_h)

    the cosine between the way the hand has come and the class's way, times
    ``|D| / (|D| + r_h)``: 0 before the hand has moved, so the rule is unsure
    at the start of the reach, and the cosine once the hand is far from the
    start compared with ``r_h``.  Its argmax alone is the ``heading``
    baseline's class.  The end-point term says where the hand will stop, late
    in the reach; the heading term which way it set off, early, and it needs
    neither the person's speed nor their reach length (README, *Heading*).
    """

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        self.register_buffer("end_points", torch.zeros(cfg.n_classes, 3))
        self.register_buffer("pos_mean", torch.zeros(3))
        self.register_buffer("pos_std", torch.ones(3))
        self.register_buffer("vel_std", torch.ones(3))
        self.register_buffer("lead", torch.tensor(3.0))
        self.log_gain = nn.Parameter(torch.zeros(()))
        self.log_radius = nn.Parameter(torch.tensor(math.log(0.05)))
        self.heading = cfg.heading_prior
        self.minimum_jerk = cfg.minimum_jerk_prior
        if self.heading:
            self.log_heading_gain = nn.Parameter(torch.zeros(()))
            self.log_heading_radius = nn.Parameter(torch.tensor(math.log(0.05)))

    def set_geometry(self, end_points, mean, std, lead: float) -> None:
        """Class end points ``(m, 3)`` (m, world), the normalisation's ``mean`` / ``std`` and ``lead`` (samples)."""
        dev = self.end_points.device
        with torch.no_grad():
            for buf, value in (
                (self.end_points, end_points),
                (self.pos_mean, mean[:3]),
                (self.pos_std, std[:3]),
                (self.vel_std, std[3:6]),
            ):
                buf.copy_(torch.as_tensor(value, dtype=torch.float32, device=dev))
            self.lead.fill_(float(lead))

    def distances(self, x: torch.Tensor, first=None, index=None) -> torch.Tensor:
        """``(..., m)``: metres from the hand moved ahead to each end point; ``x`` is ``(..., C)``.

        ``lead`` samples ahead at its velocity or, with ``minimum_jerk``, to where a
        minimum-jerk reach would stop: then ``first`` (``(..., C)``, the reach's first
        input row) and ``index`` (``(...)``, samples since it) are needed."""
        c = x[..., :3] * self.pos_std + self.pos_mean
        step = x[..., 3:6] * self.vel_std
        if not self.minimum_jerk:
            ahead = c + self.lead * step
        else:
            if first is None or index is None:
                raise ValueError(
                    "the minimum-jerk prior needs each row's first row and index (first, index)"
                )
            with torch.no_grad():  # inputs only: nothing to learn through
                start = first[..., :3] * self.pos_std + self.pos_mean
                as_np = [t.detach().cpu().double().numpy() for t in (c, step, start)]
                rows = minimum_jerk_rows(
                    *as_np,
                    torch.as_tensor(index).detach().cpu().double().numpy(),
                    VELOCITY_WINDOW,
                    float(self.lead),
                    self.end_points.detach().cpu().double().numpy(),
                )
            ahead = torch.as_tensor(rows, dtype=c.dtype, device=c.device)
        return torch.linalg.vector_norm(ahead[..., None, :] - self.end_points, dim=-1)

    def cosines(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(D . e_k / |e_k|, |D|)``, ``(..., m)`` and ``(..., 1)``: the heading term's parts (metres)."""
        disp = x[..., :3] * self.pos_std + self.pos_mean
        ways = self.end_points / torch.linalg.vector_norm(
            self.end_points, dim=-1, keepdim=True
        ).clamp_min(1e-9)
        return disp @ ways.T, torch.linalg.vector_norm(disp, dim=-1, keepdim=True)

    def forward(self, x: torch.Tensor, first=None, index=None) -> torch.Tensor:
        d = self.distances(x, first, index)
        near = d.min(dim=-1, keepdim=True).values
        out = -torch.exp(self.log_gain) * (d - near) / (near + torch.exp(self.log_radius))
        if self.heading:
            along, far = self.cosines(x)
            out = out + torch.exp(self.log_heading_gain) * along / (
                far + torch.exp(self.log_heading_radius)
            )
        return out


# --------------------------------------------------------------------------- LSTM


class LSTMNet(nn.Module):
    """Preprocessing -> 3 LSTM(256) -> last LSTM's output + first LSTM's input -> FC -> m.

    With ``end_point_prior`` the logits are the FC's plus :class:`EndPointPrior`'s
    of the same sample, and the FC starts at zero: before training the network
    *is* the end-point rule, and it learns what to add to it.

    ``forward`` returns logits at every step ``(B, T, m)``: with causal (or no)
    preprocessing, step ``n-1`` is exactly the output for prefix ``n``; with the
    centred module, only for the full sequence (``training.py`` handles prefixes).
    """

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.front = front_end(cfg)
        between = cfg.dropout if cfg.lstm_layers > 1 else 0.0
        self.lstm = nn.LSTM(
            cfg.d_model, cfg.d_model, cfg.lstm_layers, batch_first=True, dropout=between
        )
        # Identity at 0, so that a model without dropout draws no random numbers for it.
        self.drop = nn.Dropout(cfg.dropout) if cfg.dropout > 0 else nn.Identity()
        self.head = nn.Linear(cfg.d_model, cfg.n_classes)
        self.prior = EndPointPrior(cfg) if cfg.end_point_prior else None
        if self.prior is not None:
            nn.init.zeros_(self.head.weight)
            nn.init.zeros_(self.head.bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Logits after every sample of whole trajectories ``x`` ``(B, T, C)``, from their first sample."""
        h = self.front(x)  # (B, T, 256)
        y, _ = self.lstm(h)
        return self.output(y, h, x, *sequence_context(x))  # (B, T, m)

    def output(
        self, y: torch.Tensor, h: torch.Tensor, x: torch.Tensor, first=None, index=None
    ) -> torch.Tensor:
        """Logits from the last LSTM layer's outputs ``y``, the features ``h`` fed to the first and the
        inputs ``x`` of the same samples (which the end-point prior reads; the minimum-jerk prior
        also the reach's first row ``first`` and each sample's ``index`` in it)."""
        logits = self.head(self.drop(y + h))
        return logits if self.prior is None else logits + self.prior(x, first, index)


def sequence_context(x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``(first, index)`` for every row of trajectories ``x`` ``(B, T, C)`` that begin at their first
    sample: the first row, and ``0 .. T-1``."""
    index = torch.arange(x.shape[1], device=x.device).expand(x.shape[0], -1)
    return x[:, :1].expand_as(x), index


def rows_context(xs: list[torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
    """``(first, index)`` for the rows of ``torch.cat(xs)``: each trajectory's first row and ``0 .. len-1``."""
    first = torch.cat([t[:1].expand_as(t) for t in xs])
    index = torch.cat([torch.arange(len(t), device=t.device) for t in xs])
    return first, index


# --------------------------------------------------------------------------- transformer


def positional_encoding(T: int, d: int, device=None) -> torch.Tensor:
    """Sinusoidal positional encoding of Vaswani et al. (2017), ``(T, d)``."""
    pos = torch.arange(T, device=device, dtype=torch.float32)[:, None]
    div = torch.exp(
        torch.arange(0, d, 2, device=device, dtype=torch.float32) * (-math.log(10000.0) / d)
    )
    pe = torch.zeros(T, d, device=device)
    pe[:, 0::2] = torch.sin(pos * div)
    pe[:, 1::2] = torch.cos(pos * div[: pe[:, 1::2].shape[1]])
    return pe


class EncoderLayer(nn.Module):
    """Multi-head self-attention with ``heads`` heads of width ``head_dim`` -> Wo -> add & norm -> FF -> add & norm."""

    def __init__(self, d: int, heads: int, head_dim: int, ff: int, scale_dim: int) -> None:
        super().__init__()
        self.heads, self.head_dim = heads, head_dim
        self.qkv = nn.Linear(d, 3 * heads * head_dim, bias=False)
        self.wo = nn.Linear(heads * head_dim, d)
        self.norm1 = nn.LayerNorm(d)
        self.ff = nn.Sequential(nn.Linear(d, ff), nn.ReLU(), nn.Linear(ff, d))
        self.norm2 = nn.LayerNorm(d)
        # The paper scales by sqrt(d_in) = sqrt(256), its head width; P&F by the head width as usual.
        self.scale = 1.0 / math.sqrt(scale_dim)

    def forward(self, h: torch.Tensor, mask: torch.Tensor | None) -> torch.Tensor:
        B, T, _ = h.shape
        q, k, v = (
            self.qkv(h).view(B, T, 3, self.heads, self.head_dim).permute(2, 0, 3, 1, 4)
        )  # (B, H, T, hd) each
        scores = (q @ k.transpose(-1, -2)) * self.scale  # (B, H, T, T)
        if mask is not None:
            scores = scores.masked_fill(~mask[:, None], float("-inf"))
        a = torch.softmax(scores, dim=-1) @ v  # (B, H, T, hd)
        a = a.transpose(1, 2).reshape(
            B, T, self.heads * self.head_dim
        )  # (B, T, H*hd) = concat of heads
        h = self.norm1(h + self.wo(a))
        return self.norm2(h + self.ff(h))


def attention_mask(lengths: torch.Tensor, T: int, causal: bool) -> torch.Tensor:
    """``(B, T, T)`` boolean: query i may attend key j (j < length, and j <= i if causal)."""
    j = torch.arange(T, device=lengths.device)
    mask = (j[None, None, :] < lengths[:, None, None]).expand(-1, T, -1)
    if causal:
        mask = mask & (j[None, :, None] >= j[None, None, :])
    return mask


class TransformerNet(nn.Module):
    """Preprocessing -> positional encoding -> 4 encoder layers -> the last row -> FC -> m.

    ``forward(x, lengths)`` gives logits ``(B, m)`` for each row's prefix of
    ``lengths[b]`` samples (right padding ignored).  With ``tf_attention =
    "causal"`` and causal preprocessing, ``forward_all`` gives every prefix in
    one pass.
    """

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.front = front_end(cfg)
        self.layers = nn.ModuleList(
            EncoderLayer(cfg.d_model, cfg.tf_heads, cfg.tf_head_dim, cfg.tf_ff, cfg.d_model)
            for _ in range(cfg.tf_layers)
        )
        self.head = nn.Linear(cfg.d_model, cfg.n_classes)

    def encode(self, h: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """Features ``(B, T, 256)`` -> encoder output ``(B, T, 256)``."""
        h = h + positional_encoding(h.shape[1], h.shape[2], h.device)
        for layer in self.layers:
            h = layer(h, mask)
        return h

    def classify(self, h: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
        """Logits ``(B, m)`` from features ``h`` of prefixes of ``lengths`` samples (right padding ignored)."""
        mask = attention_mask(lengths, h.shape[1], causal=self.cfg.tf_attention == "causal")
        out = self.encode(h, mask)
        return self.head(
            out[torch.arange(len(out), device=out.device), lengths - 1]
        )  # the n-th row

    def forward(self, x: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
        return self.classify(self.front(x), lengths)

    def forward_all(self, x: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
        """Logits at every row ``(B, T, m)`` under a causal mask; row n-1 is prefix n for the one-pass variant."""
        mask = attention_mask(lengths, x.shape[1], causal=True)
        return self.head(self.encode(self.front(x), mask))


class PFNet(nn.Module):
    """Pettersson & Falkman (2023)-style transformer-encoder classifier, no preprocessing module.

    FC(3 -> 64) -> positional encoding -> 4 encoder layers (4 heads of 16, FF 128)
    -> global average pooling over the prefix -> FC(64 -> 128) + ReLU -> FC -> m
    (their two output layers merged into one with m outputs, as in the seed).
    """

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        self.cfg = cfg
        d = cfg.pf_d_model
        self.embed = nn.Linear(cfg.input_dim, d)
        self.layers = nn.ModuleList(
            EncoderLayer(d, cfg.pf_heads, d // cfg.pf_heads, cfg.pf_ff, d // cfg.pf_heads)
            for _ in range(cfg.pf_layers)
        )
        self.mlp = nn.Sequential(
            nn.Linear(d, cfg.pf_mlp), nn.ReLU(), nn.Linear(cfg.pf_mlp, cfg.n_classes)
        )

    def forward(self, x: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
        T = x.shape[1]
        h = self.embed(x) + positional_encoding(T, self.cfg.pf_d_model, x.device)
        mask = attention_mask(lengths, T, causal=False)
        for layer in self.layers:
            h = layer(h, mask)
        valid = (torch.arange(T, device=x.device)[None, :] < lengths[:, None]).to(h.dtype)[
            ..., None
        ]
        pooled = (h * valid).sum(dim=1) / lengths[:, None].to(h.dtype)
        return self.mlp(pooled)


def build_model(cfg: ModelConfig) -> nn.Module:
    """The network for ``cfg.arch``."""
    if cfg.arch.startswith("lstm"):
        return LSTMNet(cfg)
    if cfg.arch.startswith("transformer"):
        return TransformerNet(cfg)
    return PFNet(cfg)
