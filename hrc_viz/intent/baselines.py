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

Each rule's class is the best of a score per class (:meth:`Baseline.scores`):
minus the squared distance the rule measures (to the end point, or the mean
squared distance to the reference curve, for nearest-neighbour the nearest of
the class's), or the cosine (heading).  With probabilities
(:meth:`Baseline.probabilities`), ``p = softmax((a + b d) scores)``, where ``d``
is how far (m) the hand has come from the reach's first valid sample: the class
the rule names is the likeliest, and a rule grows surer as the reach goes on
(at its first sample, ``d = 0``, it is as sure as ``a`` alone makes it).
``scale = (a, b)``, both at least 0, is the pair that makes ``p`` fit best
(least mean cross-entropy over every prefix, :func:`fit_scale`) on reaches
of people the rule did not see: where the training file names two or more
people (``subject``), each person's reaches are scored by the rule fit on the
others', in turn, as the rule will meet a new worker.  Fit on the training
reaches themselves (as a file of one person, or without ``subject``, is;
nearest-neighbour leaves each trajectory's own curve out), nearest-neighbour
was far too sure on new people, worse than a uniform guess: in training a
reach's nearest other curve is often the same person's.  One factor alone
(``b = 0``) fits far worse: most prefixes are early, where the rules are
often wrong, so it leaves the rules unsure even at a reach's end.  So a rule
can drive the cell with the supervisor's confidence threshold and Bayes' rule
with the worker's habits as a network does, instead of always being sure.
Before the hand has moved, heading gives the training set's class shares.

``fit(kind, ds)`` gives a :class:`Baseline`; ``save``/``load`` use a plain
dict of tensors (``hrc_viz.baseline/1``), so ``evaluate`` reads it from the
file alone, like a network's checkpoint (a file written before ``scale`` was
fit has none: it predicts classes, and is refused where probabilities are
asked for).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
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
# how the scale is fit (:func:`fit_scale`): a run made with rules fit otherwise is not reused
SCALE_FIT = "across people"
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
    # (a, b): the softmax's factor a + b d on the scores, d the hand's distance (m) from the
    # reach's first valid sample, that fits best (None: not fit)
    scale: tuple[float, float] | None = None
    # how many people the scale was fit across, each held out in turn (0: on the training
    # reaches themselves, as every file before the key and a file of one person)
    scale_people: int = 0

    @property
    def shares(self) -> np.ndarray:
        """``(m,)``: each class's share of the reference curves (heading's p before the hand moves)."""
        counts = np.bincount(self.curve_labels, minlength=len(self.class_names))
        return counts / counts.sum()

    def scores(self, traj: np.ndarray, exclude: int | None = None):
        """The rule's score of each class after every sample from the first valid one.

        Returns ``(scores, still, lead, far)``: ``scores`` ``(n - lead, m)``, higher for a
        likelier class (the rule names the best); ``still`` ``(n - lead,)``, True where the rule
        has nothing to go on (heading before the hand has moved: it names the class most common
        in training); ``lead`` the count of missing samples before the first valid one; ``far``
        ``(n - lead,)`` the hand's distance (m) from its first valid sample.  For
        nearest-neighbour, ``exclude`` leaves reference curve ``exclude`` out (:func:`fit_scale`
        scores a training trajectory without its own curve)."""
        m = len(self.end_points)
        if self.kind in ("end-point", "minimum-jerk"):
            x, lead = forward_fill(traj)
            far = np.linalg.norm(x - x[:1], axis=1)
        else:
            x, lead = _relative(traj)
            far = np.linalg.norm(x, axis=1)
        n = len(x)
        still = np.zeros(n, dtype=bool)
        if n == 0:
            return np.zeros((0, m)), still, lead, far
        if self.kind == "heading":
            ends = self.end_points / np.linalg.norm(self.end_points, axis=1, keepdims=True)
            cosine = x @ ends.T / np.maximum(far, 1e-300)[:, None]
            return cosine, ~(far > 0), lead, far
        if self.kind.startswith(("minimum-jerk", "end-point")):
            if self.kind.startswith("minimum-jerk"):
                ahead = minimum_jerk_ahead(x, self.rate_hz, self.end_points)
            else:
                k = horizon_samples(self.rate_hz)
                idx = np.arange(n)
                back = np.maximum(idx - k, 0)
                steps = np.maximum(idx - back, 1)[:, None]
                ahead = x + (x - x[back]) / steps * k  # velocity over the last k samples, k on
            sq = np.sum((ahead[:, None, :] - self.end_points[None]) ** 2, axis=2)
            return -sq, still, lead, far
        mean_sq = self._mean_sq(x)
        if exclude is not None:
            mean_sq[exclude] = np.inf
        return self._curve_scores(mean_sq), still, lead, far

    def _curve_scores(self, mean_sq: np.ndarray) -> np.ndarray:
        """``(n, m)``: each class's score from the curves' mean squared distances ``(K, n)``,
        minus the least of its curves' (-inf for a class without a curve)."""
        out = np.full((mean_sq.shape[1], len(self.end_points)), -np.inf)
        for c in range(len(self.end_points)):
            mine = self.curve_labels == c
            if mine.any():
                out[:, c] = -mean_sq[mine].min(axis=0)
        return out

    def factor(self, far):
        """The softmax's factor ``a + b d`` on the scores at distance ``far`` (m) from the start."""
        a, b = self.scale
        return a + b * np.asarray(far, dtype=float)

    def _mean_sq(self, x: np.ndarray) -> np.ndarray:
        """``(K, n)``: each reference curve's mean squared distance to the first 1..n samples
        of the start-relative prefix ``x``."""
        n = len(x)
        ref = _padded(list(self.curves), n) if self.curves.shape[1] < n else self.curves
        sq = np.sum((ref[:, :n] - x[None]) ** 2, axis=2)
        return np.cumsum(sq, axis=1) / np.arange(1, n + 1)

    def predict_sequence(self, traj: np.ndarray) -> np.ndarray:
        """Predicted class after every sample of ``traj`` (``-1`` before its first valid sample).

        Nearest-neighbour names the class of the nearest curve, the first of those tied (at
        the first sample every curve is tied: each starts at its own start)."""
        return self.outputs(traj, probabilities=False)[0]

    def probabilities(self, traj: np.ndarray) -> np.ndarray:
        """``(n, m)``: p(class) after every sample of ``traj``, ``softmax((a + b d) scores)``
        (uniform before the first valid sample; heading's class shares before the hand moves)."""
        return self.outputs(traj)[1]

    def outputs(self, traj: np.ndarray, probabilities: bool = True):
        """:meth:`predict_sequence` and (with ``probabilities``, else None) :meth:`probabilities`
        of ``traj``, from one pass of :meth:`scores`."""
        if probabilities and self.scale is None:
            raise ValueError(unscaled(self.kind))
        classes = np.full(len(traj), -1)
        if self.kind == "nearest-neighbour":  # the nearest curve's class, the first of those tied
            x, lead = _relative(traj)
            far = np.linalg.norm(x, axis=1)
            still = np.zeros(len(x), dtype=bool)
            mean_sq = self._mean_sq(x)  # (K, 0) for a reach with no valid sample
            classes[lead:] = self.curve_labels[np.argmin(mean_sq, axis=0)]
            s = self._curve_scores(mean_sq)
        else:
            s, still, lead, far = self.scores(traj)
            classes[lead:] = np.where(still, int(np.argmax(self.shares)), np.argmax(s, axis=1))
        if not probabilities:
            return classes, None
        m = len(self.class_names)
        p = np.full((len(traj), m), 1.0 / m)
        p[lead:] = softmax_rows(self.factor(far)[:, None] * s)
        p[lead:][still] = self.shares
        return classes, p

    def as_dict(self) -> dict:
        return {
            "format": FORMAT,
            "kind": self.kind,
            "class_names": [str(c) for c in self.class_names],
            "rate_hz": float(self.rate_hz),
            "curves": torch.from_numpy(np.ascontiguousarray(self.curves, dtype=np.float32)),
            "curve_labels": torch.from_numpy(np.asarray(self.curve_labels, dtype=np.int64)),
            "end_points": torch.from_numpy(np.asarray(self.end_points, dtype=np.float32)),
            **({} if self.scale is None else {"scale": [float(v) for v in self.scale]}),
            **({"scale_people": int(self.scale_people)} if self.scale is not None else {}),
        }


def fit(kind: str, ds: Dataset) -> Baseline:
    """The ``kind`` baseline fit on ``ds`` (any class count and rate), its scale too
    (:func:`fit_scale`)."""
    baseline = references(kind, ds)
    baseline.scale, baseline.scale_people = fit_scale(baseline, ds)
    return baseline


def references(kind: str, ds: Dataset) -> Baseline:
    """The ``kind`` baseline's curves and end points from ``ds``, without a scale."""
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
    world = kind in WORLD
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


WORLD = ("end-point", "minimum-jerk", "nearest-neighbour", "class-mean")  # end points in world xyz


def adapted(trained: Baseline, reaches: list[np.ndarray], labels, prior: float) -> Baseline:
    """``trained`` after this worker's finished ``reaches`` (each ``(n, 3)``, NaN where missing)
    went to ``labels``: online adaptation of a rule (``intent.adapt``, beside the LSTM's output
    layer, :mod:`hrc_viz.intent.adapt`).

    Each class's end point (a world point, or a displacement from the reach's start for the
    ``-start`` rules and heading) becomes ``(prior e0 + sum of this worker's ends) / (prior + k)``
    over the worker's ``k`` reaches of it, ``e0`` the trained one: the posterior mean of a normal
    mean whose prior is ``e0``, worth ``prior`` reaches, so the rule moves to where this person's
    reaches of a slot end, the more the more of them it has seen, and a class not yet reached
    keeps ``e0``.
    Class-mean does the same with each class's mean curve (start-relative, padded with its last
    sample); nearest-neighbour takes the worker's reaches as reference curves beside the
    training file's.  The scale stays the trained one, and so do heading's class shares before
    the hand moves.  A reach with no valid sample is refused, as is a label outside the
    classes."""
    m = len(trained.class_names)
    labels = [int(y) for y in labels]
    if len(labels) != len(reaches):
        raise ValueError(f"{len(reaches)} reaches but {len(labels)} labels")
    bad = next((y for y in labels if not 0 <= y < m), None)
    if bad is not None:
        raise ValueError(f"label {bad} is not one of the rule's {m} classes")
    if not prior >= 0:
        raise ValueError(f"the prior weight must be at least 0, got {prior}")
    rel = [_relative(np.asarray(t, dtype=float))[0] for t in reaches]
    empty = next((j for j, r in enumerate(rel) if not len(r)), None)
    if empty is not None:
        raise ValueError(f"reach {empty} has no valid sample")
    labels = np.asarray(labels, dtype=int)
    if not len(rel):
        return trained
    kind = trained.kind
    if kind == "nearest-neighbour":
        longest = max(trained.curves.shape[1], max(len(r) for r in rel))
        curves = np.concatenate([_padded(list(trained.curves), longest), _padded(rel, longest)])
        return replace(trained, curves=curves, curve_labels=np.r_[trained.curve_labels, labels])
    count = np.bincount(labels, minlength=m).astype(float)
    if kind == "class-mean":
        longest = max(trained.curves.shape[1], max(len(r) for r in rel))
        sums = prior * _padded(list(trained.curves), longest)
        mine = _padded(rel, longest)
        for c in range(m):
            sums[c] += mine[labels == c].sum(axis=0)
        curves = np.where(
            count[:, None, None] + prior > 0,
            sums / np.maximum(count + prior, 1e-300)[:, None, None],
            _padded(list(trained.curves), longest),
        )
        return replace(trained, curves=curves)
    where = [forward_fill(np.asarray(t, dtype=float))[0] for t in reaches] if kind in WORLD else rel
    ends = shrunk_ends(trained.end_points, np.array([w[-1] for w in where]), labels, prior)
    if kind == "heading":  # a class whose mean end is at the start has no heading: the trained one
        ends = np.where((np.linalg.norm(ends, axis=1) > 0)[:, None], ends, trained.end_points)
    return replace(trained, end_points=ends)


def shrunk_ends(trained: np.ndarray, ends: np.ndarray, labels, prior: float) -> np.ndarray:
    """``(m, 3)``: each class's end point after a worker's reaches ended at ``ends`` ``(k, 3)``
    going to ``labels``: ``(prior e0 + sum of the class's ends) / (prior + k_c)``, ``e0`` the
    ``trained`` one, kept where the class has no reach (the posterior mean of a normal mean whose
    prior is ``e0``, worth ``prior`` reaches).  A rule's adaptation (:func:`adapted`) and the
    LSTM's end-point prior's (``hrc_viz.intent.adapt``) both."""
    out = np.array(trained, dtype=float)
    ends = np.asarray(ends, dtype=float).reshape(-1, 3)
    labels = np.asarray(labels, dtype=int)
    for c in range(len(out)):
        mine = ends[labels == c]
        if len(mine):
            out[c] = (prior * out[c] + mine.sum(axis=0)) / (prior + len(mine))
    return out


def unscaled(kind: str) -> str:
    """The refusal of probabilities from a ``kind`` baseline that has no ``scale``."""
    return (
        f"this {kind} baseline was fit before the rules had probabilities (its file has no "
        f"'scale'): fit it again, python -m hrc_viz.intent train --arch {kind} --data FILE --out FILE"
    )


def softmax_rows(z: np.ndarray) -> np.ndarray:
    """Softmax along the last axis; a row's ``-inf`` entries get 0 (each row has a finite one)."""
    z = z - z.max(axis=-1, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=-1, keepdims=True)


def scale_rows(baseline: Baseline, ds: Dataset):
    """The prefixes :func:`fit_scale` fits on: ``(scores, truth, far, people)``, each prefix's
    scores of the classes, its true class and the hand's distance from its start (rows over every
    prefix of every trajectory), and how many people were held out.

    Where ``ds`` names two or more people, each person's trajectories are scored by the rule fit
    (:func:`references`) on the other people's, in turn; a person without whom some class would
    have no trajectory (or heading no heading) is left out, and where none can be held out the
    rule scores ``ds``'s own trajectories (``people`` 0; nearest-neighbour without each
    trajectory's own curve).  Heading's prefixes before the hand moves, and a nearest-neighbour
    prefix whose class has no other curve, say nothing of the scale and are left out."""
    groups = []  # (rule, trajectories' indices, exclude own curve)
    people = [] if ds.subject is None else sorted(set(ds.subject.tolist()))
    if len(people) >= 2:
        for person in people:
            mine = np.flatnonzero(ds.subject == person)
            try:
                rule = references(baseline.kind, ds.subset(np.flatnonzero(ds.subject != person)))
            except ValueError:  # a class (or heading) that only this person gives
                continue
            groups.append((rule, mine, False))
    held_out = len(groups)
    if not groups:
        groups = [(baseline, np.arange(len(ds)), baseline.kind == "nearest-neighbour")]
    rows, truth, dist = [], [], []
    for rule, idx, own in groups:
        for j in idx:
            y = int(ds.labels[j])
            s, still, _, far = rule.scores(ds.trajectory(int(j)), exclude=int(j) if own else None)
            keep = ~still & np.isfinite(s[:, y])
            rows.append(s[keep] - s[keep].max(axis=1, keepdims=True))
            truth.append(np.full(int(keep.sum()), y))
            dist.append(far[keep])
    return np.concatenate(rows), np.concatenate(truth), np.concatenate(dist), held_out


def fit_scale(baseline: Baseline, ds: Dataset) -> tuple[tuple[float, float], int]:
    """``(a, b)``, both at least 0, for which ``softmax((a + b d) scores)`` fits best: the least
    mean cross-entropy of the true class over :func:`scale_rows`' prefixes (each person scored by
    the rule fit on the others where ``ds`` names two or more); and how many people were held out
    (0: ``ds``'s own trajectories were scored).

    With ``z = (a + b d) s``, the mean cross-entropy ``mean(logsumexp(z) - z_true)`` is convex in
    ``(a, b)`` (the logits are linear in them), so Newton's method with a backtracking line
    search, holding at 0 a factor whose slope there points below 0, finds its least: the
    gradient is ``mean((E_p[s] - s_true) (1, d))``, the Hessian ``mean(Var_p[s] (1, d)(1, d)^T)``."""
    s, y, d, people = scale_rows(baseline, ds)
    if not len(s):
        raise ValueError(f"the {baseline.kind} baseline has no prefix to fit its scale on")
    return _least_cross_entropy(s, y, d), people


def _least_cross_entropy(s: np.ndarray, y: np.ndarray, d: np.ndarray) -> tuple[float, float]:
    """:func:`fit_scale`'s Newton's method on the rows ``s`` (each row's best 0), ``y``, ``d``."""
    s = np.where(np.isfinite(s), s, -1e300)  # a class with no curve: p = 0 at any scale
    true = s[np.arange(len(s)), y]
    phi = np.stack([np.ones_like(d), d], axis=1)  # (N, 2): the factor's features

    def loss(theta: np.ndarray) -> float:
        z = (phi @ theta)[:, None] * s
        z = z - z.max(axis=1, keepdims=True)
        return float(np.mean(np.log(np.exp(z).sum(axis=1)) - z[np.arange(len(z)), y]))

    # start: one factor for every prefix, of the scores' typical spread
    spread = float(np.median(-s.min(axis=1, where=s > -1e299, initial=0.0)))
    theta = np.array([1.0 / spread if spread > 0 else 1.0, 0.0])
    f = loss(theta)
    for _ in range(100):
        z = (phi @ theta)[:, None] * s
        p = softmax_rows(z)
        mean = np.sum(p * np.where(p > 0, s, 0.0), axis=1)
        var = np.sum(p * np.where(p > 0, (s - mean[:, None]) ** 2, 0.0), axis=1)
        grad = phi.T @ (mean - true) / len(s)
        hess = (phi * var[:, None]).T @ phi / len(s)
        free = ~((theta <= 0) & (grad > 0))  # a factor at 0 that would go below it stays
        step = np.zeros(2)
        if free.any():
            h = hess[np.ix_(free, free)] + 1e-12 * np.eye(int(free.sum()))
            step[free] = -np.linalg.solve(h, grad[free])
        t, better = 1.0, False
        while t > 1e-10:
            trial = np.maximum(theta + t * step, 0.0)
            if (ft := loss(trial)) < f - 1e-15:
                better = True
                break
            t *= 0.5
        if not better:
            break
        done = f - ft < 1e-12 * max(1.0, abs(f))
        theta, f = trial, ft
        if done:
            break
    return float(theta[0]), float(theta[1])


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
        tuple(float(v) for v in d["scale"]) if "scale" in d else None,
        int(d.get("scale_people", 0)),
    )
