"""app.py and the bench CLI, run as a user runs them; their refusals of bad input run in this
process (``conftest.run_cli``, the same output and exit status), sparing a start of the app each."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import run_cli

ROOT = Path(__file__).resolve().parent.parent


def run(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout
    )


def test_headless_replay_switches_away_from_the_worker():
    # Demo trajectory 0 goes to slot 2; the robot starts for slot 1 (adjacent) and must take slot 4.
    proc = run(
        "app.py",
        "--headless",
        "--oracle",
        "--replay",
        "assets/demo_recordings.npz",
        "--trajectory",
        "0",
    )
    assert proc.returncode == 0, proc.stderr
    events = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    kinds = [e["event"] for e in events]
    assert (
        kinds.index("onset")
        < kinds.index("prediction")
        <= kinds.index("switch")
        < kinds.index("cessation")
    )
    assert events[kinds.index("prediction")]["slot"] == 1
    switch = events[kinds.index("switch")]
    assert (switch["from"], switch["to"]) == (0, 3)
    assert [e["slot"] for e in events if e["event"] == "robot_place"] == [3]
    assert [e["slot"] for e in events if e["event"] == "human_place"] == [1]
    assert (
        "trajectory 0 (slot_2): predicted slot_2; worker placed in slot_2; robot placed in slot_4"
        in proc.stdout
    )


def test_headless_replays_every_demo_trajectory():
    proc = run("app.py", "--headless", "--no-model")
    assert proc.returncode == 0, proc.stderr
    lines = [line for line in proc.stdout.splitlines() if line.startswith("trajectory")]
    assert len(lines) == 12 and all("predicted nothing" in line for line in lines)
    assert "robot placed" in proc.stdout.splitlines()[-1]


@pytest.mark.parametrize("model", ["lstm", "lstm-people"])
def test_shipped_lstm_predicts_the_slot_and_the_robot_keeps_out_of_the_workers_way(model):
    """The app's default model and the one for new people (its Intention model menu), streamed."""
    from hrc_viz.config import load_config
    from hrc_viz.data import load
    from hrc_viz.intent.shipped import model_file
    from hrc_viz.intent.streaming import StreamingPredictor
    from hrc_viz.supervisor import EventKind
    from hrc_viz.supervisor import run as run_supervisor
    from hrc_viz.supervisor.replay import replay_session

    cfg = load_config()
    demo = load(ROOT / "assets" / "demo_recordings.npz")
    path = ROOT / cfg.intent.model_path if model == "lstm" else model_file(model)
    predictor = StreamingPredictor.from_checkpoint(path, demo.n_classes)
    supervisor, source = replay_session(cfg, demo, range(len(demo)), predictor)
    run_supervisor(supervisor, source, 1e9)
    right = 0
    for t0, t1, _, label in source.reaches:
        predictions = [
            e.slot for e in supervisor.events if e.kind is EventKind.PREDICTION and t0 <= e.t <= t1
        ]
        right += bool(predictions) and predictions[-1] == label
        # while the worker reaches for a slot, the robot never starts placing a part there
        placing = [
            e
            for e in supervisor.events
            if e.kind is EventKind.ROBOT_PHASE and e.phase == "placing" and t0 <= e.t <= t1
        ]
        assert all(e.slot != label for e in placing)
    assert right >= len(demo) - 1  # the final prediction is right (one miss allowed)


def test_headless_bad_model_is_a_clear_error(tmp_path):
    proc = run_cli("app.py", "--headless", "--model", str(tmp_path / "none.pt"))
    assert (
        proc.returncode == 2
        and "model file not found" in proc.stderr
        and "--no-model" in proc.stderr
    )


def moved_model(tmp_path, shift, mode=None):
    """models/lstm.pt as if its training reaches had been recorded ``shift`` m away."""
    import torch

    ckpt = torch.load(ROOT / "models" / "lstm.pt", weights_only=False, map_location="cpu")
    norm = ckpt["normalizer"]
    norm["mean"] = tuple(m + d for m, d in zip(norm["mean"], shift)) + tuple(norm["mean"][3:])
    if mode is not None:
        norm["mode"] = mode
    path = tmp_path / f"moved_{'_'.join(map(str, shift))}.pt"
    torch.save(ckpt, path)
    return path


