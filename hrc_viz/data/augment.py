"""DMP-based augmentation of recordings (section 4.1.1): encode, perturb y0, g and tau, integrate, add noise.

Each recording is encoded as a position DMP (``hrc_viz.dmp``; orientation held
constant) after a running median of ``augment.smoothing`` samples removes
depth outliers and missing samples are interpolated.  A copy is made by
drawing

    y0' = y0 + N(0, (y0_noise * std of the training starts)^2)
    g'  = g  + N(0, (g_noise * std of the training ends of the same slot)^2)
    tau' = tau * exp(N(0, (tau_noise * std of the training log-durations)^2))

(per axis), integrating the DMP with ``y0', g', tau'`` (Euler steps of at most
``augment.integration_dt``, sampled at the recording's rate) and adding
Gaussian noise of ``augment.noise_std``.  ``tau'`` is clipped to the
range of the training recordings' durations.  The noise scales come from
the *training* recordings of the split only; each subset is grown only from
its own recordings, and every copy keeps the ``label``, ``subject`` and
``recording_id`` of its source, so leakage between subsets can be checked.
A grown subset holds its originals followed by the copies.

Beyond the paper, ``augment.shape_mix`` > 0 also varies the *path shape*,
which the paper's copies keep (same forcing weights): a copy takes

    w' = (1 - lambda) w + lambda w_other,   lambda ~ U(0, shape_mix)

with ``w_other`` the weights of another recording of the same slot, by
another person where the subset has one.  Copies then lie between the
shapes of the people in the subset, not only around each person's own.
At 0 (the paper's copies) no random numbers are drawn for it; the default is 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hrc_viz import quaternion as quat
from hrc_viz.config import AugmentConfig, DMPConfig
from hrc_viz.data.format import Dataset, fill_missing, from_trajectories, merge
from hrc_viz.dmp import CartesianDMP
from hrc_viz.dmp.batch import rollout_positions, samples_for

_BATCH = 256  # copies integrated together


@dataclass(frozen=True)
class AugmentStats:
    """Spreads of the training recordings that scale the perturbations."""

    y0_std: np.ndarray  # (3,) m
    g_std: np.ndarray  # (m, 3) m, per class
    log_tau_std: float  # 1
    tau_range: tuple[float, float]  # s, shortest and longest training recording


def running_median(traj: np.ndarray, window: int) -> np.ndarray:
    """Per-axis running median over ``window`` samples (odd; edges padded by repetition)."""
    if window <= 1:
        return traj.copy()
    half = window // 2
    padded = np.concatenate([np.repeat(traj[:1], half, 0), traj, np.repeat(traj[-1:], half, 0)])
    windows = np.lib.stride_tricks.sliding_window_view(padded, window, axis=0)  # (n, 3, window)
    return np.median(windows, axis=-1)


def encode(traj: np.ndarray, rate_hz: float, smoothing: int, dmp_cfg: DMPConfig) -> CartesianDMP:
    """A recording ``(n, 3)`` (NaN allowed) as a DMP; orientation is held at identity."""
    clean = running_median(fill_missing(traj), smoothing)
    times = np.arange(len(clean)) / rate_hz
    return CartesianDMP.fit(times, clean, np.tile(quat.IDENTITY, (len(clean), 1)), config=dmp_cfg)


def training_stats(
    encodings: list[CartesianDMP], labels: np.ndarray, n_classes: int
) -> AugmentStats:
    """Perturbation scales from the encoded training recordings of one split."""
    y0 = np.array([e.y0_ for e in encodings])
    g = np.array([e.g_ for e in encodings])
    taus = np.log([e.tau_ for e in encodings])
    g_std = np.array(
        [
            g[labels == c].std(axis=0) if np.sum(labels == c) > 1 else np.zeros(3)
            for c in range(n_classes)
        ]
    )
    return AugmentStats(
        y0_std=y0.std(axis=0),
        g_std=g_std,
        log_tau_std=float(taus.std()),
        tau_range=(float(np.exp(taus.min())), float(np.exp(taus.max()))),
    )


def perturbed_dmp(
    dmp: CartesianDMP,
    label: int,
    stats: AugmentStats,
    cfg: AugmentConfig,
    rng: np.random.Generator,
    weights: np.ndarray | None = None,
) -> CartesianDMP:
    """The encoded recording with perturbed start, goal and duration (its weights, or ``weights``)."""
    y0 = dmp.y0_ + rng.normal(0.0, 1.0, 3) * cfg.y0_noise * stats.y0_std
    g = dmp.g_ + rng.normal(0.0, 1.0, 3) * cfg.g_noise * stats.g_std[label]
    tau = dmp.tau_ * float(np.exp(rng.normal(0.0, cfg.tau_noise * stats.log_tau_std)))
    tau = float(np.clip(tau, *stats.tau_range))
    w = dmp.weights_ if weights is None else weights
    return CartesianDMP(tau, y0, g, dmp.q0_, dmp.go_, w, dmp.params)


def shape_partners(
    labels: np.ndarray, subjects: np.ndarray | None, sources: np.ndarray, rng: np.random.Generator
) -> np.ndarray:
    """For each source recording, another of its slot, by another person where there is one.

    A recording alone in its slot is its own partner (its copies keep its shape).
    """
    partners = np.empty(len(sources), int)
    for i, j in enumerate(sources):
        same = np.flatnonzero(labels == labels[j])
        others = same[same != j]
        if subjects is not None:
            elsewhere = others[subjects[others] != subjects[j]]
            others = elsewhere if len(elsewhere) else others
        partners[i] = rng.choice(others) if len(others) else j
    return partners


def grow(
    subset: Dataset,
    encodings: list[CartesianDMP],
    size: int,
    stats: AugmentStats,
    cfg: AugmentConfig,
    rng: np.random.Generator,
    progress=None,
) -> Dataset:
    """``subset`` (originals, encoded as ``encodings``) grown to ``size`` trajectories with DMP copies."""
    n = len(subset)
    if size < n:
        raise ValueError(f"cannot grow {n} recordings to fewer ({size})")
    if len(encodings) != n:
        raise ValueError("need one encoding per recording of the subset")
    # Sources in rounds through a shuffled order, so every recording is used about equally often.
    sources = np.concatenate([rng.permutation(n) for _ in range((size - n) // max(n, 1) + 1)])[
        : size - n
    ]
    mixed = [None] * len(sources)  # the paper's copies keep their source's shape
    if cfg.shape_mix > 0.0:
        partners = shape_partners(subset.labels, subset.subject, sources, rng)
        shares = rng.uniform(0.0, cfg.shape_mix, len(sources))
        mixed = [
            (1.0 - a) * encodings[j].weights_ + a * encodings[k].weights_
            for j, k, a in zip(sources, partners, shares)
        ]
    moved = [
        perturbed_dmp(encodings[j], int(subset.labels[j]), stats, cfg, rng, w)
        for j, w in zip(sources, mixed)
    ]
    # Integrate with steps of at most integration_dt; sample at the recording's rate.
    substeps = max(1, math.ceil(1.0 / (subset.rate_hz * cfg.integration_dt) - 1e-9))
    copies = []
    for lo in range(0, len(moved), _BATCH):
        chunk = moved[lo : lo + _BATCH]
        counts = [samples_for(d.tau_, subset.rate_hz) for d in chunk]
        for y in rollout_positions(chunk, 1.0 / subset.rate_hz, counts, substeps):
            copies.append(y + rng.normal(0.0, cfg.noise_std, y.shape))
        if progress is not None:
            progress.update(len(chunk))
    field = lambda name: None if getattr(subset, name) is None else getattr(subset, name)[sources]  # noqa: E731
    augmented = from_trajectories(
        copies,
        subset.labels[sources],
        subset.class_names,
        subset.rate_hz,
        subject=field("subject"),
        recording_id=field("recording_id"),
        augmented=np.ones(len(sources), bool),
    )
    # merge marks the originals not augmented where the subset does not say
    return merge([("the recordings", subset), ("their copies", augmented)])


def augment_dataset(
    ds: Dataset,
    size: int,
    cfg: AugmentConfig,
    dmp_cfg: DMPConfig,
    rng: np.random.Generator,
    progress=None,
) -> Dataset:
    """Any dataset grown to ``size`` trajectories by the paper's DMP perturbation, scales from ``ds`` itself.

    Every recording of ``ds`` is encoded; the spreads of their starts, per-class
    ends and log-durations scale the perturbations (:func:`training_stats`);
    copies keep ``label``, ``subject`` and ``recording_id`` of their source.
    A dataset without ``recording_id`` gets its recordings' indices as ids.
    Only ``ds``'s own recordings are sources, so a training set grown this way
    learns nothing of a validation or test set.  A set that already holds
    augmented copies is refused (copies of copies would narrow the spread).
    """
    if ds.augmented is not None and ds.augmented.any():
        raise ValueError(
            f"the dataset already holds {int(ds.augmented.sum())} augmented copies; "
            "augment its original recordings"
        )
    if size < len(ds):
        raise ValueError(f"--to {size} is smaller than the dataset's {len(ds)} recordings")
    if ds.recording_id is None:  # name each recording, so that its copies can name their source
        ds = from_trajectories(
            ds.trajectories(),
            ds.labels,
            ds.class_names,
            ds.rate_hz,
            subject=ds.subject,
            recording_id=np.arange(len(ds)),
        )
    encodings = []
    for j, traj in enumerate(ds.trajectories()):
        if np.sum(np.isfinite(traj[:, 0])) < 4:
            raise ValueError(f"trajectory {j} has fewer than 4 valid samples: nothing to encode")
        encodings.append(encode(traj, ds.rate_hz, cfg.smoothing, dmp_cfg))
        if progress is not None:
            progress.update(1)
    stats = training_stats(encodings, ds.labels, ds.n_classes)
    return grow(ds, encodings, size, stats, cfg, rng, progress)
