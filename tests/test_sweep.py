"""Sweeps as sequential or Ray tasks: same results, failures named and not contagious, the protocol resumes."""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from conftest import SMALL

from hrc_viz.sweep import Task, TaskFailure, ray_address, run_tasks

ROOT = Path(__file__).resolve().parent.parent


def tasks() -> list[Task]:
    # a function the Ray workers can import; sqrt(-1) fails
    return [Task(f"task {i}", math.sqrt, (x,)) for i, x in enumerate([0.0, 1.0, 4.0, -1.0, 16.0])]


def test_sequential_and_ray_runs_agree_and_a_failure_is_named_and_contained():
    pytest.importorskip("ray", reason="the ray extra is not installed (make test installs it)")
    here = run_tasks(tasks())
    on_ray = run_tasks(tasks(), ray="local", local_cpus=2)
    for results in (here, on_ray):
        assert list(results) == [f"task {i}" for i in range(5)]
        assert [results[f"task {i}"] for i in (0, 1, 2, 4)] == [0.0, 1.0, 2.0, 4.0]
        failure = results["task 3"]
        assert isinstance(failure, TaskFailure) and failure.name == "task 3"
        assert "ValueError: math domain error" in str(failure)


def test_nothing_to_run_starts_no_ray_and_draws_no_bar(monkeypatch, capsys):
    """Every task done in an earlier run (a resumed sweep): Ray is not even imported."""
    monkeypatch.setitem(sys.modules, "ray", None)  # importing it now raises ImportError
    assert run_tasks([], ray="local") == {} and run_tasks([]) == {}
    assert capsys.readouterr().err == ""


def test_the_ray_option_reads_the_environment(monkeypatch):
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    assert ray_address(None) is None and ray_address("local") == "local"
    monkeypatch.setenv("RAY_ADDRESS", "ray://head:10001")
    assert ray_address("local") == "ray://head:10001"
    assert ray_address("auto") == "auto"


@contextlib.contextmanager
def ray_head():
    """A Ray cluster of this machine, started by `ray start --head --block` on a free port."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    ray_cli = Path(sys.executable).parent / "ray"
    head = subprocess.Popen(
        [str(ray_cli), "start", "--head", "--block", "--port", str(port), "--num-cpus", "2",
         "--include-dashboard", "false", "--disable-usage-stats"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    try:
        lines = []
        for line in head.stdout:  # ends when the head exits
            lines.append(line)
            found = re.search(r"--address='([^']+)'", line)
            if found:
                break
        assert found, "ray start printed no address:\n" + "".join(lines)
        yield found.group(1)
    finally:
        head.terminate()  # --block stops the cluster's processes on SIGTERM
        try:
            head.wait(timeout=60)
        except subprocess.TimeoutExpired:
            head.kill()
            head.wait()


def test_an_unreachable_cluster_is_a_clear_error_at_once():
    pytest.importorskip("ray", reason="the ray extra is not installed (make test installs it)")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # free once closed: nothing listens there
    with pytest.raises(ValueError, match=f"cannot reach the Ray cluster at 127.0.0.1:{port}"):
        run_tasks(tasks(), ray=f"127.0.0.1:{port}")


def protocol(data: Path, out: Path, config: Path, *extra: str) -> subprocess.CompletedProcess:
    # a network and a baseline: two models per split (a second network, pf, cost about 7 s a run)
    args = ["benchmark-splits", "--data", str(data), "--out", str(out), "--archs", "lstm-noprep",
            "end-point", "--splits", "1", "2", "--epochs", "1", "--prefixes", "2", *extra]  # fmt: skip
    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    return subprocess.run(
        [sys.executable, "-m", "hrc_viz.intent", "--config", str(config), *args],
        cwd=ROOT, capture_output=True, text=True, timeout=600, env=env,
    )  # fmt: skip


def test_the_protocol_on_a_local_ray_gives_the_sequential_numbers_keeps_results_and_resumes(
    tmp_path,
):
    pytest.importorskip("ray", reason="the ray extra is not installed (make test installs it)")
    from hrc_viz.config import from_dict, merge
    from hrc_viz.data.generate import generate

    config = tmp_path / "small.yaml"
    small = merge(SMALL, {"intent": {"train": {"threads": 1}}})  # one CPU per task, in both runs
    config.write_text(yaml.safe_dump(small))
    from hrc_viz.config import DEFAULT_PATH

    cfg = from_dict(merge(yaml.safe_load(DEFAULT_PATH.read_text()), small))
    data = tmp_path / "data"
    generate(cfg, data, seed=2, progress=False)

    sequential = protocol(data, tmp_path / "seq", config)
    assert sequential.returncode == 0, sequential.stderr
    on_ray = protocol(data, tmp_path / "ray", config, "--ray")
    assert on_ray.returncode == 0, on_ray.stderr
    seq = json.loads((tmp_path / "seq" / "summary.json").read_text())
    ray = json.loads((tmp_path / "ray" / "summary.json").read_text())
    assert set(seq) == {"lstm-noprep", "end-point", "budgets"} and seq == ray

    # a second run, on a cluster started by `ray start --head` and given by its
    # address as a user would, finds everything done and retrains nothing
    stamp = (tmp_path / "ray" / "split_1" / "lstm-noprep" / "model.pt").stat().st_mtime_ns
    broken = tmp_path / "broken"
    shutil.copytree(data, broken)
    (broken / "split_2" / "test.npz").write_bytes(b"not a dataset")
    with ray_head() as address:
        again = protocol(data, tmp_path / "ray", config, "--ray", address)
        assert again.returncode == 0, again.stderr
        assert (
            tmp_path / "ray" / "split_1" / "lstm-noprep" / "model.pt"
        ).stat().st_mtime_ns == stamp
        # on the same cluster (a third start of Ray would cost 10 s): a corrupt split file fails
        # its own tasks, named, and the other split's results are kept
        failed = protocol(broken, tmp_path / "partial", config, "--ray", address)
    assert failed.returncode == 2
    assert "2 of 4 protocol tasks failed" in failed.stderr
    assert "split 2 / lstm-noprep" in failed.stderr and "split 2 / end-point" in failed.stderr
    for arch in ("lstm-noprep", "end-point"):
        assert (tmp_path / "partial" / "split_1" / arch / "eval.json").is_file()


def test_collaboration_cells_on_ray_equal_the_cells_run_here(tmp_path):
    pytest.importorskip("ray", reason="the ray extra is not installed (make test installs it)")
    from hrc_viz.data import load

    test = tmp_path / "test.npz"
    load(ROOT / "assets" / "demo_recordings.npz").save(test)
    common = ["benchmark", "--test", str(test), "--duration", "20", "--models", "none", "oracle",
              "end-point", "--train", str(test), "--policies", "time", "--workers", "own-order",
              "--conflicts", "costly", "--seeds", "2"]  # fmt: skip
    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    outs = {}
    for name, extra in (("here", ["--jobs", "1"]), ("ray", ["--ray"])):
        out = tmp_path / name
        proc = subprocess.run(
            [sys.executable, "-m", "hrc_viz.supervisor", *common, *extra, "--out", str(out)],
            cwd=ROOT, capture_output=True, text=True, timeout=300, env=env,
        )  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        cells = json.loads((out / "collaboration.json").read_text())["cells"]
        outs[name] = {
            json.dumps(c["cell"]): {k: v for k, v in c.items() if k != "wall_s"} for c in cells
        }
    assert len(outs["here"]) == 6 and outs["here"] == outs["ray"]  # a baseline's cells too