def test_a_fitted_baseline_drives_the_headless_app_and_says_it_is_always_sure(tmp_path):
    """``train --arch minimum-jerk`` on the demo's reaches, then ``app.py --model`` that file
    with ``intent.rule_probabilities: false``: the rule predicts demo trajectory 0's slot
    (slot_2) and the robot keeps out of it; the note says the threshold holds none of its
    slots back."""
    model = tmp_path / "minimum-jerk.pt"
    proc = run("-m", "hrc_viz.intent", "train", "--data", "assets/demo_recordings.npz", "--arch",
               "minimum-jerk", "--out", str(model))  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    (tmp_path / "sure.yaml").write_text("intent:\n  rule_probabilities: false\n")
    sure = ("--config", str(tmp_path / "sure.yaml"))
    proc = run("app.py", "--headless", *sure, "--model", str(model), "--trajectory", "0")
    assert proc.returncode == 0, proc.stderr
    assert f"note: {model} (minimum-jerk) is a rule, not a network" in proc.stdout
    assert "trajectory 0 (slot_2): predicted slot_2; worker placed in slot_2" in proc.stdout
    events = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    assert 1 not in [e["slot"] for e in events if e["event"] == "robot_place"]


def test_a_fitted_baseline_with_probabilities_drives_the_app_and_an_older_file_is_refused(tmp_path):
    """By default (``intent.rule_probabilities: true``) the rule's p drives the headless app:
    the note says so, and the robot keeps out of the worker's slot (slot_2 for demo
    trajectory 0); a rule's file without a scale (written before the rules had
    probabilities) is refused, naming what to do, and runs always sure with the key false."""
    import torch

    model = tmp_path / "minimum-jerk.pt"
    proc = run("-m", "hrc_viz.intent", "train", "--data", "assets/demo_recordings.npz", "--arch",
               "minimum-jerk", "--out", str(model))  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    proc = run("app.py", "--headless", "--model", str(model), "--trajectory", "0")
    assert proc.returncode == 0, proc.stderr
    assert f"note: {model} (minimum-jerk) is a rule, not a network: its p is" in proc.stdout
    people = torch.load(model, weights_only=False)["scale_people"]  # the demo's people held out
    assert people >= 2 and f"fit across {people} people of its training file, each held out" in (
        proc.stdout
    )
    assert "trajectory 0 (slot_2): predicted slot_2; worker placed in slot_2" in proc.stdout
    events = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    assert 1 not in [e["slot"] for e in events if e["event"] == "robot_place"]
    old = torch.load(model, weights_only=False)
    del old["scale"]
    torch.save(old, tmp_path / "old.pt")
    proc = run("app.py", "--headless", "--model", str(tmp_path / "old.pt"), "--trajectory", "0")
    assert proc.returncode == 2
    assert "fit before the rules had probabilities" in proc.stderr
    assert "intent.rule_probabilities: false" in proc.stderr and "--no-model" in proc.stderr
    (tmp_path / "sure.yaml").write_text("intent:\n  rule_probabilities: false\n")
    sure = ("--config", str(tmp_path / "sure.yaml"))
    proc = run("app.py", "--headless", *sure, "--model", str(tmp_path / "old.pt"))
    assert proc.returncode == 0, proc.stderr  # always sure, it needs no scale


