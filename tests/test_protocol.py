"""Splits, DMP augmentation and the generate command: sizes, no leakage, provenance, determinism, difficulty."""

from __future__ import annotations

import dataclasses
import hashlib
import json

import numpy as np
import pytest

from hrc_viz.config import default_config
from hrc_viz.data.augment import AugmentStats, encode, grow, running_median, training_stats
from hrc_viz.data.format import load
from hrc_viz.data.generate import generate
from hrc_viz.data.reference import NearestMeanPrefix, accuracy_at
from hrc_viz.data.splits import make_splits
from hrc_viz.data.synthetic import generate_recordings
from hrc_viz.workcell import Workcell


def test_paper_splits_are_disjoint_and_test_sets_do_not_overlap():
    splits = make_splits(215, 5, 43, 43, seed=0)
    tests = []
    for train, val, test in splits:
        assert (len(train), len(val), len(test)) == (129, 43, 43)
        assert not set(train) & set(val) and not set(train) & set(test) and not set(val) & set(test)
        assert len(set(train) | set(val) | set(test)) == 215
        tests.append(set(test))
    assert all(not a & b for i, a in enumerate(tests) for b in tests[i + 1 :])
    assert set().union(*tests) == set(range(215))


def test_split_errors():
    with pytest.raises(ValueError, match="need 250 recordings"):
        make_splits(215, 5, 43, 50, seed=0)


@pytest.fixture(scope="module")
def protocol(tmp_path_factory, small_cfg):
    out = tmp_path_factory.mktemp("gen")
    report = generate(small_cfg, out, seed=3, progress=False)
    return small_cfg, out, report


def test_generate_writes_every_file_with_the_configured_sizes(protocol):
    cfg, out, report = protocol
    assert (out / "recordings.npz").is_file() and (
        out / "recordings_xy.png"
    ).stat().st_size > 10_000
    assert len(load(out / "recordings.npz")) == cfg.synthetic.n_recordings
    for i in range(1, cfg.splits.n_splits + 1):
        for name, size in (
            ("train", cfg.augment.train),
            ("val", cfg.augment.val),
            ("test", cfg.augment.test),
        ):
            ds = load(out / f"split_{i}" / f"{name}.npz")
            assert len(ds) == size
            assert ds.augmented.sum() == size - len(np.unique(ds.recording_id))
    assert len(report["accuracy_at_mean"]) == 10
    assert json.loads((out / "reference.json").read_text())["seed"] == 3


def test_no_augmented_test_trajectory_derives_from_a_training_recording(protocol):
    cfg, out, _ = protocol
    test_ids = []
    for i in range(1, cfg.splits.n_splits + 1):
        ids = {
            name: set(load(out / f"split_{i}" / f"{name}.npz").recording_id)
            for name in ("train", "val", "test")
        }
        assert (
            not ids["test"] & ids["train"]
            and not ids["test"] & ids["val"]
            and not ids["val"] & ids["train"]
        )
        test_ids.append(ids["test"])
    assert all(not a & b for j, a in enumerate(test_ids) for b in test_ids[j + 1 :])


def test_copies_keep_label_subject_and_land_at_their_slot(protocol):
    cfg, out, _ = protocol
    cell = Workcell.from_config(cfg.workcell)
    recordings = load(out / "recordings.npz")
    train = load(out / "split_1" / "train.npz")
    copies = np.flatnonzero(train.augmented)
    np.testing.assert_array_equal(
        train.labels[copies], recordings.labels[train.recording_id[copies]]
    )
    np.testing.assert_array_equal(
        train.subject[copies], recordings.subject[train.recording_id[copies]]
    )
    ends = [cell.nearest_slot(np.nanmean(train.trajectory(j)[-3:], axis=0)) for j in copies]
    assert np.mean(np.array(ends) == train.labels[copies]) > 0.95
    # A copy differs from its source (perturbed), but not wildly: within 10 cm at the end.
    for j in copies[:20]:
        src = recordings.trajectory(train.recording_id[j])
        gap = np.linalg.norm(np.nanmean(train.trajectory(j)[-3:], 0) - np.nanmean(src[-3:], 0))
        assert 1e-4 < gap < 0.1


def test_generate_is_byte_identical_for_the_same_seed(protocol, tmp_path):
    cfg, out, _ = protocol
    generate(cfg, tmp_path, seed=3, progress=False)
    files = sorted(p.relative_to(out) for p in out.rglob("*") if p.is_file())
    for rel in files:
        assert (
            hashlib.sha256((out / rel).read_bytes()).digest()
            == hashlib.sha256((tmp_path / rel).read_bytes()).digest()
        ), rel


