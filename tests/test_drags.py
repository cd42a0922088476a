"""Scripted mouse drags of the web app's hand (``hrc_viz/data/drags.py``, ``python -m hrc_viz.data drags``)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hrc_viz.config import load_config
from hrc_viz.data import load
from hrc_viz.data.drags import (
    BOWS,
    DURATIONS,
    JITTER_M,
    PROFILES,
    REST_BEFORE,
    mouse_drags,
    progress,
)

ROOT = Path(__file__).resolve().parent.parent
CFG = load_config()
RATE = CFG.camera.rate_hz


@pytest.fixture(scope="module")
def drags():
    return mouse_drags(CFG.workcell, RATE, seed=0)


def test_each_drag_rests_at_the_hands_start_then_slides_at_its_height_into_its_slot(drags):
    start = np.array(CFG.workcell.start_area.center)
    goal = CFG.workcell.goal_area
    low = np.array(goal.center) - np.array(goal.size) / 2
    high = np.array(goal.center) + np.array(goal.size) / 2
    per_slot = len(DURATIONS) * len(PROFILES) * len(BOWS)
    assert len(drags) == len(CFG.workcell.slots) * per_slot
    assert np.bincount(drags.labels).tolist() == [per_slot] * len(CFG.workcell.slots)
    assert [str(c) for c in drags.class_names] == [s.name for s in CFG.workcell.slots]
    rest = int(round(REST_BEFORE * RATE))
    for j in range(len(drags)):
        path = drags.trajectory(j)
        slot = np.array(CFG.workcell.slots[drags.labels[j]].position)
        # dragged over the table at the hand's height (the file holds float32)
        np.testing.assert_allclose(path[:, 2], start[2], rtol=0, atol=1e-6)
        assert np.all(np.linalg.norm(path[:rest, :2] - start[:2], axis=1) < 5 * JITTER_M)
        assert np.all(path[:rest] == path[0])  # at rest: the same sample
        assert np.linalg.norm(path[-1, :2] - slot[:2]) < 5 * JITTER_M
        assert np.all((path[-1] >= low) & (path[-1] <= high))  # the app sees cessation there


def test_the_durations_and_the_sideways_bows_are_those_named(drags):
    start = np.array(CFG.workcell.start_area.center)
    j = 0
    for slot in CFG.workcell.slots:
        way = np.array(slot.position[:2]) - start[:2]
        left = np.array([-way[1], way[0]]) / np.linalg.norm(way)
        for duration in DURATIONS:
            for _profile in PROFILES:
                for bow in BOWS:
                    path = drags.trajectory(j)[:, :2] - start[:2]
                    moving = np.flatnonzero(np.any(np.diff(path, axis=0) != 0.0, axis=1))
                    span = (moving[-1] - moving[0] + 1) / RATE  # the rests repeat one sample
                    assert span == pytest.approx(duration), (j, span)
                    side = path @ left  # signed distance from the straight line
                    assert abs(side[np.argmax(np.abs(side))] - bow) < 5 * JITTER_M, j
                    j += 1


@pytest.mark.parametrize("profile", PROFILES)
def test_progress_goes_from_0_to_1_and_never_back(profile):
    u = progress(profile, 61, 2.0)
    assert u[0] == 0.0 and u[-1] == pytest.approx(1.0) and np.all(np.diff(u) >= 0.0)
    speed = np.diff(u)
    middle = speed[20:40]
    if profile == "constant":  # flat between the ramps
        assert np.ptp(middle) < 1e-9 * middle.max()
    else:  # minimum jerk peaks at mid-path at 1.875 times the mean speed
        assert speed.max() * 60 == pytest.approx(1.875, abs=0.01)


def test_a_bad_profile_or_rate_is_refused():
    with pytest.raises(ValueError, match="profile must be one of"):
        progress("jerky", 10, 1.0)
    with pytest.raises(ValueError, match="rate_hz must be > 0"):
        mouse_drags(CFG.workcell, 0.0)


def test_the_cli_writes_the_same_drags_for_a_seed_and_other_jitter_for_another(tmp_path, drags):
    def run(name, seed):
        out = tmp_path / name
        proc = subprocess.run(
            [sys.executable, "-m", "hrc_viz.data", "drags", "--out", str(out), "--seed", str(seed)],
            cwd=ROOT,
            capture_output=True,
            text=True,
        )
        assert proc.returncode == 0, proc.stderr
        assert f"{out}: {len(drags)} trajectories" in proc.stdout
        return load(out)

    same, other = run("a.npz", 0), run("b.npz", 1)
    np.testing.assert_array_equal(same.positions, drags.positions)
    np.testing.assert_array_equal(same.labels, drags.labels)
    assert not np.array_equal(other.positions, drags.positions)
    assert np.abs(other.positions - drags.positions).max() < 10 * JITTER_M
