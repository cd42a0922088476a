"""A pytest plugin: the last line of defence against a test that hangs.

pytest-timeout (``timeout`` in pyproject.toml) fails a test function that
runs too long by raising in it, and the run goes on.  A raise cannot end
every hang: code that blocks after it, or in a fixture's setup or teardown
(a browser that no longer answers its driver, a thread that never joins),
would still hold the run.  So each attempt at a test, from its setup to its
teardown, also arms :func:`faulthandler.dump_traceback_later`
``watchdog_grace_s`` after pytest-timeout's limit: if the attempt is still
running then, every thread's stack goes to the terminal's stderr and the
process exits with status 1, a failed run in minutes instead of a CI run
held until its own limit.

Nothing in the process can help where real-time threads starve every core:
the watchdog's own thread then never runs.  That is how a CI run once sat at
a browser test for 90 minutes (libfranka had left the test's thread at
``SCHED_FIFO`` 99, and the chromium it started spun at that priority); the
robot adapter now gives its caller's scheduling back, and the browser
fixtures refuse to start chromium from a real-time thread.
"""

from __future__ import annotations

import faulthandler
import os
import time

import pytest

_STDERR_FD = pytest.StashKey[int]()


def pytest_addoption(parser):
    parser.addini(
        "watchdog_grace_s",
        "seconds past a test's pytest-timeout limit before the whole run is ended",
        default="120",
    )


def pytest_configure(config):
    # output capture is suspended while plugins configure: fd 2 is still the terminal here
    config.stash[_STDERR_FD] = os.dup(2)


def pytest_unconfigure(config):
    fd = config.stash.get(_STDERR_FD, None)
    if fd is not None:
        os.close(fd)


def limit_s(item) -> float:
    """pytest-timeout's limit for ``item``: its marker, else ``--timeout``, else the ini; 0: none."""
    marker = item.get_closest_marker("timeout")
    if marker is not None and marker.args:
        return float(marker.args[0])
    value = item.config.getoption("timeout", None)
    if value is None:
        try:
            value = item.config.getini("timeout")
        except ValueError:  # pytest-timeout is not installed: no limit to add a grace to
            return 0.0
    return float(value or 0)


_DEADLINE = pytest.StashKey[float | None]()  # when the attempt in progress ends the run


def _arm(config, seconds: float) -> None:
    faulthandler.dump_traceback_later(max(seconds, 0.001), exit=True, file=config.stash[_STDERR_FD])


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_setup(item):
    # armed at each attempt's setup: a rerun is a new attempt, with the whole limit again
    limit = limit_s(item)
    if limit > 0:
        deadline = time.monotonic() + limit + float(item.config.getini("watchdog_grace_s"))
        item.config.stash[_DEADLINE] = deadline
        _arm(item.config, deadline - time.monotonic())
    yield


@pytest.hookimpl(trylast=True)
def pytest_exception_interact(node, call, report):
    # pytest's own faulthandler plugin cancels every later dump when a test fails (pytest-timeout's
    # raise included), which would leave the teardown that follows, where a hang is likeliest,
    # unguarded: the watchdog is armed again, for what is left of the attempt's time
    deadline = node.config.stash.get(_DEADLINE, None)
    if deadline is not None:
        _arm(node.config, deadline - time.monotonic())


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    # disarmed once the test is done with: its last attempt, reports and reruns' bookkeeping
    yield
    faulthandler.cancel_dump_traceback_later()
    item.config.stash[_DEADLINE] = None


def pytest_runtest_logreport(report):
    # pytest-rerunfailures shows a rerun attempt as one letter; a hang's traceback is what
    # tells why it hung, so it is printed whole, with the output the attempt captured (where
    # pytest-timeout printed the other threads' stacks)
    if report.outcome == "rerun" and report.when == "call":
        print(f"\n{report.nodeid}: a hang gets another attempt; where it hung:")
        print(report.longreprtext)
        for what, text in (("stdout", report.capstdout), ("stderr", report.capstderr)):
            if text:
                print(f"--- its captured {what} ---\n{text}")