def test_a_model_from_another_frame_is_refused(tmp_path):
    """Trained on a lab's recordings in its own frame, a model names slots at random in the cell."""
    proc = run_cli("app.py", "--headless", "--model", str(moved_model(tmp_path, (1.2, 0.9, 0.4))))
    assert proc.returncode == 2
    assert "its training reaches lie around (+1.14, +0.89, +0.51) m, 1.58 m" in proc.stderr
    assert "recorded in another frame" in proc.stderr and "--no-model" in proc.stderr
    from hrc_viz.config import load_config
    from hrc_viz.intent.streaming import StreamingPredictor
    from hrc_viz.workcell import Workcell

    cell = Workcell.from_config(load_config(None).workcell)
    for shift in ((0.0, 0.0, 0.0), (0.2, -0.2, 0.0)):  # a person working 28 cm further off: kept
        StreamingPredictor.from_checkpoint(moved_model(tmp_path, shift), 4, cell)
    with pytest.raises(ValueError, match="0.51 m from the workcell.s middle"):
        StreamingPredictor.from_checkpoint(moved_model(tmp_path, (0.0, 0.5, 0.0)), 4, cell)
    # a model on displacements alone has no place in the frame to check
    StreamingPredictor.from_checkpoint(moved_model(tmp_path, (1.2, 0.9, 0.4), "start"), 4, cell)


def test_a_model_of_another_rate_than_the_hand_is_refused(tmp_path):
    """A model that learnt at 60 Hz ran on the 30 Hz demo without a word, its velocity inputs
    and the LSTM's steps at half the speed they mean: now it is refused, and it runs where the
    replayed recordings come at its rate."""
    import dataclasses

    import torch

    from hrc_viz.data import load

    ckpt = torch.load(ROOT / "models" / "lstm.pt", weights_only=False, map_location="cpu")
    ckpt["rate_hz"] = 60.0
    model = tmp_path / "lstm60.pt"
    torch.save(ckpt, model)
    proc = run_cli("app.py", "--headless", "--model", str(model))
    assert proc.returncode == 2
    assert f"{model} learnt from hand samples at 60 Hz, but the hand comes at 30 Hz" in proc.stderr
    assert "--rate 30" in proc.stderr and "--no-model" in proc.stderr
    fast = tmp_path / "demo60.npz"  # the demo's reaches, said to come at 60 Hz
    dataclasses.replace(load(ROOT / "assets" / "demo_recordings.npz"), rate_hz=60.0).save(fast)
    proc = run_cli(
        "app.py", "--headless", "--model", str(model), "--replay", str(fast), "--trajectory", "1"
    )
    assert proc.returncode == 0 and "model_unfit" not in proc.stdout, proc.stderr
    assert '"event": "prediction"' in proc.stdout  # the model was used


def test_classes_that_are_the_slots_in_another_order_are_refused_and_other_names_noted(tmp_path):
    """A class is taken as the slot of its index, so a model or a replay whose classes are the
    slots' names in another order named the wrong slots without a word; other names run, with
    a note that pairs them."""
    import dataclasses

    import numpy as np
    import torch

    from hrc_viz.data import load

    ckpt = torch.load(ROOT / "models" / "lstm.pt", weights_only=False, map_location="cpu")
    ckpt["class_names"] = ["slot_2", "slot_1", "slot_3", "slot_4"]
    torch.save(ckpt, tmp_path / "swapped.pt")
    ckpt["class_names"] = ["1", "2", "3", "4"]
    torch.save(ckpt, tmp_path / "numbered.pt")
    proc = run_cli("app.py", "--headless", "--model", str(tmp_path / "swapped.pt"))
    assert proc.returncode == 2 and "as its classes in another order (slot_2, slot_1" in proc.stderr
    assert "--class-names slot_1,slot_2,slot_3,slot_4" in proc.stderr
    proc = run_cli(
        "app.py", "--headless", "--model", str(tmp_path / "numbered.pt"), "--trajectory", "0"
    )
    assert proc.returncode == 0, proc.stderr
    assert "classes are not named after the workcell's slots" in proc.stdout
    assert "1 -> slot_1, 2 -> slot_2" in proc.stdout
    demo = load(ROOT / "assets" / "demo_recordings.npz")
    names = np.array(["slot_4", "slot_3", "slot_2", "slot_1"])
    dataclasses.replace(demo, class_names=names).save(tmp_path / "reversed.npz")
    proc = run_cli("app.py", "--headless", "--no-model", "--replay", str(tmp_path / "reversed.npz"))
    assert proc.returncode == 2 and "Import it again with --class-names" in proc.stderr
    proc = run_cli(
        "app.py", "--headless", "--model", str(ROOT / "models" / "lstm.pt"), "--trajectory", "0"
    )
    assert proc.returncode == 0 and "not named after" not in proc.stdout  # the shipped: as named


