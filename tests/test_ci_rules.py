"""The conftest rule that a skip fails under CI: run on a tiny test file, with and without ``CI`` set."""

from __future__ import annotations

import os
import subprocess
import sys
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
