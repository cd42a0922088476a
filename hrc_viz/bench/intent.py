"""Benchmark rows of intention inference and training (paper-sized networks, random weights: timing only)."""

from __future__ import annotations

import numpy as np
import torch
from torch.utils._python_dispatch import TorchDispatchMode

from hrc_viz.bench import Row, bench, median_time
from hrc_viz.intent.inputs import Normalizer
from hrc_viz.intent.models import ModelConfig, build_model
from hrc_viz.intent.streaming import StreamingPredictor
from hrc_viz.intent.training import batch_loss

N = 90  # samples: a 3 s motion at 30 Hz


def _trajectory(n: int, seed: int = 0) -> np.ndarray:
    return np.cumsum(np.random.default_rng(seed).normal(0.0, 0.01, (n, 3)), axis=0)


def _streaming_at(
    arch: str, extra: dict, traj: np.ndarray, norm: Normalizer
) -> tuple[float, StreamingPredictor]:
    """Median time of the update that brings a predictor from N-1 to N samples."""
    torch.manual_seed(0)
    cfg = ModelConfig(arch=arch, **extra)
    model = build_model(cfg).eval()
    if cfg.end_point_prior:  # four end points along the trajectory itself
        model.prior.set_geometry(traj[[15, 40, 65, N - 1]], norm.mean, norm.std, 3.0)
    stream = StreamingPredictor(model, cfg, norm)
    for c in traj[:-1]:
        stream.update(c)
    kept = ("inputs", "p", "stable", "state", "_recent")
    saved = {k: getattr(stream, k) for k in kept if hasattr(stream, k)}

    def last_update() -> None:
        stream.update(traj[-1])
        for (
            k,
            v,
        ) in saved.items():  # back to N-1 samples (updates build new arrays, never mutate these)
            setattr(stream, k, v)

    return median_time(last_update, number=1, repeat=21, warmup=2), stream


def _baseline_rows(lstm_t: float) -> list[Row]:
    """Each baseline streamed (``BaselineStream``): the mean update over a reach of N samples,
    fit on 890 reaches of 4 classes (split 1's training set's size: the nearest-neighbour rule's
    work grows with it), always sure and with probabilities (``+p``), beside the paper LSTM's
    update in the same run (ratio: how many times the rule's that is)."""
    from hrc_viz.data.format import from_trajectories
    from hrc_viz.intent import baselines
    from hrc_viz.intent.streaming import BaselineStream

    rng = np.random.default_rng(2)
    ends = np.array([[0.5, y, 0.05] for y in (-0.15, -0.05, 0.05, 0.15)])
    labels = np.arange(890) % 4
    reaches = [
        np.linspace(0.0, 1.0, int(n))[:, None] * ends[k] + rng.normal(0.0, 0.003, (int(n), 3))
        for k, n in zip(labels, rng.integers(60, 120, 890))
    ]
    train = from_trajectories(reaches, labels, [f"slot_{k + 1}" for k in range(4)], 30.0)
    reach = reaches[0] + rng.normal(0.0, 0.003, reaches[0].shape)
    reach = np.r_[reach, np.repeat(reach[-1:], max(0, N - len(reach)), axis=0)][:N]
    rows = []
    for kind in baselines.BASELINES:
        fitted = baselines.fit(kind, train)
        for probabilities, name in ((False, kind), (True, f"{kind}+p")):  # +p: with its p
            stream = BaselineStream(fitted, probabilities)

            def one_reach(stream=stream) -> None:
                stream.reset()
                for c in reach:
                    stream.update(c)

            t = median_time(one_reach, number=1, repeat=11, warmup=1) / N
            rows.append(
                Row(
                    f"intent_stream_baseline_{name} (mean update, n={N})",
                    t * 1e3,
                    "ms",
                    None,
                    lstm_t * 1e3,
                    lstm_t / t,
                )
            )
    return rows


