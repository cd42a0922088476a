"""``data trim``: each recording cut to the hand's motion, the rests of a lab's trials cut off."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_data_cli import cli
from test_intent_cli import cli as intent

from hrc_viz.data.format import DatasetError, from_trajectories, load
from hrc_viz.data.trim import motion_span, rest_note, summary, trim

ROOT = Path(__file__).resolve().parent.parent
RATE = 30.0


def reach(seconds=1.5, start=(-0.3, -0.25, 0.08), end=(0.14, 0.22, 0.03)):
    """A smooth (minimum-jerk) reach from start to end."""
    tau = np.linspace(0, 1, int(seconds * RATE) + 1)[:, None]
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    return np.asarray(start) + s * (np.asarray(end) - np.asarray(start))


def with_rests(motion, before_s, after_s, noise_m, rng):
    pre = np.repeat(motion[:1], int(before_s * RATE), 0)
    post = np.repeat(motion[-1:], int(after_s * RATE), 0)
    out = np.concatenate([pre, motion, post])
    return out + rng.normal(0, noise_m, out.shape), len(pre), len(pre) + len(motion)


def test_the_rests_are_cut_and_no_motion_is_lost():
    """0.5 s and 0.3 s of a still hand with 1 mm of sensor noise around a 1.5 s reach."""
    rng = np.random.default_rng(0)
    motion = reach()
    traj, first, last = with_rests(motion, 0.5, 0.3, 0.001, rng)
    start, end = motion_span(traj)
    away = np.minimum(
        np.linalg.norm(motion - motion[0], axis=1), np.linalg.norm(motion - motion[-1], axis=1)
    )
    moved = np.flatnonzero(away > 0.01) + first  # 1 cm from both rests: surely motion
    assert start <= moved[0] - 3 and end >= moved[-1] + 1 + 3  # kept, with 3 samples either side
    assert start >= first - 3 and end <= last + 3  # no still sample kept beyond those 3
    # what else is cut is the reach's slow start and end: the first and last tenth of its time
    assert start <= first + 0.1 * len(motion) and end >= last - 0.1 * len(motion)


def test_a_hesitation_mid_reach_is_kept():
    """A hand that stops halfway for 0.4 s has not ended its reach there."""
    half = reach(0.8, end=(-0.08, -0.015, 0.055))
    rest = np.repeat(half[-1:], int(0.4 * RATE), 0)
    second = reach(0.8, start=tuple(half[-1]))
    motion = np.concatenate([half, rest, second[1:]])
    traj, first, last = with_rests(motion, 0.5, 0.5, 0.0005, np.random.default_rng(1))
    start, end = motion_span(traj)
    assert first - 3 <= start <= first + 4 and last - 4 <= end <= last + 3
    pause = first + len(half) + np.arange(len(rest))
    assert start < pause[0] and end > pause[-1] + 10  # the pause, and the half after it, stay


def test_synthetic_recordings_lose_a_sample_at_most_at_the_median():
    """The shipped demo recordings start 3 samples before onset and end 3 after cessation."""
    ds = load(ROOT / "assets" / "demo_recordings.npz")
    result = trim(ds)
    cut = ds.lengths - result.dataset.lengths
    assert np.median(result.cut_start_s) == 0 and np.median(result.cut_end_s) == 0
    assert np.median(cut) <= 1 and cut.max() <= 5 and (cut / ds.lengths).max() < 0.1
    assert rest_note(ds, "demo.npz") == ""


def test_people_labels_ids_and_copies_are_kept_and_a_still_trajectory_stays_whole():
    rng = np.random.default_rng(2)
    moved, _, _ = with_rests(reach(), 0.6, 0.6, 0.001, rng)
    still = np.repeat([[0.1, 0.1, 0.1]], 40, 0) + rng.normal(0, 0.002, (40, 3))
    gappy, _, _ = with_rests(reach(), 0.6, 0.2, 0.001, rng)
    gappy[2:8] = np.nan  # missing samples in the rest
    ds = from_trajectories(
        [moved, still, gappy],
        [1, 0, 1],
        ["a", "b"],
        RATE,
        subject=[4, 5, 6],
        recording_id=[10, 11, 12],
        augmented=[False, False, True],
    )
    result = trim(ds)
    out = result.dataset
    assert out.labels.tolist() == [1, 0, 1] and out.subject.tolist() == [4, 5, 6]
    assert out.recording_id.tolist() == [10, 11, 12] and out.augmented.tolist() == [0, 0, 1]
    assert result.still.tolist() == [False, True, False]
    np.testing.assert_array_equal(out.trajectory(1), ds.trajectory(1).astype(np.float32))
    assert out.lengths[0] < ds.lengths[0] - 25 and out.lengths[2] < ds.lengths[2] - 15
    line = summary("x.npz", result)
    assert "3 trajectories cut to their motion" in line
    assert "1 end less than 2 cm from where they began" in line and "[1]" in line
    assert rest_note(ds, "x.npz").startswith("note: the hand rests still for a median")
    assert rest_note(out, "y.npz") == ""  # trimmed, it rests no more


@pytest.mark.parametrize("share, keep, message", [(0.0, 3, "share must be"), (0.01, -1, "keep")])
def test_bad_settings_are_refused(share, keep, message):
    ds = from_trajectories([reach()], [0], ["a"], RATE)
    with pytest.raises(DatasetError, match=message):
        trim(ds, share, keep)


def test_import_says_the_reaches_rest_and_trim_cuts_them(tmp_path):
    """A lab's export: trials from a start to a stop signal; import and info say so; trim cuts them."""
    rng = np.random.default_rng(3)
    lines = ["trajectory,t,x,y,z,label,subject"]
    for j in range(8):
        traj, _, _ = with_rests(reach(1.2 + 0.1 * j), 0.6, 0.4, 0.001, rng)
        lines += [
            f"{j},{i / RATE:.4f},{x:.4f},{y:.4f},{z:.4f},slot_{1 + j % 4},{j // 4}"
            for i, (x, y, z) in enumerate(traj)
        ]
    (tmp_path / "lab.csv").write_text("\n".join(lines) + "\n")
    raw, trimmed = tmp_path / "raw.npz", tmp_path / "trimmed.npz"
    names = "slot_1,slot_2,slot_3,slot_4"  # the shipped models' classes, for evaluate below
    proc = cli("import-csv", str(tmp_path / "lab.csv"), "--out", str(raw), "--class-names", names)
    assert proc.returncode == 0, proc.stderr
    assert "note: the hand rests still for a median" in proc.stdout
    assert f"data trim {raw} --out TRIMMED.npz" in proc.stdout
    proc = cli("trim", str(raw), "--out", str(trimmed))
    assert proc.returncode == 0, proc.stderr
    assert "8 trajectories cut to their motion" in proc.stdout
    before, after = load(raw), load(trimmed)
    cut = (before.lengths - after.lengths) / RATE
    assert ((cut > 1.0 - 6 / RATE) & (cut < 1.4)).all()  # the 1 s of rest less the 6 kept samples,
    # and the reach's slow start and end (each a tenth of its time, at most 0.19 s)
    assert after.subject.tolist() == before.subject.tolist()
    proc = cli("info", str(trimmed), str(raw))
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.count("note: the hand rests still") == 1  # of raw, not of trimmed
    assert f"data trim {raw} --out" in proc.stdout
    proc = cli("trim", str(raw), "--out", str(raw))
    assert proc.returncode != 0 and "--out must be another file than IN" in proc.stderr
    for data, rests in ((raw, True), (trimmed, False)):  # evaluate's figures: say what they are of
        proc = intent(
            "evaluate",
            "--model",
            "models/lstm.pt",
            "--data",
            str(data),
            "--json",
            str(tmp_path / "e.json"),
        )
        assert proc.returncode == 0, proc.stderr
        assert ("accuracy at 40 % is then 40 % of a trajectory" in proc.stdout) == rests
    proc = intent(
        "compare",
        "--data",
        str(trimmed),
        "--test",
        str(raw),
        "--out",
        str(tmp_path / "cmp"),
        "--archs",
        "end-point",
    )
    assert proc.returncode == 0, proc.stderr
    assert f"data trim {raw} --out" in proc.stdout  # compare's table is of the test file's rests