def test_headless_bad_arguments_and_config(tmp_path):
    proc = run_cli("app.py", "--headless", "--trajectory", "99")
    assert proc.returncode == 2 and "--trajectory 99 out of range 0..11" in proc.stderr
    proc = run_cli("app.py", "--headless", "--replay", str(tmp_path / "none.npz"))
    assert proc.returncode == 2 and "dataset file not found" in proc.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text("safety:\n  d_s: 0.01\n")
    proc = run_cli("app.py", "--headless", "--config", str(bad))
    assert (
        proc.returncode == 2
        and "safety.d_u = 0.05 must be smaller than safety.d_s = 0.01" in proc.stderr
    )


def test_bench_writes_rows_with_the_documented_fields(tmp_path):
    out = tmp_path / "bench.json"
    proc = run("-m", "hrc_viz.bench", "--only", "dmp", "--json", str(out))
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(out.read_text())
    assert {r["name"] for r in rows} >= {"dmp_step (position + orientation)"}
    for r in rows:
        assert set(r) == {"name", "value", "unit", "target", "baseline", "ratio"}
        assert r["value"] > 0
    assert "| dmp_step" in proc.stdout


def test_export_viser_writes_a_recording_and_a_self_contained_page(tmp_path):
    out = tmp_path / "demo.viser"
    proc = run("app.py", "--export-viser", str(out), "--trajectory", "0", "--oracle")
    assert proc.returncode == 0, proc.stderr
    assert out.stat().st_size > 100_000  # the Panda's meshes and the poses of every sample
    html = out.with_suffix(".html").read_text()
    from hrc_viz.ui.export import CLIENT_PAGE

    assert (
        "window.__VISER_EMBED_DATA__" in html
        and html.count("<script") == CLIENT_PAGE.read_text().count("<script") + 1
    )
    assert "wrote" in proc.stdout and "open" in proc.stdout
    proc = run_cli("app.py", "--export-viser", str(tmp_path / "demo.mp4"), "--trajectory", "0")
    assert proc.returncode == 2 and "must end in .viser" in proc.stderr


HAND_PHOTO = ROOT / "tests" / "data" / "hand.jpg"


def test_headless_frames_the_camera_sees_the_worker_and_the_supervisor_reacts(tmp_path):
    """The real hand photo, seen by MediaPipe where a worker's fingertip goes, through app.py."""
    import cv2
    import numpy as np
    from camera_session import photo_recording, session

    from hrc_viz.config import load_config

    pytest.importorskip(
        "mediapipe", reason="the camera extra is not installed (make test installs it)"
    )
    positions = session(load_config())
    positions[86:89] = np.nan  # three frames without a hand, on the way back
    photo_recording(positions, tmp_path / "session.npz", cv2.imread(str(HAND_PHOTO)))
    proc = run("app.py", "--headless", "--frames", str(tmp_path / "session.npz"))
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    reaches = [line for line in lines if line.startswith("reach ")]
    assert len(reaches) == 2, proc.stdout
    assert reaches[0].startswith("reach 1 at ") and "worker placed in slot_4" in reaches[0]
    assert reaches[1].startswith("reach 2 at ") and "worker placed in slot_2" in reaches[1]
    assert all("predicted slot_" in line for line in reaches), reaches  # the LSTM was told
    assert "worker 2," in lines[-1] and "robot placed" in lines[-1]


