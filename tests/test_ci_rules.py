"""The suite's own rules, the plugins each run on a tiny test file in a fresh pytest.

``ci_rules``: a skip fails under CI (with and without ``CI`` set).  ``watchdog``: a
test that blocks past pytest-timeout's raise, or in a teardown after a failure, ends
the run with its stack.  The browser tests' own: a hang gets one more attempt, a
failed check none, and no browser starts from a real-time thread.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

TESTS = Path(__file__).resolve().parent


def inner_pytest(
    tmp_path: Path, source: str, *args: str, ci: str | None = None, timeout: float = 120
) -> subprocess.CompletedProcess:
    """A fresh pytest on ``source`` (as test_one.py) in ``tmp_path``, with ``CI`` set only to ``ci``."""
    (tmp_path / "test_one.py").write_text(source)
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    env["PYTHONPATH"] = str(TESTS)
    if ci is not None:
        env["CI"] = ci
    return subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *args],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


SKIPS = """import pytest

@pytest.mark.skipif(True, reason='chromium is not installed')
# the browser tests' rerun rule: a skip failed under CI is no hang, and gets no rerun
@pytest.mark.flaky(reruns=1, only_rerun=['from pytest-timeout'])
def test_needs_a_browser():
    pass

def test_plain():
    assert 1 + 1 == 2
"""


def run_pytest(tmp_path: Path, ci: str | None) -> subprocess.CompletedProcess:
    # loaded as tests/conftest.py loads it (after the installed plugins), not by -p (before them)
    (tmp_path / "conftest.py").write_text('pytest_plugins = ["ci_rules"]\n')
    return inner_pytest(tmp_path, SKIPS, "test_one.py", ci=ci)


def test_a_skip_is_a_skip_on_a_developers_machine(tmp_path):
    proc = run_pytest(tmp_path, ci=None)
    assert proc.returncode == 0, proc.stdout
    assert "1 passed, 1 skipped" in proc.stdout


def test_a_skip_fails_under_ci_and_names_its_reason(tmp_path):
    proc = run_pytest(tmp_path, ci="true")
    assert proc.returncode == 1, proc.stdout
    assert "skipped under CI" in proc.stdout and "chromium is not installed" in proc.stdout
    last = proc.stdout.splitlines()[-1]
    assert "1 passed" in last and "skipped" not in last and "rerun" not in last, last


def test_the_suite_itself_runs_under_both_rules(pytestconfig):
    # the plugins count only if tests/conftest.py loads them (it once did not)
    for name in ("ci_rules", "watchdog"):
        assert pytestconfig.pluginmanager.has_plugin(name), name
    assert float(pytestconfig.getini("timeout")) > 0  # pytest-timeout is installed and set


HANGS = """import time
import pytest


@pytest.fixture
def browser():
    yield
    time.sleep(60)  # what a browser that no longer answers does to its fixture's teardown


@pytest.mark.timeout(1)
def test_blocks_on():
    try:
        time.sleep(60)
    finally:  # code that blocks on after pytest-timeout's raise
        time.sleep(60)


@pytest.mark.timeout(1)
def test_times_out_then_its_teardown_blocks(browser):
    time.sleep(60)


@pytest.mark.timeout(2)
def test_fails_its_check_then_its_teardown_blocks(browser):
    assert 1 + 1 == 3
"""


def run_hang(tmp_path: Path, name: str, grace_s: int = 1) -> subprocess.CompletedProcess:
    # without the watchdog each of these takes 60 s or more
    args = ("-p", "watchdog", "-o", f"watchdog_grace_s={grace_s}", f"test_one.py::{name}")
    return inner_pytest(tmp_path, HANGS, *args, timeout=100)


def test_a_test_that_blocks_past_its_timeout_ends_the_run_with_its_stack(tmp_path):
    start = time.monotonic()
    proc = run_hang(tmp_path, "test_blocks_on")
    assert time.monotonic() - start < 30
    assert proc.returncode != 0
    assert "Timeout" in proc.stderr and "test_blocks_on" in proc.stderr, proc.stderr


def test_a_teardown_that_blocks_after_a_failure_ends_the_run_too(tmp_path):
    # a failure (pytest-timeout's raise, or a failed check) makes pytest's own faulthandler
    # plugin cancel every pending dump; the watchdog must still end the teardown's hang
    for name, within_s in (
        ("test_times_out_then_its_teardown_blocks", 1 + 1),
        ("test_fails_its_check_then_its_teardown_blocks", 2 + 1),
    ):
        start = time.monotonic()
        proc = run_hang(tmp_path, name)
        took = time.monotonic() - start
        assert proc.returncode != 0, proc.stdout
        assert "Timeout" in proc.stderr and "in browser" in proc.stderr, proc.stderr
        assert took < within_s + 20, (name, took)


RERUN = """import threading
import time
from pathlib import Path

