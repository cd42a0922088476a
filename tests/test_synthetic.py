"""The synthetic worker: timing, shape, coarse-to-fine divergence, subjects, sensor effects, determinism."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from hrc_viz.config import default_config
from hrc_viz.data.synthetic import clean_reach, draw_subjects, generate_recordings
from hrc_viz.onset import OnsetDetector, detect_segments
from hrc_viz.workcell import Workcell

RATE = 30.0


@pytest.fixture(scope="module")
def cell():
    return Workcell.from_config(default_config().workcell)


@pytest.fixture(scope="module")
def recordings(cell):
    return generate_recordings(cell, default_config().synthetic, RATE, seed=0)


def clean_set(cell, n_per_slot=40, seed=1):
    cfg = default_config().synthetic
    rng = np.random.default_rng(seed)
    subjects = draw_subjects(cfg, rng)
    return [
        (k, clean_reach(cell, cfg, subjects[i % len(subjects)], k, RATE, rng))
        for k in range(cell.n_slots)
        for i in range(n_per_slot)
    ]


def test_paper_sized_balanced_set_with_subjects(recordings):
    assert len(recordings) == 215
    assert sorted(np.bincount(recordings.labels).tolist()) == [53, 54, 54, 54]
    assert len(np.unique(recordings.subject)) == 8
    assert recordings.rate_hz == RATE
    np.testing.assert_array_equal(recordings.recording_id, np.arange(215))


def test_durations_within_limits(recordings):
    cfg = default_config().synthetic
    motion = (recordings.lengths - 2 * cfg.rest_samples - 1) / RATE
    assert (
        motion.min() >= cfg.duration_limits[0] - 1 / RATE
        and motion.max() <= cfg.duration_limits[1] + 1 / RATE
    )
    assert motion.std() > 0.2  # subjects differ in speed


def test_reaches_start_in_the_start_area_end_at_the_slot_and_are_lifted(cell):
    for k, reach in clean_set(cell, 10):
        assert cell.start_area.contains(reach[0])
        assert cell.goal_area.contains(reach[-1])
        assert np.linalg.norm(reach[-1, :2] - cell.slot_positions[k, :2]) < 0.02
        assert reach[len(reach) // 2, 2] > max(reach[0, 2], reach[-1, 2]) + 0.04


def test_speed_profile_is_bell_shaped(cell):
    _, reach = clean_set(cell, 1)[0]
    speed = np.linalg.norm(np.diff(reach, axis=0), axis=1)
    moving = speed[3:-3]
    peak = np.argmax(moving)
    assert 0.2 * len(moving) < peak < 0.6 * len(moving)
    assert moving[0] < 0.2 * moving[peak] and moving[-1] < 0.2 * moving[peak]


def test_slots_separate_late_not_early(cell):
    """Between-slot spread over within-slot spread, at 30 % and at 90 % of the reach (clean paths)."""
    reaches = clean_set(cell, 40)

    def separation(fraction: float) -> float:
        points = {k: [] for k in range(cell.n_slots)}
        for k, r in reaches:
            points[k].append(r[int(round(fraction * (len(r) - 1)))])
        means = np.array([np.mean(points[k], axis=0) for k in points])
        within = np.mean([np.linalg.norm(np.std(points[k], axis=0)) for k in points])
        return float(np.linalg.norm(np.std(means, axis=0)) / within)

    early, late = separation(0.3), separation(0.9)
    assert early < 0.5 < 2.0 < late


def test_onset_and_cessation_are_found_in_clean_reaches(cell):
    detector = OnsetDetector.from_config(cell, default_config().onset)
    found = [len(detect_segments(r, detector)) for _, r in clean_set(cell, 10)]
    assert found == [1] * len(found)


def test_sensor_effects_present(recordings):
    p = recordings.positions
    missing = np.isnan(p[:, 0])
    assert 0 < missing.mean() < 0.03
    # Depth outliers: jumps far above the noise level, along the camera ray.
    steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
    assert np.nanmax(steps) > 0.05
    # Gaussian noise of a few mm: the resting samples at a recording's start are not identical.
    first = recordings.trajectory(0)[:3]
    spread = np.linalg.norm(np.std(first, axis=0))
    assert 1e-3 < spread < 1e-2


def test_same_seed_same_bytes_other_seed_differs(cell, tmp_path):
    cfg = default_config().synthetic
    for name, seed in (("a", 5), ("b", 5), ("c", 6)):
        generate_recordings(cell, cfg, RATE, seed).save(tmp_path / f"{name}.npz")
    digest = {n: hashlib.sha256((tmp_path / f"{n}.npz").read_bytes()).hexdigest() for n in "abc"}
    assert digest["a"] == digest["b"] != digest["c"]
