"""``python -m hrc_viz.data`` as a user runs it: generate, info, import-csv, demo (and the shipped demo asset)."""

from __future__ import annotations

import hashlib
import subprocess
import sys
from pathlib import Path

import yaml
from conftest import SMALL

ROOT = Path(__file__).resolve().parent.parent


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "hrc_viz.data", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_generate_then_info(tmp_path):
    small = tmp_path / "small.yaml"
    small.write_text(yaml.safe_dump(SMALL))
    proc = cli("--config", str(small), "generate", "--out", str(tmp_path / "out"), "--seed", "1")
    assert proc.returncode == 0, proc.stderr
    assert "reference (nearest class-mean prefix)" in proc.stdout and "100%:" in proc.stdout
    assert "encode + augment" in proc.stderr  # the progress bar
    proc = cli("info", str(tmp_path / "out" / "split_2" / "val.npz"))
    assert proc.returncode == 0
    assert (
        "20 trajectories" in proc.stdout
        and "class balance" in proc.stdout
        and "augmented: 12, original: 8" in proc.stdout
    )


def test_import_csv_and_errors(tmp_path):
    csv = tmp_path / "mine.csv"
    csv.write_text(
        "trajectory,t,x,y,z,label\nr1,0,0,0,0,left\nr1,0.5,0.1,0,0,left\nr2,0,0,0,0,right\nr2,0.4,0,0.1,0,right\n"
    )
    proc = cli("import-csv", str(csv), "--out", str(tmp_path / "mine.npz"), "--rate", "10")
    assert proc.returncode == 0, proc.stderr
    assert "2 trajectories" in proc.stdout and "0 left: 1" in proc.stdout
    csv.write_text("trajectory,t,x,y,z,label\nr1,0,0,0,0,left\nr1,oops,0.1,0,0,left\n")
    proc = cli("import-csv", str(csv), "--out", str(tmp_path / "bad.npz"))
    assert proc.returncode == 2 and "line 3: t 'oops' is not a number" in proc.stderr
    proc = cli("info", str(tmp_path / "nope.npz"))
    assert proc.returncode == 2 and "dataset file not found" in proc.stderr


def test_shipped_demo_set_is_what_the_demo_command_makes(tmp_path):
    proc = cli("demo", "--out", str(tmp_path / "demo.npz"), "--seed", "0", "--per-slot", "3")
    assert proc.returncode == 0, proc.stderr
    shipped = ROOT / "assets" / "demo_recordings.npz"
    assert (
        hashlib.sha256(shipped.read_bytes()).digest()
        == hashlib.sha256((tmp_path / "demo.npz").read_bytes()).digest()
    )
