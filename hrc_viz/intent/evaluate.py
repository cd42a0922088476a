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

Leading missing samples give no prediction and count as wrong.
"""

from __future__ import annotations

import numpy as np
import torch

from hrc_viz.data.format import FRACTIONS, Dataset, prefix_length
from hrc_viz.intent.baselines import Baseline
from hrc_viz.intent.prefixes import prefix_logits


@torch.no_grad()
def predict_all(model, normalizer, ds: Dataset, chunk: int = 16, progress=None) -> list[np.ndarray]:
    """Predicted class after every sample of every trajectory (``-1`` where there is no prediction yet)."""
    out = []
    trajs = ds.trajectories()
    for lo in range(0, len(trajs), chunk):
        part = [normalizer.prepare(t) for t in trajs[lo : lo + chunk]]
        xs = [
            torch.from_numpy(x) if len(x) else torch.zeros(1, normalizer.channels) for x, _ in part
        ]
        pairs = [(b, n) for b, (x, _) in enumerate(part) for n in range(1, len(x) + 1)]
        pred = prefix_logits(model, xs, pairs).argmax(dim=1).numpy() if pairs else np.zeros(0, int)
        j = 0
        for x, lead in part:
            p = np.full(len(x) + lead, -1)
            p[lead:] = pred[j : j + len(x)]
            j += len(x)
            out.append(p)
        if progress is not None:
            progress.update(len(part))
    return out


def predict_any(model, ckpt: dict, ds: Dataset, progress=None) -> list[np.ndarray]:
    """:func:`predict_all` for a network, or a fitted baseline's own per-sample predictions
    (``model, ckpt`` as ``checkpoint.load_evaluable`` gives them)."""
    if not isinstance(model, Baseline):
        return predict_all(model, ckpt["normalizer"], ds, progress=progress)
    out = []
    for traj in ds.trajectories():
        out.append(model.predict_sequence(traj))
        if progress is not None:
            progress.update(1)
    return out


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
