"""A pytest plugin: under CI (the ``CI`` environment variable set), a skipped test is a failure.

On a developer's machine a test may skip with a reason when its browser,
package or file is missing; in CI ``.ci/run`` installs everything, so a skip
there means a missing install step, and a green run must not hide it.
"""

from __future__ import annotations

import os

import pytest


def _in_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


# trylast: the innermost wrapper, so that the others (pytest-rerunfailures deciding whether a
# failure earns another attempt) see the failure, not the skip
@pytest.hookimpl(hookwrapper=True, trylast=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if report.skipped and _in_ci() and not hasattr(report, "wasxfail"):
        reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)
        report.outcome = "failed"
        report.longrepr = f"skipped under CI, where everything a test needs is installed: {reason}"
