"""Evaluation of a trained model: accuracy along the motion, P&F's timing metric, per-sample correctness.

* ``accuracy_at``: accuracy on the first 10 %, 20 %, ..., 100 % of each trajectory
  (``ceil(f L)`` samples, the same cut as the data module's reference).
* ``settle``: for each trajectory, the fraction of the motion after which the
  prediction is right and stays right to the end (Pettersson & Falkman's timing
  metric); 1.0 if only the last sample is right, ``null`` (and counted as never)
  if the last prediction is wrong.  Reported as median and quartiles over the
  trajectories that settle, plus the share that never does.
* ``correct``: per trajectory, per sample, whether the prediction after that
  sample was right (for Figure 6-style plots).
* ``confidence_at``: the mean probability of the predicted class at the same
  cuts, beside ``accuracy_at``: where it is above the accuracy, the model is
  surer than it is right.
* ``log_loss``: the mean of ``-log p(true class)`` over every sample of every
  trajectory (its cross-entropy; a uniform guess gives ``log m``, the
  ``log_loss_uniform`` beside it): how well the p fit, sure and unsure alike.
  ``None`` for an always-sure baseline (p = 0 for the true class where it is
  wrong).
* ``told``: what the supervisor's filter (:class:`~hrc_viz.supervisor.intent.PredictionFilter`,
  ``supervisor.prediction_confidence`` for ``prediction_hold_samples`` samples)
  would have told the robot during each reach: the share of reaches in which
  it named a wrong slot at some point, in which the first slot it named was
  wrong, in which it never named the right one, and the share of the motion
  after which it first named the right one (quartiles).  A baseline's p is
  what the cell would get from it: with ``intent.rule_probabilities`` (the
  default) its softmax (:meth:`~hrc_viz.intent.baselines.Baseline.probabilities`),
  else a probability of 1 for its class, so that it is told whenever the
  class holds for the samples asked.  Its accuracy is its own class either
  way (:meth:`~hrc_viz.intent.baselines.Baseline.predict_sequence`).
* ``told_by_threshold``: ``told`` again at other thresholds
  (:data:`THRESHOLDS` by default), so that one run says which threshold
  keeps a new person's wrong slots from the robot and what it costs in how
  late the right one is named (not for an always-sure baseline: the same at
  every threshold).
* ``per_subject`` (a file that names two or more people, ``subject``): each
  person's ``accuracy_at``, count of trajectories and share told a wrong slot,
  and ``worst_subject_at``, the person with the lowest accuracy at each cut:
  a mean over new people can hide the one for whom the model fails.

Leading missing samples give no prediction and count as wrong (a uniform
``p`` for ``told``, as the streaming predictor gives before its first sample).
"""

from __future__ import annotations

import numpy as np
import torch

from hrc_viz.data.format import FRACTIONS, Dataset, prefix_length
from hrc_viz.intent.baselines import Baseline
from hrc_viz.intent.prefixes import prefix_logits


@torch.no_grad()
def probabilities_all(
    model, normalizer, ds: Dataset, chunk: int = 16, progress=None
) -> list[np.ndarray]:
    """p(class) ``(L, m)`` after every sample of every trajectory (NaN rows where there is no prediction yet)."""
    out = []
    trajs = ds.trajectories()
    for lo in range(0, len(trajs), chunk):
        part = [normalizer.prepare(t) for t in trajs[lo : lo + chunk]]
        xs = [
            torch.from_numpy(x) if len(x) else torch.zeros(1, normalizer.channels) for x, _ in part
        ]
        pairs = [(b, n) for b, (x, _) in enumerate(part) for n in range(1, len(x) + 1)]
        probs = (
            torch.softmax(prefix_logits(model, xs, pairs).double(), dim=1).numpy()
            if pairs
            else np.zeros((0, ds.n_classes))
        )
        j = 0
        for x, lead in part:
            p = np.full((len(x) + lead, ds.n_classes), np.nan)
            p[lead:] = probs[j : j + len(x)]
            j += len(x)
            out.append(p)
        if progress is not None:
            progress.update(len(part))
    return out