@bench("intent")
def intent_rows() -> list[Row]:
    torch.set_num_threads(1)
    traj = _trajectory(N)
    norm = Normalizer.fit([traj], "world")
    rows = []
    lstm_t, stream = _streaming_at("lstm", {}, traj, norm)
    x = torch.from_numpy(norm.apply(traj))[None]
    with torch.no_grad():
        full = median_time(lambda: stream.model(x), number=5)
    rows.append(Row("intent_stream_lstm (paper W=16 scheme, n=90)", lstm_t * 1e3, "ms", "<= 1 ms"))
    rows.append(Row("intent_full_prefix_lstm (torch, n=90)", full * 1e3, "ms", None))
    rows.append(
        Row(
            "intent_stream_lstm speed-up over full recompute",
            full / lstm_t,
            "x",
            ">= 10x",
            full * 1e3,
            full / lstm_t,
        )
    )
    # The scheme's floor: its 16 steps x 3 layers of recurrent matrix-vector products, nothing else.
    w_hh = np.ascontiguousarray(
        np.random.default_rng(1).normal(0.0, 0.05, (256, 1024)).astype(np.float32)
    )
    h = np.zeros(256, np.float32)

    def matvecs() -> None:
        for _ in range(48):
            h @ w_hh

    floor = median_time(matvecs, number=5)
    rows.append(
        Row(
            "intent_stream_lstm floor (its 48 bare 256x1024 matvecs, numpy)",
            floor * 1e3,
            "ms",
            None,
            lstm_t * 1e3,
            lstm_t / floor,
        )
    )
    causal_t, _ = _streaming_at("lstm", {"prep_mode": "causal"}, traj, norm)
    rows.append(
        Row(
            "intent_stream_lstm (causal preprocessing, n=90)",
            causal_t * 1e3,
            "ms",
            None,
            full * 1e3,
            full / causal_t,
        )
    )
    vel = Normalizer.fit([traj], "velocity")
    prior = {"input_dim": 6, "end_point_prior": True}
    prior_t, _ = _streaming_at("lstm", prior, traj, vel)
    rows.append(
        Row(
            "intent_stream_lstm with the end-point prior (velocity inputs, n=90)",
            prior_t * 1e3,
            "ms",
            None,
            lstm_t * 1e3,
            prior_t / lstm_t,
        )
    )
    mj_t, _ = _streaming_at("lstm", prior | {"minimum_jerk_prior": True}, traj, vel)
    rows.append(
        Row(
            "intent_stream_lstm with the minimum-jerk prior (velocity inputs, n=90)",
            mj_t * 1e3,
            "ms",
            None,
            prior_t * 1e3,
            mj_t / prior_t,
        )
    )
    rows += _baseline_rows(lstm_t)
    tf_t, _ = _streaming_at("transformer", {}, traj, norm)
    rows.append(Row("intent_stream_transformer (re-encode, n=90)", tf_t * 1e3, "ms", None))
    pf_t, _ = _streaming_at("pf", {}, traj, norm)
    rows.append(Row("intent_stream_pf (re-encode, n=90)", pf_t * 1e3, "ms", None))

    # One thread: the bench process is pinned to one core (more threads there only thrash).
    rng = np.random.default_rng(0)
    batch = [
        torch.from_numpy(norm.apply(_trajectory(int(n), s)))
        for s, n in enumerate(rng.integers(35, 80, 40))
    ]
    labels = np.arange(40) % 4
    for arch, k in (
        ("lstm", 4),
        ("transformer", 1),
        ("pf", 4),
        ("lstm-noprep", 0),
        ("transformer-noprep", 1),
    ):
        torch.manual_seed(0)
        cfg = ModelConfig(arch=arch)
        model = build_model(cfg)
        opt = torch.optim.Adam(model.parameters(), lr=1e-3)
        kk = 0 if cfg.one_pass_prefixes else k

        def step(model=model, cfg=cfg, kk=kk, opt=opt) -> None:
            loss = batch_loss(model, cfg, batch, labels, 5.0, kk, rng)
            opt.zero_grad()
            loss.backward()
            opt.step()

        t = median_time(step, number=1, repeat=3, warmup=1)
        scheme = "all prefixes" if kk == 0 else f"{kk} prefixes/traj"
        rows.append(Row(f"intent_train_{arch} ({scheme}, one core)", 40 / t, "traj/s", None))

    # What a GPU would spend: eager torch on small batches is bound by its ops, one
    # kernel launch each, not by arithmetic.  Counted at the protocol's prefix counts.
    for arch, k in PROTOCOL_PREFIXES.items():
        torch.manual_seed(0)
        cfg = ModelConfig(arch=arch)
        model = build_model(cfg)
        opt = torch.optim.Adam(model.parameters(), lr=1e-3)
        kk = 0 if cfg.one_pass_prefixes else k
        counter = _OpCounter()
        with counter:
            loss = batch_loss(model, cfg, batch, labels, 5.0, kk, rng)
            opt.zero_grad()
            loss.backward()
            opt.step()
        scheme = "all prefixes" if kk == 0 else f"{kk} prefixes/traj"
        rows.append(
            Row(f"intent_train_{arch} ops per step of 40 traj ({scheme})", counter.n, "ops", None)
        )
    return rows


# Prefixes per trajectory and step in the README's split protocol (transformers: --prefixes 2).
PROTOCOL_PREFIXES = {
    "lstm": 8,
    "transformer": 2,
    "pf": 8,
    "lstm-noprep": 0,
    "transformer-noprep": 2,
}


class _OpCounter(TorchDispatchMode):
    """Counts the aten operators torch dispatches (forward, backward and optimiser)."""

    def __init__(self):
        super().__init__()
        self.n = 0

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        self.n += 1
        return func(*args, **(kwargs or {}))
