"""Online adaptation of the streaming LSTM's output layer, and early stopping on held-out people."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from hrc_viz.config import default_config
from hrc_viz.data.format import from_trajectories
from hrc_viz.intent.inputs import Normalizer
from hrc_viz.intent.models import ModelConfig, build_model
from hrc_viz.intent.streaming import StreamingPredictor
from hrc_viz.intent.training import held_out_what, hold_out

ACFG = default_config().intent.adapt


def predictor(arch: str = "lstm-noprep", **extra) -> StreamingPredictor:
    torch.manual_seed(0)
    cfg = ModelConfig(arch=arch, n_classes=4, d_model=32, **extra)
    rng = np.random.default_rng(0)
    norm = Normalizer.fit([rng.normal(0, 0.1, (20, 3)) for _ in range(4)], "world")
    return StreamingPredictor(build_model(cfg).eval(), cfg, norm)


def reach(k: int, rng, n: int = 25) -> np.ndarray:
    goal = np.array([0.4, 0.1 * (k - 1.5), 0.0])
    s = np.linspace(0, 1, n)[:, None]
    return s * goal + rng.normal(0, 0.005, (n, 3))


def stream(p: StreamingPredictor, traj) -> np.ndarray:
    p.reset()
    return np.array([p.update(c) for c in traj])


@pytest.mark.parametrize("extra", [{}, {"prep_mode": "causal"}])
def test_adapting_without_a_reach_changes_nothing_and_disabling_restores(extra):
    arch = "lstm" if extra else "lstm-noprep"
    rng = np.random.default_rng(1)
    traj = reach(2, rng)
    p = predictor(arch, **extra)
    plain = stream(p, traj)
    assert p.enable_adaptation(ACFG)
    assert np.allclose(stream(p, traj), plain, atol=1e-6)  # the adapter starts as the trained layer
    assert p.learn(3)
    assert not np.allclose(stream(p, traj), plain, atol=1e-4)
    p.disable_adaptation()
    assert np.allclose(stream(p, traj), plain, atol=1e-6)


def test_learning_a_workers_reaches_moves_p_towards_their_slots_and_wrong_labels_do_not():
    rng = np.random.default_rng(2)
    train = [(k, reach(k, rng)) for k in (0, 1, 2, 3) * 5]
    test = [(k, reach(k, rng)) for k in (0, 1, 2, 3) * 3]

    def accuracy(p) -> float:
        return float(np.mean([np.argmax(stream(p, t)[-1]) == k for k, t in test]))

    p = predictor()
    before = accuracy(p)  # an untrained network: about chance
    p.enable_adaptation(ACFG)
    for k, t in train:
        stream(p, t)
        p.learn(k)
    adapted = accuracy(p)
    wrong = predictor()
    wrong.enable_adaptation(ACFG)
    for k, t in train:  # a deliberately wrong teacher: every reach labelled as the next slot
        stream(wrong, t)
        wrong.learn((k + 1) % 4)
    assert adapted >= 0.9 and adapted > before + 0.3, (before, adapted)
    assert accuracy(wrong) <= 0.25


def test_a_transformer_says_it_cannot_adapt():
    assert not predictor("transformer").enable_adaptation(ACFG)


def test_the_supervisor_teaches_the_model_each_placed_reach_when_switched_on():
    from pathlib import Path

    from hrc_viz.data import load
    from hrc_viz.supervisor import run
    from hrc_viz.supervisor.events import EventKind
    from hrc_viz.supervisor.replay import replay_session

    root = Path(__file__).resolve().parent.parent
    demo = load(root / "assets" / "demo_recordings.npz")
    cfg = default_config()
    on = dataclasses.replace(
        cfg, intent=dataclasses.replace(cfg.intent, adapt=dataclasses.replace(ACFG, enabled=True))
    )
    for config, expect in ((cfg, False), (on, True)):
        model = StreamingPredictor.from_checkpoint(root / "models" / "lstm.pt", 4)
        sup, source = replay_session(config, demo, range(6), model)
        run(sup, source, duration=1e9)
        placed = [
            e
            for e in sup.events
            if e.kind is EventKind.HUMAN_PLACE or (e.kind is EventKind.CONFLICT and e.by == "human")
        ]
        reaches = 0 if model.adapter is None else model.adapter.reaches
        assert sup.adapting is expect
        assert reaches == (len(placed) if expect else 0)
        assert (reaches > 0) is expect


def five_people(n: int = 50):
    """``n`` random trajectories of four classes, 10 by each person in turn."""
    rng = np.random.default_rng(3)
    trajs = [rng.normal(0, 1, (10, 3)) for _ in range(50)][:n]
    subject = np.repeat(np.arange(5), 10)[:n]
    return from_trajectories(trajs, np.arange(n) % 4, list("abcd"), 30.0, subject=subject)


def test_early_stopping_holds_out_whole_people():
    ds = five_people()
    train, val = hold_out(ds, 0.2, seed=0, by="subject")
    assert set(train.subject) & set(val.subject) == set()  # no person on both sides
    assert len(val) >= 10 and len(set(train.subject)) >= 2
    train, val = hold_out(ds, 0.2, seed=0, by="random")
    assert set(train.subject) & set(val.subject)  # a random share mixes people: what subject avoids
    two = five_people(20)
    train, val = hold_out(two, 0.2, seed=0, by="subject")  # 2 people: random share instead
    assert set(train.subject) & set(val.subject)


def test_a_share_too_small_to_hold_out_says_what_would_do():
    """8 reaches, 2 per class, by 2 people: 20 % of each class rounds to none; the message names
    --val and the share that would hold one out (which then does), and one reach per class
    names what is missing."""
    small = five_people(8)
    with pytest.raises(ValueError, match=r"20% of each class's 2-2 rounds to none\. Give a "
                       r"validation file \(--val VAL\.npz.*val_fraction of at least 0\.26"):  # fmt: skip
        hold_out(small, 0.2, seed=0, by="subject")
    train, val = hold_out(small, 0.26, seed=0, by="subject")  # (0.25 * 2 = 0.5 rounds to 0)
    assert len(val) == 4 and len(train) == 4  # one of each class on each side
    one = five_people(4)
    with pytest.raises(ValueError, match=r"each class needs 2 trajectories or more"):
        hold_out(one, 0.2, seed=0, by="random")


def test_train_says_what_early_stopping_holds_out():
    """People held out by name; a random share with the reason (a user's CSV without subjects)."""
    ds = five_people()
    _, val = hold_out(ds, 0.2, seed=0, by="subject")
    people = ", ".join(str(s) for s in sorted(set(val.subject.tolist())))
    said = held_out_what(val, "subject", 5)
    assert said == f"{len(val)} trajectories of held-out people (subject {people})"
    nobody = dataclasses.replace(ds, subject=None)
    _, val = hold_out(nobody, 0.2, seed=0, by="subject")
    said = held_out_what(val, "subject", 0)
    assert said.startswith(f"a random {len(val)} trajectories") and "subject column" in said
    assert "from 3 on" in held_out_what(val, "subject", 2)
    assert "val_by: random" in held_out_what(val, "random", 5)