def test_augmentation_noise_scale_comes_from_training_statistics(small_cfg):
    cell = Workcell.from_config(small_cfg.workcell)
    recordings = generate_recordings(cell, small_cfg.synthetic, 30.0, seed=0)
    enc = [encode(t, 30.0, 5, small_cfg.dmp) for t in recordings.trajectories()]
    stats = training_stats(enc, recordings.labels, 4)
    quiet = AugmentStats(stats.y0_std * 0, stats.g_std * 0, 0.0, stats.tau_range)
    sub = recordings.subset(range(10))
    spread = []
    for s in (stats, quiet):
        grown = grow(sub, enc[:10], 50, s, small_cfg.augment, np.random.default_rng(0))
        starts = np.array([np.nanmean(grown.trajectory(j)[:2], 0) for j in range(10, 50)])
        spread.append(np.linalg.norm(starts.std(axis=0)))
    assert spread[1] < spread[0]  # zero training spread -> copies start where their sources start


def test_running_median_removes_a_spike():
    t = np.zeros((9, 3))
    t[4] = 0.2
    assert np.abs(running_median(t, 5)).max() == 0.0


def test_reference_difficulty_matches_the_calibration():
    """The shipped generator, full protocol: about 35-50 % at 40 % of the motion, >= 90 % at the end."""
    cfg = default_config()
    cell = Workcell.from_config(cfg.workcell)
    recordings = generate_recordings(cell, cfg.synthetic, cfg.camera.rate_hz, seed=0)
    curves = []
    for train, _, test in make_splits(len(recordings), 5, 43, 43, seed=0):
        model = NearestMeanPrefix().fit(recordings.subset(train))
        curves.append(accuracy_at(model, recordings.subset(test)))
    mean = np.mean(curves, axis=0)
    assert 0.35 <= mean[3] <= 0.50
    assert mean[9] >= 0.90
    assert mean[0] < 0.35  # little to go on at the start


def bowed_reach(start, goal, lift: float, n: int = 45) -> np.ndarray:
    """A minimum-jerk reach from ``start`` to ``goal`` (m) that rises ``lift`` m above the chord."""
    s = np.linspace(0.0, 1.0, n)
    s = 10 * s**3 - 15 * s**4 + 6 * s**5
    path = np.asarray(start) + (np.asarray(goal) - np.asarray(start)) * s[:, None]
    path[:, 2] += lift * np.sin(np.pi * s)
    return path


def lift_of(traj: np.ndarray) -> float:
    """How far the path rises above the straight line between its ends, m."""
    chord = traj[0, 2] + (traj[-1, 2] - traj[0, 2]) * np.linspace(0.0, 1.0, len(traj))
    return float(np.max(traj[:, 2] - chord))


def test_shape_mix_blends_in_another_persons_path_and_zero_keeps_the_papers_copies(small_cfg):
    import dataclasses

    from hrc_viz.data.format import from_trajectories

    # two people reach the same two slots: person 0 lifts the hand 15 cm, person 1 not at all
    goals = [np.array([0.5, 0.2, 0.0]), np.array([0.5, -0.2, 0.0])]
    trajs, labels, subjects = [], [], []
    for person, lift in ((0, 0.15), (1, 0.0)):
        for slot, goal in enumerate(goals):
            for k in range(3):
                trajs.append(bowed_reach([0.0, 0.01 * k, 0.0], goal, lift))
                labels.append(slot)
                subjects.append(person)
    ds = from_trajectories(
        trajs, labels, ["a", "b"], 30.0, subject=subjects, recording_id=np.arange(len(trajs))
    )
    enc = [encode(t, 30.0, 1, small_cfg.dmp) for t in ds.trajectories()]
    stats = training_stats(enc, ds.labels, 2)
    quiet = AugmentStats(stats.y0_std * 0, stats.g_std * 0, 0.0, stats.tau_range)
    lifts = {}
    for mix in (0.0, 1.0):
        cfg = dataclasses.replace(small_cfg.augment, noise_std=0.0, shape_mix=mix)
        grown = grow(ds, enc, 12 + 120, quiet, cfg, np.random.default_rng(0))
        copies = np.flatnonzero(grown.augmented)
        lifts[mix] = {
            p: np.array([lift_of(grown.trajectory(j)) for j in copies if grown.subject[j] == p])
            for p in (0, 1)
        }
    # the paper's copies keep their source's shape
    assert np.allclose(lifts[0.0][0], 0.15, atol=0.01) and np.allclose(
        lifts[0.0][1], 0.0, atol=0.01
    )
    # mixed copies spread between the two people's shapes, and name their source's person still
    for person in (0, 1):
        got = lifts[1.0][person]
        assert got.min() > -0.01 and got.max() < 0.16
        assert np.ptp(got) > 0.08, (person, got)


def test_the_paper_copies_overlay_turns_only_the_shape_mixing_off():
    from pathlib import Path

    from hrc_viz.config import load_config

    shipped = load_config()
    paper = load_config(Path(__file__).resolve().parents[1] / "assets" / "paper_copies.yaml")
    assert shipped.augment.shape_mix == 1.0 and paper.augment.shape_mix == 0.0
    assert dataclasses.replace(paper.augment, shape_mix=1.0) == shipped.augment
    assert paper.synthetic == shipped.synthetic and paper.intent == shipped.intent
