"""The suite's own pytest plugins, each run on a tiny test file in a fresh pytest.

``ci_rules``: a skip fails under CI (with and without ``CI`` set).  ``watchdog``: a
test that blocks past pytest-timeout's raise ends the run with its stack.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

TESTS = Path(__file__).resolve().parent


def run_pytest(tmp_path: Path, ci: str | None) -> subprocess.CompletedProcess:
    (tmp_path / "test_one.py").write_text(
        "import pytest\n\n"
        "@pytest.mark.skipif(True, reason='chromium is not installed')\n"
        "def test_needs_a_browser():\n    pass\n\n"
        "def test_plain():\n    assert 1 + 1 == 2\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    env["PYTHONPATH"] = str(TESTS)
    if ci is not None:
        env["CI"] = ci
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            "-q",
            "-p",
            "ci_rules",
            "-p",
            "no:cacheprovider",
            "test_one.py",
        ],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_a_skip_is_a_skip_on_a_developers_machine(tmp_path):
    proc = run_pytest(tmp_path, ci=None)
    assert proc.returncode == 0, proc.stdout
    assert "1 passed, 1 skipped" in proc.stdout


def test_a_skip_fails_under_ci_and_names_its_reason(tmp_path):
    proc = run_pytest(tmp_path, ci="true")
    assert proc.returncode == 1, proc.stdout
    assert "skipped under CI" in proc.stdout and "chromium is not installed" in proc.stdout
    assert "1 passed" in proc.stdout and "skipped" not in proc.stdout.splitlines()[-1]


def test_the_suite_itself_runs_under_both_rules(pytestconfig):
    # the plugins count only if tests/conftest.py loads them (it once did not)
    for name in ("ci_rules", "watchdog"):
        assert pytestconfig.pluginmanager.has_plugin(name), name
    assert float(pytestconfig.getini("timeout")) > 0  # pytest-timeout is installed and set


HANGS = """import time
import pytest


@pytest.mark.timeout(1)
def test_blocks_on():
    try:
        time.sleep(60)
    finally:  # what a hung teardown does: block on after pytest-timeout's raise
        time.sleep(60)
"""


def test_a_test_that_blocks_past_its_timeout_ends_the_run_with_its_stack(tmp_path):
    (tmp_path / "test_one.py").write_text(HANGS)
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    env["PYTHONPATH"] = str(TESTS)
    start = time.monotonic()
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            "-q",
            "-p",
            "watchdog",
            "-p",
            "no:cacheprovider",
            "-o",
            "watchdog_grace_s=1",
            "test_one.py",
        ],  # fmt: skip
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,  # without the watchdog the file takes 120 s
    )
    assert time.monotonic() - start < 30
    assert proc.returncode != 0
    assert "Timeout" in proc.stderr and "test_blocks_on" in proc.stderr, proc.stderr
