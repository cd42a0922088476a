"""``data to-cell`` (``hrc_viz/data/cell_frame.py``): a lab's recordings at the cell's layout
moved into the workcell's frame, found from where their reaches end and begin."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from test_data_cli import cli

from hrc_viz.config import load_config
from hrc_viz.data.cell_frame import fit_to_cell, frame_note, kabsch, moved, reordered
from hrc_viz.data.format import DatasetError, from_trajectories, load
from hrc_viz.intent.streaming import frame_problem
from hrc_viz.workcell import Workcell

ROOT = Path(__file__).resolve().parent.parent
CFG = load_config(None)
CELL = Workcell.from_config(CFG.workcell)
HEIGHT = CFG.synthetic.fingertip_height
DEMO = load(ROOT / "assets" / "demo_recordings.npz")
# a motion-capture lab's frame: y up, turned 30 deg about it, its origin 1.5 m from the cell's
YUP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])  # lab <- cell: z -> y
A = np.radians(30)
TURN = np.array([[np.cos(A), 0.0, np.sin(A)], [0.0, 1.0, 0.0], [-np.sin(A), 0.0, np.cos(A)]])
LAB_R, LAB_T = TURN @ YUP, np.array([1.2, 0.9, -0.4])


def in_lab(ds, labels=None, scale=1.0):
    trajs = [scale * (t @ LAB_R.T + LAB_T) for t in ds.trajectories()]
    labels = ds.labels if labels is None else labels
    return from_trajectories(trajs, labels, ds.class_names, ds.rate_hz, subject=ds.subject)


def mean_position(ds):
    return SimpleNamespace(world_mean=np.nanmean(ds.positions, axis=0), mode="world")


def test_the_demo_in_a_labs_frame_comes_back_where_it_was_and_a_model_of_it_then_fits():
    lab = in_lab(DEMO)
    fit = fit_to_cell(lab, CELL, HEIGHT)
    back = moved(lab, fit)
    # the rotation and shift undone, to the few mm the demo's ends lie off its slots' points
    assert np.linalg.norm(fit.rotation @ LAB_R - np.eye(3)) < 0.02
    assert np.nanmax(np.linalg.norm(back.positions - DEMO.positions, axis=1)) < 0.005
    assert fit.residual_m.max() < 0.01 < fit.limit_m and fit.rise_m > 0.05
    assert back.labels.tolist() == DEMO.labels.tolist()
    # what the app checks of a model on world positions: refused in the lab's frame, not after
    assert "recorded in another frame" in frame_problem(mean_position(lab), CELL)
    assert frame_problem(mean_position(back), CELL) == ""
    # and what the import notes of such a file, naming the command
    assert "to-cell lab.npz --out CELL.npz" in frame_note(lab, CELL, "lab.npz")
    assert frame_note(back, CELL, "cell.npz") == frame_note(DEMO, CELL, "demo.npz") == ""


def test_the_classes_in_the_reverse_order_fit_the_points_but_dip_and_are_refused():
    lab = in_lab(DEMO, labels=3 - DEMO.labels)  # the file counts the slots the other way
    with pytest.raises(DatasetError, match=r"dip a median .* cm below .* In the reverse order "
                       r"\(--order 3,2,1,0\) the points fit to"):  # fmt: skip
        fit_to_cell(lab, CELL, HEIGHT)
    # the points alone cannot tell: the reversed classes fit them within 2 cm
    ends = np.array([np.median([t[-1] for t, y in zip(lab.trajectories(), lab.labels) if y == c],
                               axis=0) for c in range(4)])  # fmt: skip
    start = np.median([t[0] for t in lab.trajectories()], axis=0)
    source = np.vstack([ends, start])
    target = np.vstack([CELL.slot_positions + [0, 0, HEIGHT], CELL.start_area.center])
    r, t = kabsch(source, target)
    assert np.linalg.norm(source @ r.T + t - target, axis=1).max() < 0.02
    # and --order mends it: the same motion as for the file in the slots' order
    fit = fit_to_cell(reordered(lab, [3, 2, 1, 0]), CELL, HEIGHT)
    assert np.linalg.norm(fit.rotation @ LAB_R - np.eye(3)) < 0.02


def test_a_file_that_cannot_be_the_cells_layout_is_refused_with_what_is_wrong():
    with pytest.raises(DatasetError, match=r"lie \d+ times as far apart as the slots: is it in mm"):
        fit_to_cell(in_lab(DEMO, scale=1000.0), CELL, HEIGHT)
    # reaches that come back to their start: their ends are not at the slots
    trips = [np.concatenate([t, t[::-1]]) for t in DEMO.trajectories()]
    back = from_trajectories(trips, DEMO.labels, DEMO.class_names, DEMO.rate_hz)
    with pytest.raises(DatasetError, match=r"do not fit .*\(trim --to-farthest"):
        fit_to_cell(back, CELL, HEIGHT)
    three = DEMO.subset(np.flatnonzero(DEMO.labels < 3))
    with pytest.raises(DatasetError, match=r"no recording of class slot_4"):
        fit_to_cell(three, CELL, HEIGHT)
    five = from_trajectories(DEMO.trajectories(), DEMO.labels, [*DEMO.class_names, "x"], 30.0)
    with pytest.raises(DatasetError, match=r"5 classes and the workcell 4 slots"):
        fit_to_cell(five, CELL, HEIGHT)
    with pytest.raises(DatasetError, match=r"--order must name each of the file's 4 classes"):
        reordered(DEMO, [0, 1, 1, 2])


def test_to_cell_on_the_command_line(tmp_path):
    lab = in_lab(DEMO, labels=3 - DEMO.labels)  # T1 at slot_4, ...: counted the other way
    from_trajectories(lab.trajectories(), lab.labels, ["T1", "T2", "T3", "T4"], 30.0).save(
        tmp_path / "lab.npz"
    )
    out = tmp_path / "cell.npz"
    proc = cli("to-cell", str(tmp_path / "lab.npz"), "--out", str(out))
    assert proc.returncode == 2 and "--order 3,2,1,0" in proc.stderr and not out.exists()
    proc = cli("to-cell", str(tmp_path / "lab.npz"), "--out", str(out), "--order", "3,2,1,0")
    assert proc.returncode == 0, proc.stderr
    assert "lab.npz moved into the workcell's frame: a rotation of" in proc.stdout
    assert "  off after the move: slot_1 (class T4) " in proc.stdout
    moved_back = load(out)
    assert moved_back.class_names.tolist() == ["T4", "T3", "T2", "T1"]
    assert moved_back.labels.tolist() == DEMO.labels.tolist()
    assert np.nanmax(np.linalg.norm(moved_back.positions - DEMO.positions, axis=1)) < 0.005
    proc = cli("to-cell", str(tmp_path / "lab.npz"), "--out", str(out), "--order", "a")
    assert proc.returncode == 2 and "--order takes class indices" in proc.stderr
    proc = cli("to-cell", str(tmp_path / "lab.npz"), "--out", str(out), "--fingertip-height", "-1")
    assert proc.returncode == 2 and "--fingertip-height must be 0 to 1 m" in proc.stderr


def test_kabsch_finds_a_rigid_motion_and_never_a_mirror():
    rng = np.random.default_rng(0)
    points = rng.normal(size=(6, 3))
    r, t = kabsch(points @ LAB_R.T + LAB_T, points)
    np.testing.assert_allclose(r, LAB_R.T, atol=1e-12)
    np.testing.assert_allclose(t, -LAB_R.T @ LAB_T, atol=1e-12)
    mirrored = points * [-1.0, 1.0, 1.0]  # a mirror fits exactly, and is not a motion of a frame
    r, _ = kabsch(mirrored, points)
    assert np.linalg.det(r) == pytest.approx(1.0)


def test_a_model_of_a_labs_recordings_runs_in_the_cell_once_they_are_moved_into_it(tmp_path):
    """Trained on the demo in a lab's frame, the app's predictor refuses the model; trained on
    the same recordings after ``to-cell``, it takes it."""
    from test_intent_cli import cli as intent

    from hrc_viz.intent.streaming import StreamingPredictor

    in_lab(DEMO).save(tmp_path / "lab.npz")
    assert (
        cli("to-cell", str(tmp_path / "lab.npz"), "--out", str(tmp_path / "cell.npz")).returncode
        == 0
    )
    for name in ("lab", "cell"):
        proc = intent(
            "train", "--data", str(tmp_path / f"{name}.npz"), "--arch", "lstm", "--epochs", "1",
            "--normalisation", "world", "--out", str(tmp_path / f"{name}.pt"),
        )  # fmt: skip
        assert proc.returncode == 0, proc.stderr
    with pytest.raises(ValueError, match=r"recorded in another frame"):
        StreamingPredictor.from_checkpoint(tmp_path / "lab.pt", 4, CELL)
    StreamingPredictor.from_checkpoint(tmp_path / "cell.pt", 4, CELL)


def test_recordings_in_a_labs_frame_are_refused_as_the_hand_and_taken_once_moved(tmp_path):
    """As the app's replay or the benchmark's worker, a hand that never comes into the cell would
    run the session on nothing (no onset, no slow-down, no prediction): refused, naming to-cell;
    the same recordings moved in by it run."""
    from conftest import run_cli

    in_lab(DEMO).save(tmp_path / "lab.npz")
    assert (
        cli("to-cell", str(tmp_path / "lab.npz"), "--out", str(tmp_path / "cell.npz")).returncode
        == 0
    )
    said = "recorded in another frame, so as the worker's hand it would never come into the cell"
    info = cli("info", str(tmp_path / "cell.npz"), str(tmp_path / "lab.npz")).stdout
    assert info.count("recorded in another frame (a motion-capture lab's)") == 1  # lab.npz's
    assert f"to-cell {tmp_path / 'lab.npz'} --out CELL.npz" in info
    proc = run_cli("app.py", "--headless", "--no-model", "--replay", str(tmp_path / "lab.npz"))
    assert proc.returncode == 2 and said in proc.stderr and "to-cell" in proc.stderr
    proc = run_cli("app.py", "--headless", "--no-model", "--replay", str(tmp_path / "cell.npz"),
                   "--trajectory", "0")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    bench = ["benchmark", "--models", "none", "--seeds", "1", "--duration", "5", "--workers",
             "own-order", "--out"]  # fmt: skip
    proc = run_cli(
        "hrc_viz.supervisor", *bench, str(tmp_path / "b"), "--test", str(tmp_path / "lab.npz")
    )
    assert proc.returncode == 2 and said in proc.stderr and not (tmp_path / "b").exists()
    proc = run_cli(
        "hrc_viz.supervisor", *bench, str(tmp_path / "b"), "--test", str(tmp_path / "cell.npz")
    )
    assert proc.returncode == 0, proc.stderr