def classes_of(probabilities: list[np.ndarray]) -> list[np.ndarray]:
    """The predicted class of each row (``-1`` for a NaN row: no prediction yet)."""
    out = []
    for p in probabilities:
        c = np.full(len(p), -1)
        valid = ~np.isnan(p).any(axis=1)
        c[valid] = p[valid].argmax(axis=1)
        out.append(c)
    return out


def predict_all(model, normalizer, ds: Dataset, chunk: int = 16, progress=None) -> list[np.ndarray]:
    """Predicted class after every sample of every trajectory (``-1`` where there is no prediction yet)."""
    return classes_of(probabilities_all(model, normalizer, ds, chunk, progress))


def outputs_any(
    model, ckpt: dict, ds: Dataset, progress=None, rule_probabilities: bool = False
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """p(class) and the class after every sample of every trajectory (``model, ckpt`` as
    ``checkpoint.load_evaluable`` gives them).  A network's p are :func:`probabilities_all`'s and
    its class the likeliest (``-1`` where p is not finite).  A fitted baseline's class is its own
    (:meth:`Baseline.predict_sequence`, which its p's likeliest may not be where p is uniform,
    as at a reach's first sample), and its p, with ``rule_probabilities``, the softmax of its
    scores (:meth:`Baseline.probabilities`; a file fit before the rules had one is refused),
    else 1 for the class it names; both from one pass of its scores (:meth:`Baseline.outputs`)."""
    if not isinstance(model, Baseline):
        probabilities = probabilities_all(model, ckpt["normalizer"], ds, progress=progress)
        return probabilities, classes_of(probabilities)
    probabilities, classes = [], []
    for traj in ds.trajectories():
        c, p = model.outputs(traj, probabilities=rule_probabilities)
        if p is None:  # always sure: 1 for its class
            p = np.full((len(c), ds.n_classes), np.nan)
            p[c >= 0] = np.eye(ds.n_classes)[c[c >= 0]]
        probabilities.append(p)
        classes.append(c)
        if progress is not None:
            progress.update(1)
    return probabilities, classes


class _Rows:
    """An :class:`~hrc_viz.supervisor.intent.IntentModel` that gives a reach's p(class) rows in turn."""

    def __init__(self, rows: np.ndarray) -> None:
        m = rows.shape[1]
        self.rows = np.where(np.isnan(rows).any(axis=1, keepdims=True), 1.0 / m, rows)
        self.i = 0

    def reset(self) -> None:
        self.i = 0

    def update(self, c: np.ndarray) -> np.ndarray:
        self.i += 1
        return self.rows[self.i - 1]


def named_slots(rows: np.ndarray, confidence: float, hold: int) -> list[tuple[int, int]]:
    """``(sample, slot)`` each time the supervisor's filter, fed one reach's p(class) ``rows``, names a new slot."""
    from hrc_viz.supervisor.events import EventLog
    from hrc_viz.supervisor.intent import PredictionFilter

    log = EventLog()
    filt = PredictionFilter(_Rows(rows), confidence, hold, log)
    filt.start_motion(np.zeros((0, 3)))
    slots = []
    for i in range(len(rows)):
        filt.update(np.zeros(3))
        if len(log.events) > len(slots):
            slots.append((i, int(log.events[-1].slot)))
    return slots


def told(probabilities: list[np.ndarray], labels: np.ndarray, confidence: float, hold: int) -> dict:
    """What the supervisor's filter would tell the robot during each reach (module docstring: ``told``)."""
    wrong = first_wrong = 0
    right_at = []
    for rows, label in zip(probabilities, labels):
        slots = named_slots(rows, confidence, hold)
        wrong += any(s != label for _, s in slots)
        first_wrong += bool(slots) and slots[0][1] != label
        first_right = next((i for i, s in slots if s == label), None)
        if first_right is not None:
            right_at.append((first_right + 1) / len(rows))
    n = max(len(labels), 1)
    quart = np.percentile(right_at, [25, 50, 75]).round(4).tolist() if right_at else [None] * 3
    return {
        "confidence": confidence,
        "hold_samples": hold,
        "wrong": round(wrong / n, 4),
        "first_wrong": round(first_wrong / n, 4),
        "never_right": round(1 - len(right_at) / n, 4),
        "right_at": {"q1": quart[0], "median": quart[1], "q3": quart[2]},
    }


def by_subject(
    predictions: list[np.ndarray],
    probabilities: list[np.ndarray],
    labels: np.ndarray,
    subject: np.ndarray | None,
    confidence: float,
    hold: int,
) -> dict:
    """Each person's accuracy (``per_subject``), count, share told a wrong slot at ``confidence``
    for ``hold`` samples, and the worst person at each cut; empty unless two or more people."""
    people = [] if subject is None else sorted(set(subject.tolist()))
    if len(people) < 2:
        return {}
    acc, n, wrong = {}, {}, {}
    for s in people:
        idx = np.flatnonzero(subject == s)
        key = str(s)
        acc[key] = metrics([predictions[i] for i in idx], labels[idx])["accuracy_at"]
        n[key] = len(idx)
        wrong[key] = told([probabilities[i] for i in idx], labels[idx], confidence, hold)["wrong"]
    worst = [min(acc, key=lambda k: acc[k][i]) for i in range(len(FRACTIONS))]  # first wins a tie
    return {
        "per_subject": acc,
        "n_per_subject": n,
        "told_wrong_per_subject": wrong,
        "worst_subject_at": [{"subject": k, "accuracy": acc[k][i]} for i, k in enumerate(worst)],
    }


THRESHOLDS = (0.5, 0.7, 0.9)  # evaluate's ``told`` at these too (``--thresholds``)


def told_by_threshold(
    probabilities: list[np.ndarray], labels: np.ndarray, thresholds, hold: int
) -> dict[str, dict]:
    """``told`` at each of ``thresholds`` (keys as ``f"{c:g}"``, in rising order)."""
    return {f"{c:g}": told(probabilities, labels, c, hold) for c in sorted(set(thresholds))}


LOG_FLOOR = 1e-300  # a p of 0 (underflow) counts as this in log_loss


def log_loss(probabilities: list[np.ndarray], labels: np.ndarray) -> float:
    """Mean ``-log p(true class)`` over every sample (rows not finite, before a baseline's first
    valid sample, as uniform)."""
    total, count = 0.0, 0
    for rows, label in zip(probabilities, labels):
        p = np.asarray(rows, dtype=float)[:, int(label)]
        p = np.where(np.isfinite(p), p, 1.0 / rows.shape[1])
        total += float(-np.log(np.maximum(p, LOG_FLOOR)).sum())
        count += len(p)
    return round(total / max(count, 1), 4)


def confidence_at(probabilities: list[np.ndarray]) -> list[float]:
    """Mean probability of the predicted class at each cut of ``FRACTIONS`` (1/m for no prediction yet)."""
    out = []
    for f in FRACTIONS:
        rows = [p[prefix_length(len(p), f) - 1] for p in probabilities]
        out.append(float(np.mean([1.0 / len(r) if np.isnan(r).any() else r.max() for r in rows])))
    return [round(c, 4) for c in out]


def settle_fraction(correct: np.ndarray) -> float | None:
    """Fraction of the motion after which every prediction is right; None if the last one is wrong."""
    if not correct[-1]:
        return None
    wrong = np.flatnonzero(~correct)
    first_of_final_run = 0 if len(wrong) == 0 else wrong[-1] + 1
    return float((first_of_final_run + 1) / len(correct))


def metrics(predictions: list[np.ndarray], labels: np.ndarray) -> dict:
    """Every number of an evaluation from per-sample predictions."""
    correct = [p == k for p, k in zip(predictions, labels)]
    acc = [float(np.mean([c[prefix_length(len(c), f) - 1] for c in correct])) for f in FRACTIONS]
    settle = [settle_fraction(c) for c in correct]
    settled = np.array([s for s in settle if s is not None])
    quart = np.percentile(settled, [25, 50, 75]).round(4).tolist() if len(settled) else [None] * 3
    return {
        "fractions": FRACTIONS.tolist(),
        "accuracy_at": [round(a, 4) for a in acc],
        "settle": {
            "q1": quart[0],
            "median": quart[1],
            "q3": quart[2],
            "never": round(1 - len(settled) / len(settle), 4),
        },
        "settle_per_trajectory": settle,
        "n_trajectories": len(predictions),
    }
