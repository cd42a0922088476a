"""app.py and the bench CLI, run as a user runs them."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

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
    proc = run("app.py", "--headless", "--model", str(tmp_path / "none.pt"))
    assert (
        proc.returncode == 2
        and "model file not found" in proc.stderr
        and "--no-model" in proc.stderr
    )


def test_headless_bad_arguments_and_config(tmp_path):
    proc = run("app.py", "--headless", "--trajectory", "99")
    assert proc.returncode == 2 and "--trajectory 99 out of range 0..11" in proc.stderr
    proc = run("app.py", "--headless", "--replay", str(tmp_path / "none.npz"))
    assert proc.returncode == 2 and "dataset file not found" in proc.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text("safety:\n  d_s: 0.01\n")
    proc = run("app.py", "--headless", "--config", str(bad))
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
    proc = run("app.py", "--export-viser", str(tmp_path / "demo.mp4"), "--trajectory", "0")
    assert proc.returncode == 2 and "must end in .viser" in proc.stderr
