"""What every command line shares (``hrc_viz/cli.py``): output piped into a reader that stops early."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from hrc_viz.cli import EXIT_PIPE

ROOT = Path(__file__).resolve().parent.parent

# An action that prints, after the reader of its output has gone away; or that meets a broken
# pipe of its own (a robot's or a browser's socket) while its standard output is fine.
SCRIPT = """
import os, sys
from hrc_viz.cli import run_command
def action():
    if sys.argv[1] == "socket":
        raise BrokenPipeError(32, "Broken pipe")
    for _ in range(int(sys.argv[1])):
        print("x" * int(sys.argv[2]))
sys.exit(run_command(action, ValueError))
"""


def piped_to_closed_reader(args: list[str], unbuffered: bool = False) -> tuple[int, str]:
    """Run ``args`` with stdout a pipe whose reader is closed before anything is written.

    Buffered, as a user's Python runs (the output fails only when flushed, possibly at exit),
    or unbuffered (``PYTHONUNBUFFERED``: every print fails at once).
    """
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    if unbuffered:
        env["PYTHONUNBUFFERED"] = "1"
    proc = subprocess.Popen(args, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # like `| head -0`: the command is still importing, nothing written yet
    err = proc.stderr.read().decode()
    proc.stderr.close()
    return proc.wait(timeout=300), err


def test_info_into_a_closed_pipe_ends_quietly():
    """``python -m hrc_viz.data info FILE | head`` printed a BrokenPipeError traceback."""
    for unbuffered in (False, True):
        rc, err = piped_to_closed_reader(
            [sys.executable, "-m", "hrc_viz.data", "info", "assets/demo_recordings.npz"], unbuffered
        )
        assert (rc, err) == (EXIT_PIPE, ""), unbuffered


def test_a_closed_pipe_ends_quietly_whatever_the_amount_written():
    # a few lines (they fail only when flushed), many short lines, and lines longer than the buffer
    for lines, width in [(3, 10), (100_000, 10), (50, 100_000)]:
        for unbuffered in (False, True):
            rc, err = piped_to_closed_reader(
                [sys.executable, "-c", SCRIPT, str(lines), str(width)], unbuffered
            )
            assert (rc, err) == (EXIT_PIPE, ""), (lines, width, unbuffered)


def test_another_broken_pipe_is_an_error_with_its_traceback():
    """A broken pipe that is not standard output's must not be taken for ``| head``."""
    proc = subprocess.run(
        [sys.executable, "-c", SCRIPT, "socket"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 1
    assert "Traceback" in proc.stderr and "BrokenPipeError" in proc.stderr
