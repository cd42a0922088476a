"""``data trim``: each recording cut to the hand's motion, the rests of a lab's trials cut off."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import notes_besides_start, run_cli
from test_data_cli import cli
from test_intent_cli import cli as intent

from hrc_viz.config import load_config
from hrc_viz.data.format import DatasetError, from_trajectories, load
from hrc_viz.data.synthetic import sensor_effects
from hrc_viz.data.trim import (
    comes_back,
    farthest_end,
    motion_span,
    noise_m,
    notes,
    outings,
    rest_note,
    rest_shares,
    return_note,
    several_note,
    start_note,
    start_speeds,
    summary,
    trim,
)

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


def cuts_of(length_m, seconds, rate, noise, rng):
    """One straight minimum-jerk reach at ``rate`` with 0.5 s of rest before and after, cut four
    ways: with the 3 samples of rest the cell and ``trim`` keep, at the motion's first instant,
    where its speed first passes 5 % of its peak (a lab's threshold), and 3 samples before it
    is 6 cm from its start (the cell's onset without the rest look-back: 5-8 cm in)."""
    tau = np.arange(int(round(seconds * rate)) + 1) / (seconds * rate)
    path = np.array([-0.3, -0.25, 0.08]) + (10 * tau**3 - 15 * tau**4 + 6 * tau**5)[:, None] * (
        np.array([length_m, 0.2 * length_m, -0.05]) / np.linalg.norm([1, 0.2, -0.05 / length_m])
    )
    rest = int(0.5 * rate)
    whole = np.concatenate([np.repeat(path[:1], rest, 0), path, np.repeat(path[-1:], rest, 0)])
    whole = whole + rng.normal(0, noise, whole.shape)
    speed = np.linalg.norm(np.diff(path, axis=0), axis=1)
    fast = rest + int(np.flatnonzero(speed > 0.05 * speed.max())[0])
    away = rest + int(np.flatnonzero(np.linalg.norm(path - path[0], axis=1) > 0.06)[0])
    return {
        "from the rest": whole[rest - 3 :],
        "from the first instant": whole[rest:],
        "at 5 % of the peak speed": whole[fast:],
        "at onset, 6 cm in": whole[away - 3 :],
    }


def test_reaches_cut_in_mid_motion_are_noted_and_reaches_from_rest_are_not():
    """Reaches of 0.15-0.5 m taking 0.6-2 s, at 30, 60 and 100 Hz, with 0, 1 and 3 mm of noise
    per axis: cut in mid-motion, as the cell cut them before the rest look-back, they get the note
    (at a median 50 % of their peak speed or more); cut from the rest, at the motion's first
    instant or at a lab's 5 % speed threshold, they do not (under 25 %)."""
    rng = np.random.default_rng(0)
    for rate in (30.0, 60.0, 100.0):
        for noise in (0.0, 0.001, 0.003):
            cases = [cuts_of(0.15 + 0.05 * j, 0.6 + 0.2 * j, rate, noise, rng) for j in range(8)]
            for how in cases[0]:
                ds = from_trajectories([c[how] for c in cases], [j % 4 for j in range(8)],
                                       ["a", "b", "c", "d"], rate)  # fmt: skip
                share = float(np.nanmedian(start_speeds(ds)))
                moving = how == "at onset, 6 cm in"
                assert (share >= 0.5) if moving else (share < 0.25), (rate, noise, how, share)
                assert (start_note(ds, "x.npz") != "") == moving, (rate, noise, how, share)


def test_the_cells_own_cut_without_the_look_back_is_noted_and_with_it_is_not():
    """The demo recordings, given 10 samples more of rest at each end, cut into reaches by the
    cell's onset detector: from onset (``rest_lookback: 0``) they begin in mid-motion and are
    noted; from the rest (the shipped config) they are not, and neither are the files."""
    from hrc_viz.onset import OnsetDetector, labelled_reaches
    from hrc_viz.workcell import Workcell

    cfg = load_config(ROOT / "config.yaml")
    cell = Workcell.from_config(cfg.workcell)
    ds = load(ROOT / "assets" / "demo_recordings.npz")
    assert cfg.onset.rest_lookback > 0 and start_note(ds, "demo.npz") == ""
    for lookback, noted in ((0.0, True), (cfg.onset.rest_lookback, False)):
        reaches, labels = [], []
        for j in range(len(ds)):
            traj = ds.trajectory(j)
            ends = traj[np.isfinite(traj[:, 0])][[0, -1]]
            padded = np.concatenate([np.repeat(ends[:1], 10, 0), traj, np.repeat(ends[1:], 10, 0)])
            detector = OnsetDetector.from_config(cell, cfg.onset, rate_hz=ds.rate_hz)
            detector.lookback = lookback
            for start, end, slot in labelled_reaches(padded, detector, cell):
                reaches.append(padded[start:end])
                labels.append(slot)
        assert len(reaches) == len(ds)
        cut = from_trajectories(reaches, labels, ds.class_names, ds.rate_hz)
        note = start_note(cut, "cut.npz")
        assert (note != "") == noted, np.nanmedian(start_speeds(cut))
        assert notes(cut, "cut.npz") == ([note] if noted else [])
        assert "note: cut.npz's reaches begin with the hand already moving" in note or not noted


def test_info_train_and_evaluate_say_a_file_begins_in_mid_motion(tmp_path):
    """The note where a user meets the file: ``info``, ``train`` (before it fits), ``evaluate``,
    and ``loso`` and ``compare`` of the file they train on (after their table)."""
    rng = np.random.default_rng(1)
    cases = [cuts_of(0.3 + 0.02 * j, 1.0 + 0.1 * j, RATE, 0.001, rng) for j in range(8)]
    for how, noted in (("at onset, 6 cm in", True), ("from the rest", False)):
        path = tmp_path / f"{noted}.npz"
        from_trajectories([c[how] for c in cases], [j % 4 for j in range(8)],
                          ["slot_1", "slot_2", "slot_3", "slot_4"], RATE,
                          subject=[j // 4 for j in range(8)]).save(path)  # fmt: skip
        said = f"note: {path}'s reaches begin with the hand already moving"
        proc = cli("info", str(path))
        assert proc.returncode == 0, proc.stderr
        assert (said in proc.stdout) == noted, proc.stdout
        model = tmp_path / f"{noted}.pt"
        proc = intent("train", "--data", str(path), "--arch", "end-point", "--out", str(model))
        assert proc.returncode == 0, proc.stderr
        assert (said in proc.stdout) == noted, proc.stdout
        assert not noted or proc.stdout.index(said) < proc.stdout.index("wrote")
        proc = intent("evaluate", "--model", str(model), "--data", str(path),
                      "--json", str(tmp_path / "e.json"))  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        assert (said in proc.stdout) == noted, proc.stdout
        for command in (
            ["loso", "--data", str(path), "--augment", "0", "--arch"],
            ["compare", "--data", str(path), "--test", str(path), "--archs"],
        ):
            out = tmp_path / f"{command[0]}_{noted}"
            proc = intent(*command, "end-point", "--out", str(out))
            assert proc.returncode == 0, proc.stderr
            assert proc.stdout.count(said) == noted, proc.stdout  # once, if --test is --data


def marked_model(tmp_path, median, name="marked.pt"):
    """models/lstm.pt as if its training reaches had begun at a median ``median`` of their peak
    speed (its checkpoint, made before that was kept, does not say)."""
    import torch

    ckpt = torch.load(ROOT / "models" / "lstm.pt", weights_only=False, map_location="cpu")
    assert "reach_start" not in ckpt["train"]
    ckpt["train"]["reach_start"] = {"median_share_of_peak_speed": median}
    path = tmp_path / name
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save(ckpt, path)
    return path


def test_a_model_keeps_how_its_reaches_began_and_evaluate_says_it_learnt_mid_motion(tmp_path):
    """``train`` keeps in the checkpoint how its training reaches began; ``evaluate`` of a model
    that learnt from reaches cut in mid-motion says so, on any file (the cell gives it reaches
    from the rest), and of one that learnt from the rest does not."""
    import torch

    rng = np.random.default_rng(2)
    cases = [cuts_of(0.3 + 0.01 * j, 1.0 + 0.05 * j, RATE, 0.001, rng) for j in range(20)]
    models = {}
    for how, noted in (("at onset, 6 cm in", True), ("from the rest", False)):
        path = tmp_path / f"{noted}.npz"
        from_trajectories([c[how] for c in cases], [j % 4 for j in range(20)],
                          ["slot_1", "slot_2", "slot_3", "slot_4"], RATE).save(path)  # fmt: skip
        model = models[noted] = tmp_path / f"{noted}.pt"
        proc = intent("train", "--data", str(path), "--arch", "lstm-noprep", "--normalisation",
                      "start", "--out", str(model), "--epochs", "1")  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        kept = torch.load(model, weights_only=False)["train"]["reach_start"]
        share = kept["median_share_of_peak_speed"]
        assert (share >= 0.5) if noted else (share < 0.25), share
        assert kept["window_s"] == 0.1
    said = "learnt from reaches that begin with the hand already moving"
    for trained, data in ((True, False), (False, True)):
        proc = intent("evaluate", "--model", str(models[trained]), "--data",
                      str(tmp_path / f"{data}.npz"), "--json", str(tmp_path / "e.json"))  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        assert (f"note: {models[trained]} {said}" in proc.stdout) == trained, proc.stdout
        assert (f"{tmp_path / f'{data}.npz'}'s reaches begin" in proc.stdout) == data


def test_the_app_and_the_benchmark_say_a_model_learnt_from_reaches_begun_mid_motion(tmp_path):
    """Where a model drives the cell: the app (headless, and so at the start of every mode) and
    ``supervisor benchmark`` say so of a model that learnt from reaches begun in mid-motion, not
    of one that learnt from the rest, nor where the cell too begins reaches at onset
    (``onset: {rest_lookback: 0}``), nor of the shipped models, whose checkpoints do not say."""

    def command(*args):
        proc = run_cli(*args)  # in this process: each command here would start torch anew
        assert proc.returncode == 0, proc.stderr
        return proc.stdout

    at_onset = tmp_path / "onset.yaml"
    at_onset.write_text("onset: {rest_lookback: 0}\n")
    said = "learnt from reaches that begin with the hand already moving"
    for median, config, noted in ((0.64, None, True), (0.08, None, False),
                                  (0.64, at_onset, False), (None, None, False)):  # fmt: skip
        model = marked_model(tmp_path / f"{median}_{noted}", median, "lstm.pt")
        if median is None:
            model = ROOT / "models" / "lstm.pt"
        overlay = ["--config", str(config)] if config else []
        out = command("app.py", *overlay, "--headless", "--model", str(model), "--trajectory", "0")
        assert (f"note: {model} {said} (over their first 0.1 s at a median 64 %" in out) == noted
        assert "slot" in out  # it ran the reach
        if median is None or not noted and config is None:
            continue  # the benchmark reads the same record: once noted, once not (at onset)
        out = command("hrc_viz.supervisor", *overlay, "benchmark", "--test",
                      str(ROOT / "assets" / "demo_recordings.npz"), "--models", "lstm",
                      "--models-dir", str(model.parent), "--policies", "paper", "--workers",
                      "avoiding", "--conflicts", "free", "--seeds", "1", "--duration", "3",
                      "--out", str(tmp_path / "runs"))  # fmt: skip
        assert (f"note: {model} {said}" in out) == noted, out
        assert out.index("wrote") > out.find(said)  # before the cells run


def test_model_start_note_speaks_from_the_threshold_and_not_where_the_cell_cuts_at_onset():
    from hrc_viz.data.trim import START_NOTE, model_start_note, trained_start

    assert model_start_note(START_NOTE, "m.pt", 3.0).startswith("note: m.pt learnt from reaches")
    assert "median 30 %" in model_start_note(START_NOTE, "m.pt", 3.0)
    assert model_start_note(START_NOTE - 0.01, "m.pt", 3.0) == ""
    assert model_start_note(0.9, "m.pt", 0.0) == ""  # the cell too begins a reach at onset
    assert model_start_note(None, "m.pt", 3.0) == ""  # a checkpoint that does not say
    assert trained_start({"train": {"reach_start": {"median_share_of_peak_speed": 0.4}}}) == 0.4
    assert trained_start({"train": {}}) is None and trained_start({}) is None


def test_the_record_reads_the_recordings_and_not_their_dmp_copies():
    """A DMP copy begins from a standstill wherever its recording began, so copies of reaches cut
    in mid-motion read about half of what the recordings do (0.32 against 0.61 here): the
    checkpoint's record and the file's note leave them out."""
    from hrc_viz.data.augment import augment_dataset
    from hrc_viz.data.trim import start_median, start_record

    cfg = load_config(ROOT / "config.yaml")
    rng = np.random.default_rng(2)
    cases = [cuts_of(0.3 + 0.01 * j, 1.0 + 0.05 * j, RATE, 0.001, rng) for j in range(20)]
    ds = from_trajectories([c["at onset, 6 cm in"] for c in cases], [j % 4 for j in range(20)],
                           ["a", "b", "c", "d"], RATE)  # fmt: skip
    grown = augment_dataset(ds, 200, cfg.augment, cfg.dmp, np.random.default_rng(0), None)
    assert grown.augmented.sum() == 180
    copies = start_median(grown.subset(np.flatnonzero(grown.augmented)))
    record = start_record(grown)
    assert copies < 0.4 <= 0.5 <= record["median_share_of_peak_speed"], (copies, record)
    assert record["trajectories"] == 20
    assert record == start_record(ds)  # the recordings alone, as before they were augmented
    assert "a median 61 % of its peak" in start_note(grown, "grown.npz")


def out_and_back(back: float, rng, noise_m=0.001, seconds=1.2):
    """0.4 s of rest, a reach, 0.3 s at the target, then ``back`` of the way back to the start
    and 0.3 s of rest there: a trial recorded until the hand has returned (or part of the way)."""
    out = reach(seconds)
    home = reach(seconds, start=out[-1], end=out[-1] + back * (out[0] - out[-1]))
    hold = np.repeat(out[-1:], int(0.3 * RATE), 0)
    traj, first, _ = with_rests(np.concatenate([out, hold, home]), 0.4, 0.3, noise_m, rng)
    return traj, first, first + len(out)  # where the reach began and arrived


def test_a_return_after_the_target_is_measured_and_noted_and_a_plain_reach_is_not():
    rng = np.random.default_rng(4)
    for back in (1.0, 0.5, 0.25):
        traj, _, _ = out_and_back(back, rng)
        assert comes_back(traj) == pytest.approx(back, abs=0.02)
    plain, _, _ = with_rests(reach(), 0.4, 0.3, 0.001, rng)
    assert comes_back(plain) < 0.01 and comes_back(np.repeat(plain[:1], 20, 0)) is None
    trajs = [out_and_back(0.5, rng)[0] for _ in range(4)] + [plain] * 12
    labels = [0, 1, 2, 3] * 4
    for returned, noted in ((4, True), (3, False)):  # the note from a quarter of the recordings
        ds = from_trajectories(
            trajs[4 - returned :], labels[4 - returned :], ["a", "b", "c", "d"], RATE
        )
        note = return_note(ds, "lab.npz")
        assert bool(note) == noted, (returned, note)
    said = notes(from_trajectories(trajs, labels, ["a", "b", "c", "d"], RATE), "lab.npz")
    assert said[-1].startswith("note: in 4 of 16 recordings the hand comes back a median 50 %")
    # the shipped demo recordings and generate's reaches end at their slot: no note
    assert return_note(load(ROOT / "assets" / "demo_recordings.npz"), "demo.npz") == ""


def test_a_recording_of_several_reaches_is_noted_and_one_reach_however_it_hesitates_is_not():
    """Three reaches there and back in one recording count 3 and are noted, naming the
    recording; a reach, with its return or not, and one that falls back a quarter of the way
    mid-reach, count 1 (as every recording of generate's populations and the demo's do)."""
    rng = np.random.default_rng(6)
    trip, _, _ = out_and_back(1.0, rng)
    three = np.concatenate([trip, trip, trip])
    plain, _, _ = with_rests(reach(), 0.4, 0.3, 0.001, rng)
    out = reach(0.8, end=(0.0, 0.0, 0.06))  # 60 % of the way, back to 30 %, then on
    start, end = np.array(reach()[0]), np.array(reach()[-1])
    back = reach(0.4, start=out[-1], end=start + 0.3 * (end - start))
    on = reach(1.0, start=back[-1], end=end)
    hesitant, _, _ = with_rests(np.concatenate([out, back, on]), 0.4, 0.3, 0.001, rng)
    assert [outings(t) for t in (three, trip, plain, hesitant)] == [3, 1, 1, 1]
    assert outings(np.repeat(plain[:1], 20, 0)) == 0
    ds = from_trajectories([plain, three, trip], [0, 1, 2], ["a", "b", "c"], RATE)
    assert several_note(ds, "lab.npz").startswith(
        "note: 1 of 3 recordings of lab.npz hold several reaches (the hand goes out and comes "
        "back to where it began up to 3 times; recordings 1, counted from 0)"
    )
    assert several_note(load(ROOT / "assets" / "demo_recordings.npz"), "demo.npz") == ""


def test_trim_to_farthest_ends_each_recording_where_the_hand_arrived_and_trim_alone_cannot():
    rng = np.random.default_rng(5)
    for back, noise in ((1.0, 0.001), (0.5, 0.003)):
        traj, began, arrived = out_and_back(back, rng, noise)
        # where the return leaves the target: after the 0.3 s there, its first few mm in the band
        assert 0 <= farthest_end(traj) - (arrived + 9) <= 5, (back, farthest_end(traj), arrived)
        ds = from_trajectories([traj], [0], ["a"], RATE)
        cut = trim(ds, to_farthest=True)
        kept = cut.dataset.trajectory(0)
        assert np.linalg.norm(kept[-1] - traj[arrived - 1]) < 0.03  # ends at the target
        assert abs(cut.cut_start_s[0] * RATE - (began - 3)) <= 4  # and the rest before is cut
        assert cut.cut_end_s[0] * RATE == len(traj) - (cut.cut_start_s[0] * RATE + len(kept))
        plain = trim(ds)  # without it: the whole return is kept, or (back home) nothing is cut
        back_kept = np.linalg.norm(plain.dataset.trajectory(0)[-1] - traj[arrived - 1])
        assert back_kept > 0.2, back
    plain, _, last = with_rests(reach(), 0.4, 0.3, 0.001, rng)  # no return: as trim alone cuts it
    ds = from_trajectories([plain], [0], ["a"], RATE)
    assert (
        abs(
            len(trim(ds, to_farthest=True).dataset.trajectory(0))
            - len(trim(ds).dataset.trajectory(0))
        )
        <= 4
    )


def test_import_notes_a_return_and_trim_to_farthest_mends_it(tmp_path):
    rng = np.random.default_rng(6)
    lines = ["trajectory,t,x,y,z,label"]
    for j in range(8):
        traj, _, _ = out_and_back(1.0, rng)
        lines += [f"{j},{i / RATE:.4f},{x:.4f},{y:.4f},{z:.4f},slot_{1 + j % 4}"
                  for i, (x, y, z) in enumerate(traj)]  # fmt: skip
    (tmp_path / "lab.csv").write_text("\n".join(lines) + "\n")
    raw, cut = tmp_path / "raw.npz", tmp_path / "cut.npz"
    proc = cli("import-csv", str(tmp_path / "lab.csv"), "--out", str(raw))
    assert proc.returncode == 0, proc.stderr
    assert "in 8 of 8 recordings the hand comes back a median 100 % of the way" in proc.stdout
    assert f"data trim {raw} --out TRIMMED.npz --to-farthest" in proc.stdout
    proc = cli("trim", str(raw), "--out", str(cut), "--to-farthest")
    assert proc.returncode == 0, proc.stderr
    assert "comes back" not in proc.stdout and "rests still" not in proc.stdout  # the info after
    assert (load(cut).lengths < load(raw).lengths * 0.5).all()


def session(reaches, rng, noise_m=0.001):
    """Reaches recorded as one session: 0.5 s of rest, then each out to its target, 0.3 s
    there, back to where it began, on to where the next begins and 0.5 s of rest there; and
    where in it each reach begins and ends."""
    parts, spans = [np.repeat(reaches[0][:1], int(0.5 * RATE), 0)], []
    for k, r in enumerate(reaches):
        at = sum(len(p) for p in parts)
        spans.append((at, at + len(r)))
        hold = np.repeat(r[-1:], int(0.3 * RATE), 0)
        home = r[0] if k + 1 == len(reaches) else reaches[k + 1][0]
        step = reach(0.4, start=r[0], end=home)
        parts += [r, hold, r[::-1], step, np.repeat(step[-1:], int(0.5 * RATE), 0)]
    traj = np.concatenate(parts)
    return traj + rng.normal(0, noise_m, traj.shape), spans


def where_in(traj, piece):
    """Where ``piece`` (float32, as a dataset holds it) begins in ``traj``."""
    return [i for i in range(len(traj) - 2) if np.allclose(traj[i : i + 3], piece[:3], atol=1e-6)]


def test_split_cuts_a_session_into_its_reaches_and_labels_them_by_where_they_end():
    """The demo's 12 reaches, by person (3 sessions of 4 slots), recorded as one session each:
    every reach is cut back out where it lies in the session, as trim cuts it alone, and
    --label-by the demo file names each one's slot, though the session was labelled 0."""
    from hrc_viz.data.trim import label_by_end, split

    demo = load(ROOT / "assets" / "demo_recordings.npz")
    rng = np.random.default_rng(7)
    order = [np.flatnonzero(demo.labels == c) for c in range(demo.n_classes)]
    runs = [[order[c][k] for c in (2, 0, 3, 1)] for k in range(3)]
    made = [session([demo.trajectory(j) for j in run], rng) for run in runs]
    trajs = [traj for traj, _ in made]
    ds = from_trajectories(trajs, [0, 0, 0], demo.class_names, demo.rate_hz, subject=[5, 6, 7])
    assert [outings(t) for t in trajs] == [4, 4, 4]
    cut = split(ds)
    assert cut.source.tolist() == [0] * 4 + [1] * 4 + [2] * 4 and cut.short.tolist() == [0] * 3
    out = cut.trimmed.dataset
    assert out.subject.tolist() == [5] * 4 + [6] * 4 + [7] * 4
    assert out.recording_id is None and out.labels.tolist() == [0] * 12  # each its own recording
    for k in range(12):
        traj, spans = made[k // 4]
        piece = out.trajectory(k)
        at = where_in(traj, piece)
        assert len(at) == 1, k  # a piece is a run of its session's own samples ...
        start, end = spans[k % 4]
        # ... and it is the reach as trim --to-farthest cuts it from its trial alone: its 0.5 s
        # of rest before, the reach, and all after it up to the next rest
        trial = traj[start - int(0.5 * RATE) : spans[k % 4 + 1][0] if k % 4 < 3 else len(traj)]
        alone = trim(from_trajectories([trial], [0], ["a"], RATE), to_farthest=True).dataset
        first = start - int(0.5 * RATE) + where_in(trial, alone.trajectory(0))[0]
        # (to 3 samples: where trim leaves a rest whole, the piece's rest began 3 samples late)
        assert abs(at[0] - first) <= 3 and abs(len(piece) - alone.lengths[0]) <= 3, k
        # all of the reach (the demo's reaches begin and end with 3 samples of rest), and none
        # of the one before or after
        lo, hi = start - int(0.5 * RATE), start + len(trial) - int(0.5 * RATE)
        assert lo <= at[0] <= start + 3 and end - 3 <= at[0] + len(piece) <= hi, k
        # nor the way back after the hold, but for its first, slow samples trim keeps (3)
        assert at[0] + len(piece) <= end + int(0.3 * RATE) + 3, k
    labelled = label_by_end(out, demo)
    assert labelled.dataset.labels.tolist() == demo.labels[np.concatenate(runs)].tolist()
    assert labelled.distance.max() < labelled.spacing / 2  # so not noted as guesses
    # a recording of one reach is one piece, cut as trim --to-farthest cuts it
    one = split(demo)
    assert one.source.tolist() == list(range(12))
    same = trim(demo, to_farthest=True).dataset
    assert np.array_equal(one.trimmed.dataset.positions, same.positions, equal_nan=True)


def test_split_holds_under_the_camera_model_with_short_rests_and_a_false_start(tmp_path):
    """Two sessions of five reaches each to five targets 8-50 cm apart (0.15-0.8 s of rest
    between them, one false start to a quarter of the way and back), seen by the camera model:
    each is cut into its five reaches, the false start is counted and stays in the reach before,
    and ``trim --split --label-by`` labels every reach from single trials of the targets."""
    from hrc_viz.data.trim import label_by_end, label_summary

    rng = np.random.default_rng(8)
    home = np.array([-0.3, -0.25, 0.08])
    targets = home + np.array(
        [[0.45, 0.45, -0.05], [0.5, 0.0, 0.0], [0.05, 0.5, 0.0], [0.3, 0.3, 0.1], [0.45, 0.3, 0.0]]
    )
    orders = [[0, 1, 2, 3, 4], [3, 0, 4, 2, 1]]
    sessions = []
    for s, order in enumerate(orders):
        parts = [np.repeat(home[None], int(0.6 * RATE), 0)]
        for k, c in enumerate(order):
            out = reach(1.0 + 0.1 * k, start=home, end=targets[c])
            rest = np.repeat(home[None], int([0.15, 0.8, 0.3, 0.5, 0.4][k] * RATE), 0)
            parts += [out, np.repeat(out[-1:], 6, 0), out[::-1], rest]
            if s == 1 and k == 2:  # a false start: a quarter of the way out, and back
                false = reach(0.5, start=home, end=home + 0.25 * (targets[c] - home))
                parts += [false, false[::-1], rest]
        sessions.append(camera(np.concatenate(parts), rng))
    trials = [
        camera(with_rests(reach(1.2, start=home, end=t), 0.4, 0.3, 0.0, rng)[0], rng)
        for t in targets
    ]
    names = [f"T{c + 1}" for c in range(5)]
    from_trajectories(trials, range(5), names, RATE).save(tmp_path / "targets.npz")
    from_trajectories(sessions, [0, 0], ["?"], RATE, subject=[1, 2]).save(tmp_path / "s.npz")
    proc = cli("trim", str(tmp_path / "s.npz"), "--out", str(tmp_path / "r.npz"), "--split")
    assert proc.returncode == 0, proc.stderr
    assert f"{tmp_path / 's.npz'}: 2 recordings cut into 10 reaches (5, 5)" in proc.stdout
    assert "note: in recordings [1] (counted from 0) the hand left its start once" in proc.stdout
    cut = load(tmp_path / "r.npz")
    assert cut.labels.tolist() == [0] * 10 and cut.subject.tolist() == [1] * 5 + [2] * 5
    for k, c in enumerate(orders[0] + orders[1]):  # each piece ends at its target ...
        piece = cut.trajectory(k)
        piece = piece[np.isfinite(piece[:, 0])]
        assert np.linalg.norm(np.median(piece[-3:], 0) - targets[c]) < 0.03, k
        assert np.linalg.norm(np.median(piece[:3], 0) - home) < 0.03, k  # ... from home
    proc = cli(
        "trim", str(tmp_path / "s.npz"), "--out", str(tmp_path / "l.npz"), "--split",
        "--label-by", str(tmp_path / "targets.npz"),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "each reach labelled with the class of" in proc.stdout and "guesses" not in proc.stdout
    assert "farthest reach or to a target of the reference: not cut as a reach (a false start)" in (
        proc.stdout
    )
    labelled = load(tmp_path / "l.npz")
    assert labelled.labels.tolist() == orders[0] + orders[1]
    assert labelled.class_names.tolist() == names
    # a reach that stopped short of its target is noted as a guess; a reference in another
    # unit (mm), where every label would be one, is refused and nothing written
    short = labelled.trajectory(3)[: labelled.lengths[3] // 2]
    ds = from_trajectories([*labelled.trajectories()[:3], short], [0] * 4, ["?"], RATE)
    guessed = label_by_end(ds, load(tmp_path / "targets.npz"))
    assert "note: 1 reach (trajectories [3]) ends over half that spacing" in label_summary(
        "targets.npz", guessed
    )
    from_trajectories([t * 1000 for t in trials], range(5), names, RATE).save(tmp_path / "mm.npz")
    proc = cli(
        "trim", str(tmp_path / "s.npz"), "--out", str(tmp_path / "g.npz"), "--split",
        "--label-by", str(tmp_path / "mm.npz"),
    )  # fmt: skip
    assert proc.returncode != 0 and "is the reference in the same frame and unit" in proc.stderr
    assert not (tmp_path / "g.npz").exists()
    proc = cli("trim", str(tmp_path / "s.npz"), "--out", str(tmp_path / "x.npz"),
               "--label-by", str(tmp_path / "targets.npz"))  # fmt: skip
    assert proc.returncode != 0 and "give --split too" in proc.stderr


def test_a_c3d_session_over_a_minute_is_read_with_longest_noted_and_split_by_the_cli(tmp_path):
    """A 70 s C3D session of 14 reaches to 4 targets (in mm, at 30 Hz): refused as one reach
    by default, read with --longest, noted as several reaches with the command that cuts it,
    then cut into its 14 reaches, each labelled with its target by --label-by."""
    from c3d_writer import write_c3d

    rng = np.random.default_rng(9)
    home = np.array([0.6, 1.1, 0.9])  # a lab's frame: the origin a metre away
    targets = home + np.array(
        [[0.4, 0.2, 0.0], [0.4, -0.2, 0.0], [0.3, 0.0, 0.2], [0.5, 0.0, -0.1]]
    )
    order = [0, 1, 2, 3, 2, 0, 3, 1, 1, 2, 0, 3, 3, 0]
    reaches = [reach(1.2, start=home + rng.normal(0, 0.01, 3), end=targets[c]) for c in order]
    traj, _ = session(reaches, rng)
    traj = np.concatenate([traj, np.repeat(traj[-1:], int(70 * RATE) - len(traj), 0)])
    write_c3d(tmp_path / "P02_session.c3d", 1000 * traj[:, None], ["P02:RFIN"], rate=RATE)
    args = ["--out", str(tmp_path / "s.npz"), "--rate", "30"]
    args += ["--name-pattern", r"P(?P<subject>[0-9]+)_(?P<label>session)", "--marker", "RFIN"]
    proc = cli("import-c3d", str(tmp_path / "P02_session.c3d"), *args)
    assert proc.returncode == 2 and "A session recorded whole is read with --longest" in proc.stderr
    proc = cli("import-c3d", str(tmp_path / "P02_session.c3d"), *args, "--longest", "120")
    assert proc.returncode == 0, proc.stderr
    assert "hold several reaches (the hand goes out and comes back to where it began up to 14 " in (
        proc.stdout
    )
    assert f"`python -m hrc_viz.data trim {tmp_path / 's.npz'} --out REACHES.npz --split`" in (
        proc.stdout
    )
    # and no other but its frame's: its rests and returns are its reaches', which trim alone
    # would not mend
    noted = notes_besides_start(proc.stdout)
    assert len(noted) == 2 and "recorded in another frame" in noted[0], proc.stdout
    ref = [reach(1.2, start=home, end=t) for t in targets]
    from_trajectories(ref, range(4), ["T1", "T2", "T3", "T4"], RATE).save(tmp_path / "t.npz")
    proc = cli(
        "trim", str(tmp_path / "s.npz"), "--out", str(tmp_path / "r.npz"), "--split",
        "--label-by", str(tmp_path / "t.npz"),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "1 recording cut into 14 reaches (14)" in proc.stdout
    assert notes_besides_start(proc.stdout) == []
    cut = load(tmp_path / "r.npz")
    assert cut.labels.tolist() == order and cut.subject.tolist() == [2] * 14


def _session_csv(path, made, labels, subjects):
    """Sessions ``made`` (:func:`session`'s) as one CSV of t,x,y,z,label,subject rows, t from
    0 in each: ``labels[s](i)`` is the label of session ``s``'s sample ``i``."""
    lines = ["t,x,y,z,label,subject"]
    for s, (traj, _) in enumerate(made):
        lines += [f"{i / RATE:.5f},{x:.6f},{y:.6f},{z:.6f},{labels[s](i)},P{subjects[s]}"
                  for i, (x, y, z) in enumerate(traj)]  # fmt: skip
    path.write_text("\n".join(lines) + "\n")


def test_a_session_csv_labelled_by_trial_and_rest_is_imported_trial_by_trial_and_trimmed(tmp_path):
    """The demo's 12 reaches as three sessions in one CSV, each reach's rows labelled with its
    slot and all else (the hold, the way back, the move to the next start, the rest) ``rest``,
    t from 0 in each session: ``import --trials-by label,time --rest-label rest`` makes each
    reach a recording that begins with the last 0.5 s of its rest, the import's note names
    ``trim``, and ``trim`` cuts each as it cuts the demo's own reach.  Labelled instead by
    trial up to the next reach, two reaches in a row to one slot are one trial; the note names
    ``trim --split``, which cuts them apart."""
    demo = load(ROOT / "assets" / "demo_recordings.npz")
    rng = np.random.default_rng(11)
    order = [np.flatnonzero(demo.labels == c) for c in range(demo.n_classes)]
    runs = [[order[c][k] for c in (2, 0, 3, 1)] for k in range(3)]
    made = [session([demo.trajectory(j) for j in run], rng) for run in runs]

    def by_reach(s):
        spans = made[s][1]
        return lambda i: next(
            (
                demo.class_names[demo.labels[runs[s][k]]]
                for k, (a, b) in enumerate(spans)
                if a <= i < b
            ),
            "rest",
        )

    _session_csv(tmp_path / "s.csv", made, [by_reach(s) for s in range(3)], (4, 5, 6))
    raw, cut = tmp_path / "raw.npz", tmp_path / "cut.npz"
    args = ["--rate", "30", "--class-names", ",".join(demo.class_names)]
    proc = cli("import", str(tmp_path / "s.csv"), "--out", str(raw), *args,
               "--trials-by", "label,time", "--rest-label", "rest", "--keep-spikes")  # fmt: skip
    assert proc.returncode == 0, proc.stderr  # (kept: the demo's depth outliers, compared below)
    assert "s.csv: read as 12 trials, a new one where the label changes or t starts again" in (
        proc.stdout
    )
    ds = load(raw)
    assert ds.labels.tolist() == demo.labels[np.concatenate(runs)].tolist()
    assert ds.subject.tolist() == [4] * 4 + [5] * 4 + [6] * 4
    for k in range(12):
        traj, spans = made[k // 4]
        start, end = spans[k % 4]
        lead = len(ds.trajectory(k)) - (end - start)
        assert lead in (15, 16), k  # 0.5 s at 30 Hz, to t's rounding in the file
        np.testing.assert_allclose(ds.trajectory(k), traj[start - lead : end], atol=2e-6)
    noted = notes_besides_start(proc.stdout)
    assert len(noted) == 1 and f"data trim {raw} --out TRIMMED.npz`" in noted[0], proc.stdout
    proc = cli("trim", str(raw), "--out", str(cut))
    assert proc.returncode == 0 and notes_besides_start(proc.stdout) == [], proc.stdout
    left = []  # of the 0.5 s of rest each reach began with, what trim left (samples)
    for k in range(12):
        traj, spans = made[k // 4]
        start, end = spans[k % 4]
        piece = load(cut).trajectory(k)
        (at,) = where_in(traj, piece)
        # all of the reach (the demo's begin and end with 3 samples of rest), none of the way back
        assert start - 16 <= at <= start + 3 and abs(at + len(piece) - end) <= 3, k
        left.append(start - at)
    # (this session's rest is less noisy than the demo's reaches: some keep all of it)
    assert np.median(left) < 12, left
    # labelled by trial up to the next reach (no rest label): slots 2, 2, 0 and 3 in a row
    first = [order[2][0], order[2][1], order[0][0], order[3][0]]
    made = [session([demo.trajectory(j) for j in first], rng)]
    spans = made[0][1]
    names = [demo.class_names[demo.labels[j]] for j in first]
    trial = lambda i: names[max(0, sum(a <= i for a, _ in spans) - 1)]  # noqa: E731
    _session_csv(tmp_path / "t.csv", made, [trial], (7,))
    proc = cli("import", str(tmp_path / "t.csv"), "--out", str(raw), *args, "--trials-by", "label")
    assert proc.returncode == 0, proc.stderr
    assert len(load(raw)) == 3
    assert "1 of 3 recordings of" in proc.stdout and f"trim {raw} --out REACHES.npz --split" in (
        proc.stdout
    )
    proc = cli("trim", str(raw), "--out", str(cut), "--split")
    assert proc.returncode == 0, proc.stderr
    assert load(cut).labels.tolist() == demo.labels[first].tolist()


def test_split_with_known_targets_keeps_a_reach_to_a_near_target_and_not_a_false_start():
    """A reach to a target 35 % as far as the farthest one does not count by the half-way rule
    alone; with the targets known (``--label-by``) it does, where the hand's farthest point lies
    at a target, and a false start, as far out but between targets, still does not."""
    from hrc_viz.data.trim import label_by_end, split

    rng = np.random.default_rng(10)
    home = np.array([0.0, 0.0, 0.0])
    targets = np.array([[0.6, 0.2, 0.0], [0.6, -0.2, 0.0], [0.2, 0.1, 0.0]])  # 0.63, 0.63, 0.22 m
    order = [0, 2, 1, 2, 0]
    reaches = [reach(1.0, start=home, end=targets[c]) for c in order]
    first, _ = session(reaches[:2], rng)
    then, _ = session(reaches[2:], rng)
    false = reach(0.5, start=home, end=(0.1, -0.18, 0.0))  # out 0.21 m, between the targets
    still = np.repeat(home[None], int(0.5 * RATE), 0)
    traj = np.concatenate(
        [first, false, false[::-1] + rng.normal(0, 0.001, false.shape), still, then]
    )
    ds = from_trajectories([traj], [0], ["?"], RATE)
    ends = [reach(1.0, start=home, end=t) for t in targets]
    ref = from_trajectories(ends, [0, 1, 2], ["a", "b", "c"], RATE)
    alone = split(ds)
    assert len(alone.source) == 3 and alone.short.tolist() == [3]  # two near reaches, the false
    known = split(ds, ref=ref)
    assert len(known.source) == 5 and known.short.tolist() == [1]  # the false start alone
    labelled = label_by_end(known.trimmed.dataset, ref)
    assert labelled.dataset.labels.tolist() == order
    assert labelled.distance.max() < 0.01


def test_split_of_a_session_whose_rest_drifts_towards_the_targets_joins_no_reaches():
    """Over 20 reaches the hand's rest moves 20 cm towards the targets, so after the first
    dozen it never comes back to where the session began: every reach is still cut, or noted
    where it went under half as far as the farthest (with the targets known, all are cut and
    labelled); none is joined to the one before without a word."""
    from hrc_viz.data.trim import label_by_end, split

    rng = np.random.default_rng(11)
    home = np.array([-0.3, -0.25, 0.08])
    targets = home + np.array(
        [[0.45, 0.45, -0.05], [0.5, 0.0, 0.0], [0.05, 0.5, 0.0], [0.3, 0.3, 0.1]]
    )
    order = [k % 4 for k in range(20)]
    drift = [home + np.array([0.14, 0.14, 0.0]) * k / 19 for k in range(20)]
    traj, _ = session([reach(1.0, start=d, end=targets[c]) for d, c in zip(drift, order)], rng)
    ds = from_trajectories([traj], [0], ["?"], RATE)
    assert outings(traj) < 20  # from where the session began, some reaches are not told apart
    alone = split(ds)
    assert len(alone.source) + int(alone.short.sum()) == 20, (len(alone.source), alone.short)
    ref = from_trajectories(
        [reach(1.0, start=home, end=t) for t in targets], range(4), list("abcd"), RATE
    )
    known = split(ds, ref=ref)
    assert len(known.source) == 20 and known.short.tolist() == [0]
    assert label_by_end(known.trimmed.dataset, ref).dataset.labels.tolist() == order
