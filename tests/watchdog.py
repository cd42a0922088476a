"""A pytest plugin: the last line of defence against a test that hangs.

pytest-timeout (``timeout`` in pyproject.toml) fails a test that runs too long
by raising in it, and the run goes on.  A raise cannot end every hang: code
that blocks after it (a browser that no longer answers its driver, a thread
that never joins) would still hold the run.  So each test, its setup and
teardown included, also arms :func:`faulthandler.dump_traceback_later`
``watchdog_grace_s`` after pytest-timeout's limit: if the test is still
running then, every thread's stack goes to the terminal's stderr and the
process exits with status 1, a failed run in minutes instead of a CI run
held until its own limit.
"""

from __future__ import annotations

import faulthandler
import os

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


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    limit = limit_s(item)
    if limit > 0:
        grace = float(item.config.getini("watchdog_grace_s"))
        fd = item.config.stash[_STDERR_FD]
        faulthandler.dump_traceback_later(limit + grace, exit=True, file=fd)
    try:
        yield
    finally:
        if limit > 0:
            faulthandler.cancel_dump_traceback_later()