import pytest

ON_A_HANG = [pytest.mark.timeout(1), pytest.mark.flaky(reruns=1, only_rerun=["from pytest-timeout"])]


@pytest.mark.parametrize("name", ["hangs_once"])
@ON_A_HANG[0]
@ON_A_HANG[1]
def test_hangs_the_first_time(name, tmp_path_factory):
    seen = Path(__file__).with_name(name)
    if not seen.exists():
        seen.write_text("1")
        threading.Thread(target=time.sleep, args=(5,), name="server", daemon=True).start()
        time.sleep(30)  # a browser that stops answering, the first time only


@ON_A_HANG[0]
@ON_A_HANG[1]
def test_fails_its_check():
    assert 1 + 1 == 3
"""


def test_a_hang_gets_one_more_attempt_and_a_failed_check_none(tmp_path):
    # the browser tests' rule (tests/browser/page_tools.py ON_A_HANG), on a tiny file
    from browser.page_tools import ON_A_HANG

    assert [m.name for m in ON_A_HANG] == ["timeout", "flaky"]
    assert ON_A_HANG[1].kwargs == {"reruns": 1, "only_rerun": ["from pytest-timeout"]}
    args = ("-p", "watchdog", "-o", "timeout_func_only=true", "test_one.py")
    proc = inner_pytest(tmp_path, RERUN, *args, timeout=60)
    last = proc.stdout.strip().splitlines()[-1]
    assert "1 failed, 1 passed, 1 rerun" in last, proc.stdout
    # the hang's stacks are printed before its second attempt: the test's own, the other threads'
    assert "a hang gets another attempt" in proc.stdout and "time.sleep(30)" in proc.stdout
    assert "Stack of server" in proc.stdout, proc.stdout


def test_a_browser_is_never_started_from_a_real_time_thread():
    import threading

    import pytest
    from browser.page_tools import launch

    if os.geteuid() != 0:
        pytest.skip("only root may raise a thread to real time here")
    raised: list[BaseException] = []

    def at_real_time():
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))  # this thread only
        try:
            launch(None)  # fails before it would touch playwright
        except BaseException as exc:  # pytest.fail raises an outcome, not an Exception
            raised.append(exc)

    thread = threading.Thread(target=at_real_time)
    thread.start()
    thread.join()
    assert raised and "runs at real-time priority (policy 1, priority 1)" in str(raised[0])
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # the test's own thread was left alone


def test_a_slot_is_judged_by_its_share_of_pixels_so_a_trail_across_its_middle_leaves_it_occupied():
    # the browser's slot-colour check (tests/browser/page_tools.py occupancy_seen): stop 48's CI
    # saw a worker's slot as free when the hand's last trail crossed the middle of its patch
    import numpy as np
    from browser.page_tools import occupancy_seen

    def slot(colour, band=None):  # BGR: a shaded disc of radius 7 on the goal box's green-grey
        image = np.full((40, 40, 3), (170, 200, 165), np.uint8)
        v, u = np.mgrid[:40, :40]
        disc = (u - 20) ** 2 + (v - 20) ** 2 <= 49
        image[disc] = colour
        if band is not None:  # a trail 4 px wide through the middle
            image[(np.abs((u - 20) - (v - 20)) <= 2) & (np.abs(u - 20) <= 12)] = band
        return image

    orange, blue, grey = (40, 120, 200), (200, 110, 50), (170, 175, 170)
    green_trail, red_trail = (140, 191, 125), (45, 45, 210)
    assert occupancy_seen(slot(orange, green_trail), (20, 20)) == "human"
    assert occupancy_seen(slot(blue, green_trail), (20, 20)) == "robot"
    assert occupancy_seen(slot(grey, red_trail), (20, 20)) == "free"  # a red trail is not orange
    assert occupancy_seen(slot(grey), (20, 20)) == "free"
    # the median of the middle 5 x 5 pixels, as before, reads the first one as free
    patch = slot(orange, green_trail)[18:23, 18:23].reshape(-1, 3)
    b, _, r = np.median(patch, axis=0)
    assert abs(r - b) < 50
