"""intent.train.workplace_shift: one person's reaches, trained on as if made elsewhere on the table."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from hrc_viz.config import default_config
from hrc_viz.data.format import from_trajectories
from hrc_viz.intent import checkpoint, training
from hrc_viz.intent.inputs import Normalizer
from hrc_viz.intent.training import shift_world, train, workplace_shift

ENDS = np.array([[0.30, 0.10, 0.0], [0.30, 0.0, 0.0], [0.30, -0.10, 0.0]])


def one_person(seed: int = 0, per_class: int = 8, subject: int = 0):
    """Minimum-jerk reaches of one person to three end points 10 cm apart."""
    rng = np.random.default_rng(seed)
    trajs, labels = [], []
    for k in range(3):
        for _ in range(per_class):
            u = np.linspace(0.0, 1.0, int(rng.integers(20, 30)))
            mj = 10 * u**3 - 15 * u**4 + 6 * u**5
            start = rng.normal(0.0, 0.01, 3)
            trajs.append(start + (ENDS[k] + rng.normal(0.0, 0.005, 3) - start) * mj[:, None])
            labels.append(k)
    subjects = [subject] * len(trajs)
    return from_trajectories(trajs, labels, ["a", "b", "c"], 30.0, subject=subjects)


def inputs(ds, mode):
    norm = Normalizer.fit(ds.trajectories(), mode)
    return norm, [torch.as_tensor(norm.prepare(t)[0]) for t in ds.trajectories()]


def offsets(moved, xs, norm):
    """Per trajectory, the metres by which each of the world channels moved (checked constant in time)."""
    c = norm.shiftable
    std = torch.as_tensor(norm.std[c : c + 3])
    out = []
    for m, x in zip(moved, xs):
        d = (m[:, c : c + 3] - x[:, c : c + 3]) * std
        torch.testing.assert_close(d, d[:1].expand_as(d), atol=1e-5, rtol=0)  # one offset per reach
        out.append(d[0].numpy())
    return np.array(out)


def test_the_shift_moves_only_the_world_positions_in_x_and_y_by_a_new_offset_each_time():
    norm, xs = inputs(one_person(), "start-velocity-world")
    world = norm.shiftable
    assert world == 6
    rng = np.random.default_rng(0)
    first, again = shift_world(xs, norm, 0.1, rng), shift_world(xs, norm, 0.1, rng)
    others = [c for c in range(norm.channels) if not world <= c < world + 3]
    for moved in (first, again):  # displacements and velocity (what the prior reads) stay
        assert all(torch.equal(m[:, others], x[:, others]) for m, x in zip(moved, xs))
    a, b = offsets(first, xs, norm), offsets(again, xs, norm)
    assert np.all(a[:, 2] == 0) and np.all(np.abs(a[:, :2]) <= 0.1 + 1e-6)  # z kept, within 10 cm
    assert np.abs(a[:, :2]).max() > 0.08 and np.std(a[:, 0]) > 0.04  # spread over the range
    assert len(np.unique(a[:, 0].round(6))) == len(xs)  # each reach its own place
    assert np.abs(a - b).max() > 0.05  # and another one the next epoch


def test_where_the_world_frame_is_what_the_rule_works_in_nothing_is_moved():
    ds = one_person()
    for mode in ("world", "velocity", "goals", "start", "start-velocity", "both"):
        norm = Normalizer.fit(ds.trajectories(), mode, ds.labels)
        moved, why = workplace_shift(0.1, norm, False, ds, ds)
        assert norm.shiftable is None and moved is None and why.startswith("not applied")
    norm = Normalizer.fit(ds.trajectories(), "start-velocity-world")
    assert workplace_shift(0.0, norm, False, ds, ds)[0] is None
    # validation: reaches of people in TRAIN are moved, other people's are kept as they are
    other = one_person(seed=1, subject=5)
    val = from_trajectories(
        ds.trajectories()[:3] + other.trajectories()[:2],
        np.r_[ds.labels[:3], other.labels[:2]],
        ["a", "b", "c"],
        30.0,
        subject=[0, 0, 0, 5, 5],
    )
    moved, why = workplace_shift(0.1, norm, False, ds, val)
    assert moved.tolist() == [True, True, True, False, False]
    assert "3 of 5 validation trajectories" in why and "not in TRAIN" in why
    unnamed = dataclasses.replace(val, subject=None)
    assert workplace_shift(0.1, norm, False, ds, unnamed)[0].all()


def config(mode: str, shift: float):
    icfg = default_config().intent
    return dataclasses.replace(
        icfg,
        normalisation=mode,
        model=dataclasses.replace(icfg.model, d_model=16),
        train=dataclasses.replace(icfg.train, workplace_shift=shift),
    )


def test_training_learns_from_moved_reaches_and_validates_on_moved_ones(
    tmp_path, training_spy, capsys
):
    ds = one_person()
    seen, checked = training_spy
    icfg = config("start-velocity-world", 0.1)
    t = icfg.train
    kept, val = training.hold_out(ds, t.val_fraction, t.seed, t.val_by)
    norm, xs = inputs(kept, "start-velocity-world")
    vxs = [torch.as_tensor(norm.prepare(t)[0]) for t in val.trajectories()]
    assert t.batch_size >= len(kept)  # one batch per epoch
    info = train(ds, None, "lstm-noprep", icfg, str(tmp_path / "m.pt"), epochs=2, patience=5,
                 progress=False)  # fmt: skip
    assert "workplace shift: world positions moved by up to 0.1 m" in capsys.readouterr().out
    assert info["workplace_shift"].startswith("world positions moved")
    assert len(seen) == 2 and len(checked) == 3  # two epochs; the rule alone is validated first

    def as_fed(batch):  # the batch holds the trajectories in a shuffled order: match them by length
        by_len = {}
        for j, x in enumerate(xs):
            by_len.setdefault(len(x), []).append(j)
        out = np.zeros((len(xs), 3))
        for x in batch:
            j = next(j for j in by_len[len(x)] if torch.equal(x[:, :6], xs[j][:, :6]))
            out[j] = offsets([x], [xs[j]], norm)[0]
        return out

    e1, e2 = as_fed(seen[0]), as_fed(seen[1])
    assert np.abs(e1[:, :2]).max() > 0.05 and np.abs(e1 - e2).max() > 0.05
    v = offsets(checked[0], vxs, norm)
    assert np.abs(v[:, :2]).max() > 0.02 and np.all(np.abs(v) <= 0.1 + 1e-6)
    np.testing.assert_array_equal(offsets(checked[2], vxs, norm), v)  # moved once, then kept


def test_the_shift_changes_the_model_only_where_it_applies(tmp_path, capsys):
    ds = one_person()

    def weights(mode, shift):
        out = str(tmp_path / f"{mode}-{shift}.pt")
        train(ds, None, "lstm-noprep", config(mode, shift), out, epochs=1, progress=False)
        return checkpoint.load(out)[0].state_dict()

    def same(a, b):
        return all(torch.equal(v, b[k]) for k, v in a.items())

    assert same(weights("velocity", 0.0), weights("velocity", 0.1))
    assert "not applied: velocity inputs work in the world frame" in capsys.readouterr().out
    assert not same(weights("start-velocity-world", 0.0), weights("start-velocity-world", 0.1))


def test_the_cli_sets_the_shift_and_refuses_a_negative_one(tmp_path, capsys):
    from hrc_viz.intent.__main__ import main

    one_person().save(tmp_path / "one.npz")
    (tmp_path / "small.yaml").write_text("intent: {model: {d_model: 16}}\n")
    args = ["--config", str(tmp_path / "small.yaml"), "train", "--data", str(tmp_path / "one.npz"),
            "--arch", "lstm-noprep", "--epochs", "1"]  # fmt: skip
    assert main(args + ["--out", str(tmp_path / "on.pt"), "--workplace-shift", "0.1"]) == 0
    out = capsys.readouterr().out
    assert "normalisation auto: start-velocity-world" in out
    assert "workplace shift: world positions moved by up to 0.1 m" in out
    assert main(args + ["--out", str(tmp_path / "off.pt"), "--workplace-shift", "0"]) == 0
    assert checkpoint.load(tmp_path / "off.pt")[1]["train"]["workplace_shift"].startswith("off")
    with pytest.raises(SystemExit):
        main(args + ["--out", str(tmp_path / "bad.pt"), "--workplace-shift", "-0.1"])
    assert "--workplace-shift: must be 0 to 1 m (0: none), got -0.1" in capsys.readouterr().err
