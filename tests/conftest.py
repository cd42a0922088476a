"""Shared test fixtures: a small data protocol config (fast), built on the shipped config.yaml,
and a spy on what training feeds its steps and its validation.

Two plugins of the suite's own are loaded here: ``ci_rules`` (a skip fails under CI)
and ``watchdog`` (a test that hangs ends the run with every thread's stack, instead of
holding CI until its own limit).
"""

from __future__ import annotations

import pytest
import yaml

from hrc_viz.config import DEFAULT_PATH, from_dict, merge

pytest_plugins = ["ci_rules", "watchdog"]

SMALL = {
    "synthetic": {"n_recordings": 40},
    "splits": {"n_splits": 3, "val_recordings": 8, "test_recordings": 8},
    "augment": {"train": 60, "val": 20, "test": 20},
}


START_NOTE = "reaches begin with the hand already moving"  # data.trim.start_note


def notes_besides_start(stdout: str) -> list[str]:
    """The notes a command printed, less the one that says a file's reaches begin in mid-motion:
    the tests' toy reaches at a constant speed do, and get it."""
    return [line for line in stdout.splitlines() if "note:" in line and START_NOTE not in line]


@pytest.fixture(scope="session")
def small_cfg():
    """The shipped config with a small recording set and small splits."""
    return from_dict(merge(yaml.safe_load(DEFAULT_PATH.read_text()), SMALL))


@pytest.fixture
def training_spy(monkeypatch):
    """``(seen, checked)``: per training step and per validation, the input tensors (cloned) that
    ``hrc_viz.intent.training`` passed to ``batch_loss`` and ``validate``; both still run."""
    from hrc_viz.intent import training

    seen, checked = [], []
    real_loss, real_validate = training.batch_loss, training.validate

    def loss(model, cfg, xs, *rest):
        seen.append([x.clone() for x in xs])
        return real_loss(model, cfg, xs, *rest)

    def validate(model, cfg, xs, *rest):
        checked.append([x.clone() for x in xs])
        return real_validate(model, cfg, xs, *rest)

    monkeypatch.setattr(training, "batch_loss", loss)
    monkeypatch.setattr(training, "validate", validate)
    return seen, checked


@pytest.fixture
def streamed_against_batch():
    """``(gap, stream, ref)`` for ``(model, ckpt, traj)``: the largest difference between what
    streaming ``traj`` (its first sample missing) gives after each later sample and the batch
    outputs ``ref`` of the same prefixes; the stream."""
    import numpy as np
    import torch

    from hrc_viz.intent.prefixes import prefix_logits
    from hrc_viz.intent.streaming import StreamingPredictor

    def run(model, ckpt, traj):
        x = torch.from_numpy(ckpt["normalizer"].prepare(traj)[0])
        stream = StreamingPredictor(model, ckpt["model_config"], ckpt["normalizer"])
        stream.update(traj[0])
        with torch.no_grad():
            ref = torch.softmax(
                prefix_logits(model, [x], [(0, n) for n in range(1, len(x) + 1)]), 1
            ).numpy()
        got = np.array([stream.update(c) for c in traj[1:]])
        return float(np.abs(got - ref).max()), stream, ref

    return run
