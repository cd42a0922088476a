"""intent.train.time_warp: training reaches replayed slower or faster, as a person of another pace makes them."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from hrc_viz.config import default_config
from hrc_viz.data.format import from_trajectories
from hrc_viz.intent import checkpoint, training
from hrc_viz.intent.training import train, warp_time

TARGETS = np.array([[0.25, 0.20, 0.05], [0.40, 0.0, 0.05], [0.25, -0.20, 0.05]])


def reaches(seed: int = 0, per_class: int = 8):
    """One person's reaches to three targets: a cosine speed profile with a lift, 15-35 samples."""
    rng = np.random.default_rng(seed)
    trajs = []
    for k in np.repeat(np.arange(3), per_class):
        u = 0.5 - 0.5 * np.cos(np.pi * np.linspace(0.0, 1.0, int(rng.integers(15, 35))))
        path = TARGETS[k] + rng.normal(0.0, 0.004, 3)
        lift = np.array([0.0, 0.0, 0.06]) * np.sin(np.pi * u)[:, None]
        trajs.append(path * u[:, None] + lift)
    labels = np.repeat(np.arange(3), per_class)
    return from_trajectories(trajs, labels, ["a", "b", "c"], 30.0, subject=[0] * len(trajs))


def on_polyline(points: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Distance of each of ``points`` to the piecewise-linear path through ``f``'s samples."""
    a, b = f[:-1], f[1:]
    ab = b - a
    t = np.clip(((points[:, None] - a) * ab).sum(-1) / np.maximum((ab**2).sum(-1), 1e-18), 0, 1)
    nearest = a + t[..., None] * ab
    return np.linalg.norm(points[:, None] - nearest, axis=-1).min(axis=1)


def test_a_warped_reach_keeps_its_start_end_and_path_and_takes_a_new_pace():
    filled = reaches().trajectories()
    rng = np.random.default_rng(0)
    warped = warp_time(filled, 2.5, rng)
    ratios = np.array([len(w) / len(f) for w, f in zip(warped, filled)])
    assert np.all(ratios >= 1 / 2.5 - 1 / len(filled[0])) and np.all(ratios <= 2.5 + 0.05)
    assert ratios.min() < 0.7 and ratios.max() > 1.5  # slower and faster ones, not one pace
    for w, f in zip(warped, filled):
        np.testing.assert_allclose(w[0], f[0], atol=1e-12)
        np.testing.assert_allclose(w[-1], f[-1], atol=1e-12)
        assert on_polyline(w, f).max() < 1e-9  # on the recorded path
    again = warp_time(filled, 2.5, rng)
    assert [len(w) for w in again] != [len(w) for w in warped]  # a new factor each time
    same = warp_time(filled, 1.0, rng)
    assert all(np.array_equal(w, f) for w, f in zip(same, filled))


def test_a_warp_below_one_is_refused():
    with pytest.raises(ValueError, match="time warp factor must be at least 1"):
        warp_time([np.zeros((5, 3))], 0.5, np.random.default_rng(0))


def small(warp: float):
    """A 16-unit network on ``start-velocity-world`` inputs, trained with ``time_warp: warp``."""
    icfg = default_config().intent
    t = dataclasses.replace(icfg.train, time_warp=warp)
    m = dataclasses.replace(icfg.model, d_model=16)
    return dataclasses.replace(icfg, normalisation="start-velocity-world", model=m, train=t)


def test_training_learns_from_warped_reaches_and_validates_on_recorded_ones(
    tmp_path, training_spy, capsys
):
    ds = reaches()
    fed, checked = training_spy
    icfg = small(2.5)
    t = icfg.train
    kept, val = training.hold_out(ds, t.val_fraction, t.seed, t.val_by)
    assert t.batch_size >= len(kept)  # one batch per epoch
    info = train(ds, None, "lstm-noprep", icfg, str(tmp_path / "m.pt"), epochs=2, patience=5,
                 progress=False)  # fmt: skip
    assert "time warp: each training reach replayed up to 2.5x slower or faster" in (
        capsys.readouterr().out
    )
    assert info["time_warp"].startswith("up to 2.5x")
    recorded = sorted(int(n) for n in kept.lengths)
    seen = [sorted(len(x) for x in step) for step in fed]
    assert len(seen) == 2 and seen[0] != recorded and seen[1] != seen[0]
    assert sum(seen[0]) != sum(recorded)
    vlen = sorted(int(n) for n in val.lengths)
    for epoch in checked:  # validation: the recorded reaches, every epoch
        assert sorted(len(x) for x in epoch) == vlen
        assert all(torch.equal(a, b) for a, b in zip(epoch, checked[0]))


def test_without_a_warp_training_sees_the_recorded_reaches(tmp_path, training_spy):
    ds = reaches()
    fed, _ = training_spy
    icfg = small(1.0)
    kept, _ = training.hold_out(ds, icfg.train.val_fraction, icfg.train.seed, icfg.train.val_by)
    info = train(ds, None, "lstm-noprep", icfg, str(tmp_path / "m.pt"), epochs=2, patience=5,
                 progress=False)  # fmt: skip
    assert info["time_warp"].startswith("off")
    assert [sorted(len(x) for x in step) for step in fed] == [
        sorted(int(n) for n in kept.lengths)
    ] * 2


def test_the_cli_sets_the_warp_and_refuses_one_below_one(tmp_path, capsys):
    from hrc_viz.intent.__main__ import main

    reaches().save(tmp_path / "one.npz")
    (tmp_path / "small.yaml").write_text("intent: {model: {d_model: 16}}\n")
    args = ["--config", str(tmp_path / "small.yaml"), "train", "--data", str(tmp_path / "one.npz"),
            "--arch", "lstm-noprep", "--epochs", "1"]  # fmt: skip
    assert main(args + ["--out", str(tmp_path / "on.pt"), "--time-warp", "2"]) == 0
    out = capsys.readouterr().out
    assert "time warp: each training reach replayed up to 2x" in out
    assert "holds one person's reaches" not in out  # the user has chosen
    assert checkpoint.load(tmp_path / "on.pt")[1]["train"]["time_warp"].startswith("up to 2x")
    assert main(args + ["--out", str(tmp_path / "off.pt"), "--time-warp", "1"]) == 0
    assert checkpoint.load(tmp_path / "off.pt")[1]["train"]["time_warp"].startswith("off")
    # one person and neither option: train says how to find out whether either applies
    assert (
        f"`python -m hrc_viz.data info {tmp_path / 'one.npz'} NEW.npz`" in capsys.readouterr().out
    )
    two = reaches(per_class=4)
    two = dataclasses.replace(two, subject=np.arange(len(two)) % 2)
    two.save(tmp_path / "two.npz")
    args[args.index(str(tmp_path / "one.npz"))] = str(tmp_path / "two.npz")
    assert main(args + ["--out", str(tmp_path / "two.pt")]) == 0
    assert "holds one person's reaches" not in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(args + ["--out", str(tmp_path / "bad.pt"), "--time-warp", "0.5"])
    assert "--time-warp: must be 1 to 10 (1: none), got 0.5" in capsys.readouterr().err
