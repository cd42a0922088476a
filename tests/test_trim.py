"""``data trim``: each recording cut to the hand's motion, the rests of a lab's trials cut off."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_data_cli import cli
from test_intent_cli import cli as intent

from hrc_viz.config import load_config
from hrc_viz.data.format import DatasetError, from_trajectories, load
from hrc_viz.data.synthetic import sensor_effects
from hrc_viz.data.trim import motion_span, noise_m, rest_note, rest_shares, summary, trim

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
    assert start <= first and end >= last  # and so is its slow start and end: all of the motion
    # no still sample kept beyond those 3, give or take the one that finding the start can miss
    assert first - 4 <= start and end <= last + 4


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


def camera(clean, rng):
    """What the project's camera model reports for ``clean``: 3 mm of noise per axis, depth
    outliers of 5-25 cm along the camera's rays in 1 % of the samples, a dropout in 3 of 10."""
    return sensor_effects(clean, load_config().synthetic, rng)


def test_a_cameras_noise_and_outliers_leave_little_rest_and_cut_no_motion():
    """40 reaches with 0.2-0.8 s of rest before and 0.1-0.5 s after, seen by the camera model: the
    rests are cut to within 3 samples of the 3 kept at the median, 6 in 9 reaches of 10, and at
    most one sample of the motion goes, never one 2 cm from both rests."""
    rng = np.random.default_rng(4)
    left_before, left_after = [], []
    for j in range(40):
        motion = reach(1.0 + 0.05 * j, end=(0.14 - 0.01 * j, 0.22, 0.03))
        clean, first, last = with_rests(
            motion, rng.uniform(0.2, 0.8), rng.uniform(0.1, 0.5), 0.0, rng
        )
        seen = camera(clean, rng)
        assert 0.002 < noise_m(seen) < 0.005  # the 3 mm read back from the data
        got = motion_span(seen)
        left_before.append(first - 3 - got[0])  # > 0: rest left in; < 0: a kept sample cut
        left_after.append(got[1] - (last + 3))
        away = np.minimum(
            np.linalg.norm(clean - clean[0], axis=1), np.linalg.norm(clean - clean[-1], axis=1)
        )
        moved = np.flatnonzero(away > 0.02)
        assert got[0] <= moved[0] - 3 and got[1] >= moved[-1] + 1 + 3
    for left in (np.array(left_before), np.array(left_after)):
        assert np.median(left) <= 3 and np.percentile(left, 90) <= 6 and left.min() >= -4, left


def test_a_rest_is_noted_and_a_reach_cut_at_its_motion_is_not():
    """0.4 s of rest before each reach and 0.2 s after under the camera model's noise is noted,
    and so are 0.25 s and 0.1 s with 1 mm of noise (under the camera's, 3-8 %, only sometimes);
    reaches cut at their motion are not, nor with the 3 samples of rest at each end that the
    cell's reaches have.  The rests read true to 0.05 s, and short by up to 0.12 s under a
    camera's noise, which hides a reach's first and last mm."""
    rng = np.random.default_rng(0)
    cases = [((0.4, 0.2), True), ((0.25, 0.1), True), ((0.0, 0.0), False), ((0.1, 0.1), False)]
    for (before_s, after_s), noted in cases:
        for noise in ("camera", 0.001):
            seen = [
                with_rests(
                    reach(1.2 + 0.1 * j),
                    before_s,
                    after_s,
                    0.0 if noise == "camera" else noise,
                    rng,
                )[0]
                for j in range(8)
            ]
            if noise == "camera":
                seen = [camera(traj, rng) for traj in seen]
            ds = from_trajectories(seen, [j % 4 for j in range(8)], ["a", "b", "c", "d"], RATE)
            if noise != "camera" or before_s != 0.25:
                assert (rest_note(ds, "x.npz") != "") == noted, (before_s, after_s, noise)
            before, after, _ = rest_shares(ds)
            short = 0.12 if noise == "camera" else 0.05
            assert -short < before - before_s < 0.05 and -short < after - after_s < 0.05


def test_synthetic_recordings_keep_their_motion_and_get_no_note():
    """The shipped demo recordings (3 samples at rest at each end, the camera model's noise) are
    not rests with a reach between: at most a sample or two is cut, and no note."""
    ds = load(ROOT / "assets" / "demo_recordings.npz")
    result = trim(ds)
    start, end = result.cut_start_s * ds.rate_hz, result.cut_end_s * ds.rate_hz
    assert np.median(start) <= 1 and np.median(end) <= 1 and max(start.max(), end.max()) <= 3
    assert 0.002 < np.median(result.noise_m) < 0.004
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
    assert (np.abs(cut - (1.0 - 6 / RATE)) <= 3 / RATE).all()  # the 1 s of rest less the 6 kept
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