class LiveCamera:
    """A live camera giving a worker's session frame by frame, then Ctrl-C (a person ending the run)."""

    rate_hz = 30.0
    target = None

    def __init__(self, positions) -> None:
        self.positions, self.i, self.closed = positions, 0, False

    def read(self, t):
        if self.i >= len(self.positions):
            raise KeyboardInterrupt
        self.i += 1
        return self.positions[self.i - 1].copy()

    def finished(self, t):
        return False

    def close(self) -> None:
        self.closed = True


def load_app():
    import importlib.util

    spec = importlib.util.spec_from_file_location("hrc_viz_app", ROOT / "app.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def camera_file(tmp_path) -> Path:
    path = tmp_path / "camera.yaml"
    path.write_text(
        "intrinsics: {alpha: 600.0, beta: 600.0, gamma: 0.0, u0: 320.0, v0: 240.0}\n"
        "R: [[1, 0, 0], [0, -1, 0], [0, 0, -1]]\nt: [0.0, 0.0, 1.0]\n"
    )
    return path


@pytest.mark.parametrize("seconds, frames", [(None, 93), ("1.5", 45)])
def test_headless_camera_runs_until_ctrl_c_or_seconds_and_lets_the_camera_go(
    tmp_path, monkeypatch, capsys, seconds, frames
):
    from camera_session import session

    import hrc_viz.perception.recording as recording
    from hrc_viz.config import load_config

    live = LiveCamera(session(load_config()))
    opened = []
    monkeypatch.setattr(
        recording, "RealSenseSource", lambda camera, fps, track: opened.append((fps, track)) or live
    )
    args = ["--headless", "--no-model", "--camera", str(camera_file(tmp_path))]
    assert load_app().main(args + (["--seconds", seconds] if seconds else [])) == 0
    out = capsys.readouterr().out
    assert opened == [(30, True)] and live.closed and live.i == frames
    reaches = [line for line in out.splitlines() if line.startswith("reach ")]
    if seconds is None:  # both reaches, then Ctrl-C
        assert len(reaches) == 2 and "worker placed in slot_4" in reaches[0]
        assert "worker placed in slot_2" in reaches[1]
    else:  # 1.5 s: the first reach only
        assert len(reaches) == 1 and "worker placed in slot_4" in reaches[0]
    assert "Ctrl+C stops" in out and "robot placed" in out.splitlines()[-1]


def test_camera_options_that_cannot_go_together_are_refused_by_name(tmp_path, capsys):
    rec, cam = str(tmp_path / "rec.npz"), str(camera_file(tmp_path))
    cases = [
        (["--frames", rec, "--oracle"], "--oracle needs a replay's recorded slots; with --frames"),
        (["--camera", cam, "--trajectory", "1"], "--trajectory picks a reach of the replay"),
        (
            ["--frames", rec, "--seconds", "3"],
            "--seconds S (S > 0) is for --headless with --camera",
        ),
        (
            ["--camera", cam, "--seconds", "0"],
            "--seconds S (S > 0) is for --headless with --camera",
        ),
        (["--seconds", "3"], "--seconds is for --headless with --camera"),
        (["--frames", rec], "recording not found"),
    ]
    app = load_app()  # in this process: each run here is a second, not a new interpreter's start
    for args, says in cases:
        assert app.main(["--headless", "--no-model", *args]) == 2, args
        err = capsys.readouterr().err
        assert err.startswith("error: ") and says in err, (args, err)
    with pytest.raises(SystemExit) as refused:
        app.main(["--headless", "--camera", cam, "--frames", rec])
    assert refused.value.code == 2
    assert "not allowed with argument" in capsys.readouterr().err


def test_headless_camera_without_pyrealsense2_says_what_to_install(tmp_path):
    import importlib.util

    if importlib.util.find_spec("pyrealsense2") is not None:
        pytest.fail("pyrealsense2 is installed here: this test checks the message without it")
    proc = run("app.py", "--headless", "--camera", str(camera_file(tmp_path)))
    assert proc.returncode == 2
    assert "pyrealsense2 is not installed: pip install -e '.[realsense]'" in proc.stderr
