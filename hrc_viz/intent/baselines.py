"""Simple baselines, trained and evaluated by the same CLI as the networks: a network must beat them.

All of them are causal: the prediction after sample n uses samples 1..n only
(missing samples carried forward, none before the first valid one), and
nothing of the trajectory's total length.

* ``nearest-neighbour``: the training trajectory whose first n samples, taken
  relative to its own start, are nearest (mean squared distance) to the
  prefix relative to its start; its class.  A training trajectory shorter
  than n is padded with its last sample.
* ``class-mean``: the same distance to each class's mean start-relative
  trajectory (the mean over the class's training trajectories, each padded
  with its last sample to the longest).
* ``end-point``: where the hand is now, moved ``horizon`` s ahead at its
  present velocity (over the last ``horizon`` s), and the class whose mean
  end point (world coordinates) is nearest.
* ``end-point-start``: the same on displacements from the reach's first valid
  sample, with each class's mean displacement as its end point: the rule for
  people who work elsewhere in the frame (the ``start-velocity`` inputs' rule).
* ``heading``: the direction the hand has come from the reach's first valid
  sample, and the class whose mean displacement points most nearly that way
  (largest cosine).  It needs neither how far the hand has come nor how fast,
  so it can tell targets apart early in a straight reach, where the end-point
  rules still see the hand nearest to whatever is nearest the start.  Before
  the hand has moved at all it says the class most common in training.
* ``minimum-jerk``: where the hand would stop if the reach were a minimum-jerk
  movement (:func:`minimum_jerk_ahead`), and the class whose mean end point
  (world coordinates) is nearest.  The end-point rules look 0.1 s ahead; this
  one looks to the end of the reach, read from how far the hand has come, how
  fast it moves and how long ago the reach began (its first valid sample), so
  it needs neither the person's speed nor their reach length.  It assumes the
  trajectory begins where the hand began to move, as the cell's onset
  detection and ``data trim`` cut it: a rest before the motion makes it read
  the reach as earlier than it is.
* ``minimum-jerk-start``: the same on displacements from the reach's first
  valid sample, with each class's mean displacement as its end point.

``fit(kind, ds)`` gives a :class:`Baseline`; ``save``/``load`` use a plain
dict of tensors (``hrc_viz.baseline/1``), so ``evaluate`` reads it from the
file alone, like a network's checkpoint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from hrc_viz.data.format import Dataset, empty_classes, no_training_trajectory
from hrc_viz.intent.inputs import class_end_points, forward_fill
from hrc_viz.safety import minimum_jerk

BASELINES = (
    "nearest-neighbour",
    "class-mean",
    "end-point",
    "end-point-start",
    "heading",
    "minimum-jerk",
    "minimum-jerk-start",
)
FORMAT = "hrc_viz.baseline/1"
HORIZON = 0.1  # s, the end-point baseline's look-ahead (and the minimum-jerk rule's window)
STILL = 0.01  # m: closer than this to its start, the minimum-jerk rule looks HORIZON ahead only


def horizon_samples(rate_hz: float) -> int:
    """``HORIZON`` in samples at ``rate_hz`` (at least one)."""
    return max(1, int(round(HORIZON * rate_hz)))


def minimum_jerk_phase(covered: np.ndarray, q: np.ndarray, iterations: int = 32) -> np.ndarray:
    """The phase ``tau`` at which a minimum-jerk reach has covered ``covered`` of its distance
    from the start within the last window, where the window began at ``q`` times the time since the start.

    A reach ``D s(t / T)``, ``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5``, is at distance
    ``D s(tau)`` from its start at time ``t = tau T`` and was at ``D s(q tau)`` at time
    ``q t``, so the share of today's distance covered since then is
    ``R(tau) = 1 - s(q tau) / s(tau)``: neither ``D`` nor ``T`` is in it.  ``R``
    falls from ``1 - q^3`` at the reach's start to ``1 - s(q)`` at its end
    (tested), so it is inverted by bisection.  A share above ``1 - q^3`` (the hand
    faster than any minimum-jerk start) gives 0, one below ``1 - s(q)`` (stopped,
    or come back) gives 1."""
    covered = np.asarray(covered, dtype=float)
    q = np.broadcast_to(np.asarray(q, dtype=float), covered.shape)
    if covered.ndim == 0:  # one row, as streaming asks: the same steps in floats, not arrays
        return np.float64(_phase(float(covered), float(q), iterations))
    lo, hi = np.zeros_like(covered), np.ones_like(covered)
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        later = 1.0 - minimum_jerk(q * mid) / np.maximum(minimum_jerk(mid), 1e-300) > covered
        lo, hi = np.where(later, mid, lo), np.where(later, hi, mid)
    return 0.5 * (lo + hi)


def _phase(covered: float, q: float, iterations: int) -> float:
    """:func:`minimum_jerk_phase` for one share, in floats."""

    lo, hi = 0.0, 1.0
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        b = q * mid
        here = mid * mid * mid * (10.0 - 15.0 * mid + 6.0 * mid * mid)
        then = b * b * b * (10.0 - 15.0 * b + 6.0 * b * b)
        if 1.0 - then / max(here, 1e-300) > covered:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def minimum_jerk_rows(
    pos: np.ndarray,
    step: np.ndarray,
    start: np.ndarray,
    n: np.ndarray,
    window: int,
    lead: float,
    ends: np.ndarray,
) -> np.ndarray:
    """``(..., 3)``: where a minimum-jerk reach would stop, for rows of what a causal rule has seen.

    ``pos`` is where the hand is, ``step`` its mean displacement per sample over the last
    ``window`` samples (over fewer within ``window`` samples of the start), ``start`` where
    the reach began and ``n`` how many samples ago (all ``(..., 3)`` but ``n``, ``(...)``).
    The phase (:func:`minimum_jerk_phase`) is read from how much of the hand's distance
    from the start (along the way it has come) it covered within the window, and how long
    ago the reach began.  The distance still to go is ``distance (1 - s) / s``, along
    ``step``, from where the hand is now, and at most twice the distance from the start to
    the farthest of the class end points ``ends`` ``(m, 3)``.  For a minimum-jerk reach this
    is its end point once the window no longer reaches back to the start, at any speed and
    length (tested).  Within ``window`` samples of the start, or closer than ``STILL`` to
    it, the phase cannot be read, and it looks ``lead`` samples ahead at ``step``, as the
    end-point rule does.  The minimum-jerk baseline and the end-point prior's
    ``minimum_jerk`` term both call it.
    """
    pos, step, start = (np.asarray(a, dtype=float) for a in (pos, step, start))
    ends = np.asarray(ends, dtype=float)
    cap = 2.0 * np.linalg.norm(start[..., None, :] - ends, axis=-1).max(axis=-1)
    if pos.ndim == 1:  # one row, as streaming asks at every sample: floats, not arrays
        return _one_row(pos, step, start, float(n), window, lead, float(cap))
    n = np.asarray(n, dtype=float)
    d = pos - start
    far = np.linalg.norm(d, axis=-1)
    way = d / np.maximum(far, 1e-12)[..., None]
    covered = window * np.sum(step * way, axis=-1) / np.maximum(far, 1e-12)
    done = minimum_jerk(minimum_jerk_phase(covered, (n - window) / np.maximum(n, 1.0)))
    to_go = np.minimum(far * (1.0 - done) / np.maximum(done, 1e-3), cap)
    size = np.linalg.norm(step, axis=-1)
    ahead = pos + step / np.maximum(size, 1e-12)[..., None] * to_go[..., None]
    near = (n <= window) | (far < STILL)  # the window reaches back to the start: no phase in it
    return np.where(near[..., None], pos + lead * step, ahead)


def _one_row(pos, step, start, n: float, window: int, lead: float, cap: float) -> np.ndarray:
    """:func:`minimum_jerk_rows` for one row."""
    d = pos - start
    far = math.sqrt(float(d @ d))
    if n <= window or far < STILL:
        return pos + lead * step
    done = float(minimum_jerk(_phase(window * float(step @ d) / far**2, (n - window) / n, 32)))
    to_go = min(far * (1.0 - done) / max(done, 1e-3), cap)
    return pos + step / max(math.sqrt(float(step @ step)), 1e-12) * to_go


def minimum_jerk_ahead(x: np.ndarray, rate_hz: float, ends: np.ndarray) -> np.ndarray:
    """``(n, 3)``: after every sample of ``x`` (forward-filled, from the reach's first
    sample), where a minimum-jerk reach would stop (:func:`minimum_jerk_rows`), with a
    window and a look-ahead of ``HORIZON`` s."""
    k = horizon_samples(rate_hz)
    n = np.arange(len(x))
    back = np.maximum(n - k, 0)
    step = (x - x[back]) / np.maximum(n - back, 1)[:, None]
    return minimum_jerk_rows(x, step, x[0], n, k, k, ends)


def _relative(traj: np.ndarray) -> tuple[np.ndarray, int]:
    """Forward-filled positions relative to the first valid one, and the count of leading missing samples."""
    x, lead = forward_fill(traj)
    return (x - x[0] if len(x) else x), lead


def _padded(curves: list[np.ndarray], length: int) -> np.ndarray:
    """``(M, length, 3)``: each curve padded with (or cut at) its last sample."""
    out = np.empty((len(curves), length, 3))
    for m, c in enumerate(curves):
        n = min(len(c), length)
        out[m, :n] = c[:n]
        out[m, n:] = c[n - 1]
    return out


@dataclass
class Baseline:
    kind: str
    class_names: list[str]
    rate_hz: float
    curves: np.ndarray  # (K, T, 3): training trajectories (nearest-neighbour) or class means
    curve_labels: np.ndarray  # (K,)
    # (m, 3): class mean end points, world (end-point-start, heading: displacements)
    end_points: np.ndarray

    def predict_sequence(self, traj: np.ndarray) -> np.ndarray:
        """Predicted class after every sample of ``traj`` (``-1`` before its first valid sample)."""
        out = np.full(len(traj), -1)
        if self.kind == "heading":
            x, lead = _relative(traj)
            if len(x) == 0:
                return out
            ends = self.end_points / np.linalg.norm(self.end_points, axis=1, keepdims=True)
            far = np.linalg.norm(x, axis=1, keepdims=True)
            cosine = x @ ends.T / np.maximum(far, 1e-300)
            common = int(np.bincount(self.curve_labels, minlength=len(ends)).argmax())
            out[lead:] = np.where(far[:, 0] > 0, np.argmax(cosine, axis=1), common)
            return out
        if self.kind.startswith("minimum-jerk"):
            x, lead = forward_fill(traj) if self.kind == "minimum-jerk" else _relative(traj)
            if len(x) == 0:
                return out
            ahead = minimum_jerk_ahead(x, self.rate_hz, self.end_points)
            d = np.linalg.norm(ahead[:, None, :] - self.end_points[None], axis=2)
            out[lead:] = np.argmin(d, axis=1)
            return out
        if self.kind.startswith("end-point"):
            x, lead = forward_fill(traj) if self.kind == "end-point" else _relative(traj)
            if len(x) == 0:
                return out
            k = horizon_samples(self.rate_hz)
            n = np.arange(len(x))
            back = np.maximum(n - k, 0)
            steps = np.maximum(n - back, 1)[:, None]
            ahead = x + (x - x[back]) / steps * k  # velocity over the last k samples, k samples on
            d = np.linalg.norm(ahead[:, None, :] - self.end_points[None], axis=2)
            out[lead:] = np.argmin(d, axis=1)
            return out
        x, lead = _relative(traj)
        if len(x) == 0:
            return out
        ref = _padded(list(self.curves), len(x)) if self.curves.shape[1] < len(x) else self.curves
        sq = np.sum((ref[:, : len(x)] - x[None]) ** 2, axis=2)  # (K, n)
        mean_sq = np.cumsum(sq, axis=1) / np.arange(1, len(x) + 1)
        out[lead:] = self.curve_labels[np.argmin(mean_sq, axis=0)]
        return out

    def as_dict(self) -> dict:
        return {
            "format": FORMAT,
            "kind": self.kind,
            "class_names": [str(c) for c in self.class_names],
            "rate_hz": float(self.rate_hz),
            "curves": torch.from_numpy(np.ascontiguousarray(self.curves, dtype=np.float32)),
            "curve_labels": torch.from_numpy(np.asarray(self.curve_labels, dtype=np.int64)),
            "end_points": torch.from_numpy(np.asarray(self.end_points, dtype=np.float32)),
        }


def fit(kind: str, ds: Dataset) -> Baseline:
    """The ``kind`` baseline fit on ``ds`` (any class count and rate)."""
    if kind not in BASELINES:
        raise ValueError(f"baseline must be one of {', '.join(BASELINES)}, got {kind!r}")
    rel = [_relative(t)[0] for t in ds.trajectories()]
    keep = [j for j, r in enumerate(rel) if len(r)]
    if len(keep) < len(rel):
        raise ValueError(
            f"trajectory {next(j for j, r in enumerate(rel) if not len(r))} has no valid sample"
        )
    longest = max(len(r) for r in rel)
    padded = _padded(rel, longest)
    labels = np.asarray(ds.labels)
    missing, _ = empty_classes(ds)
    if missing:
        raise ValueError(no_training_trajectory(ds, missing[0]))
    world = kind in ("end-point", "minimum-jerk", "nearest-neighbour", "class-mean")
    where = [forward_fill(t)[0] for t in ds.trajectories()] if world else rel
    ends = class_end_points(where, labels, ds.n_classes)
    if kind == "heading":
        still = np.flatnonzero(np.linalg.norm(ends, axis=1) == 0)
        if len(still):
            raise ValueError(
                f"class {ds.class_names[still[0]]!r} ends, on average, where its reaches start: "
                "it has no heading"
            )
    if kind == "class-mean":
        curves = np.array([padded[labels == c].mean(axis=0) for c in range(ds.n_classes)])
        curve_labels = np.arange(ds.n_classes)
    else:
        curves, curve_labels = padded, labels
    return Baseline(kind, list(ds.class_names), ds.rate_hz, curves, curve_labels, ends)


def save(path: str | Path, baseline: Baseline) -> None:
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    torch.save(baseline.as_dict(), path)


def from_dict(d: dict) -> Baseline:
    return Baseline(
        d["kind"],
        list(d["class_names"]),
        float(d["rate_hz"]),
        d["curves"].numpy().astype(float),
        d["curve_labels"].numpy(),
        d["end_points"].numpy().astype(float),
    )
