"""``evaluate``'s ``told`` and ``confidence_at``: what the supervisor's filter would tell the robot."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from hrc_viz.config import default_config
from hrc_viz.data.format import FRACTIONS, load, prefix_length
from hrc_viz.intent import checkpoint
from hrc_viz.intent.evaluate import (
    confidence_at,
    log_loss,
    named_slots,
    probabilities_all,
    told,
    told_by_threshold,
)
from hrc_viz.intent.streaming import StreamingPredictor
from hrc_viz.supervisor.events import EventLog
from hrc_viz.supervisor.intent import PredictionFilter

ROOT = Path(__file__).resolve().parent.parent


def test_told_counts_the_slots_the_filter_names_by_hand():
    nan = [np.nan, np.nan]
    a = np.array([[0.6, 0.4], [0.3, 0.7], [0.3, 0.7], [0.2, 0.8], [0.9, 0.1], [0.9, 0.1]])
    b = np.array([nan, [0.2, 0.8], [0.2, 0.8], [0.2, 0.8]])
    c = np.array([[0.45, 0.55]] * 4)
    labels = np.array([0, 1, 0])
    # a: the one-sample 0 is no flicker the robot hears; 1 (wrong) held from sample 1, then 0 from 4.
    assert named_slots(a, 0.6, 2) == [(2, 1), (5, 0)]
    assert named_slots(b, 0.6, 2) == [(2, 1)]  # the missing first sample is uniform: nothing
    assert named_slots(c, 0.6, 2) == []  # never sure enough
    t = told([a, b, c], labels, 0.6, 2)
    assert t["wrong"] == t["first_wrong"] == t["never_right"] == round(1 / 3, 4)
    assert t["right_at"]["median"] == round(np.median([6 / 6, 3 / 4]), 4)
    # Without the hold the first sample is heard: a names its right slot first, then the wrong one.
    assert named_slots(a, 0.6, 1) == [(0, 0), (1, 1), (4, 0)]
    once = told([a, b, c], labels, 0.6, 1)
    assert once["first_wrong"] == 0.0 and once["wrong"] == round(1 / 3, 4)
    low = told([c], labels[2:], 0.5, 2)  # 0.55 >= 0.5: slot 1 named, and it is wrong
    assert low["wrong"] == low["first_wrong"] == low["never_right"] == 1.0
    assert confidence_at([a, c])[0] == round((0.6 + 0.55) / 2, 4)
    assert confidence_at([b])[0] == 0.5  # no prediction yet: 1/m


def test_told_by_threshold_is_told_at_each_threshold():
    # Wrong (slot 1) at 0.8 for three samples, then right (slot 0) at 0.95.
    a = np.array([[0.2, 0.8]] * 3 + [[0.95, 0.05]] * 3)
    by = told_by_threshold([a], np.array([0]), [0.9, 0.5, 0.7, 0.5], 2)
    assert list(by) == ["0.5", "0.7", "0.9"]  # rising, once each
    assert by["0.5"]["wrong"] == by["0.7"]["wrong"] == 1.0  # 0.8 is enough: slot 1 named
    assert by["0.9"]["wrong"] == 0.0 and by["0.9"]["right_at"]["median"] == round(5 / 6, 4)
    assert by["0.5"]["right_at"]["median"] == round(5 / 6, 4)  # named at sample 4 either way
    # On random p(class): each entry is told() there, and a higher threshold never tells a wrong
    # slot in more reaches (a class held at p >= 0.9 is held at p >= 0.5 too).
    rng = np.random.default_rng(0)
    rows = [rng.dirichlet(np.ones(4) * 0.3, size=int(n)) for n in rng.integers(5, 40, 60)]
    labels = rng.integers(0, 4, 60)
    grid = [0.3, 0.5, 0.7, 0.9, 0.95]
    by = told_by_threshold(rows, labels, grid, 2)
    for c in grid:
        assert by[f"{c:g}"] == told(rows, labels, c, 2)
    wrong = [by[f"{c:g}"]["wrong"] for c in grid]
    assert wrong == sorted(wrong, reverse=True) and wrong[0] > wrong[-1], wrong


@pytest.mark.parametrize("name", ["lstm", "transformer"])
def test_told_is_what_the_supervisor_does_streaming_the_shipped_model(name):
    """The batch p(class) of every prefix, through ``named_slots``, names the slots at the samples that the
    supervisor's own filter, streaming the same model sample by sample, names them."""
    cfg = default_config().supervisor
    ds = load(ROOT / "assets" / "demo_recordings.npz").subset(range(6))  # 6 reaches: a few seconds
    path = ROOT / "models" / f"{name}.pt"
    with torch.device("cpu"):
        model, ckpt = checkpoint.load(path)
        batch = probabilities_all(model, ckpt["normalizer"], ds)
    streamed, cuts = [], []
    for traj in ds.trajectories():
        log = EventLog()
        filt = PredictionFilter(
            StreamingPredictor.from_checkpoint(path),
            cfg.prediction_confidence,
            cfg.prediction_hold_samples,
            log,
        )
        filt.start_motion(np.zeros((0, 3)))
        ps, named = [], []
        for i, c in enumerate(traj):
            filt.update(c)
            ps.append(filt.p)
            if len(log.events) > len(named):
                named.append((i, log.events[-1].slot))
        streamed.append(named)
        cuts.append([ps[prefix_length(len(ps), f) - 1].max() for f in FRACTIONS])
    got = [
        named_slots(rows, cfg.prediction_confidence, cfg.prediction_hold_samples) for rows in batch
    ]
    assert got == streamed
    assert sum(len(g) for g in got) >= len(ds)  # the demo reaches are named: the check is not empty
    np.testing.assert_allclose(confidence_at(batch), np.mean(cuts, axis=0), atol=1e-4)


def test_log_loss_is_the_mean_minus_log_p_of_the_true_class_over_every_sample():
    """By hand: two reaches of 2 and 3 samples; a row not finite (no prediction yet) counts as
    uniform; a p of 0 counts as the floor, not as infinity; a uniform guess gives log m."""
    a = np.array([[0.8, 0.1, 0.1], [np.nan, np.nan, np.nan]])
    b = np.array([[0.2, 0.5, 0.3], [0.0, 1.0, 0.0], [0.1, 0.1, 0.8]])
    want = -(np.log(0.8) + np.log(1 / 3) + np.log(0.3) + np.log(1e-300) + np.log(0.8)) / 5
    assert log_loss([a, b], np.array([0, 2])) == pytest.approx(want, abs=1e-4)
    assert log_loss([np.full((7, 4), 0.25)], np.array([1])) == pytest.approx(np.log(4), abs=1e-4)
    # over samples, not reaches: the long reach weighs more than a mean of reaches' means
    per_reach = (
        -(np.log(0.8) + np.log(1 / 3)) / 2 - (np.log(0.3) + np.log(1e-300) + np.log(0.8)) / 3
    ) / 2
    assert abs(log_loss([a, b], np.array([0, 2])) - per_reach) > 1
