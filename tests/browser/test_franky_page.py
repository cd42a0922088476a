"""The web page with the robot driven through franky (franky-sim as its own process): connection and faults shown.

On this 2-core machine the software-rendered browser starves the simulator,
so this test checks what the page says, not how well the arm tracks
(``tests/test_franky.py`` does that without a browser).  Starved, the loop
comes late, the watchdog holds the arm, and franky-sim's arm swings after a
hold (README, Driving a Franka).  At the taught motion's full speed a joint
reached its speed limit in 3 of 27 runs here (0.22-1.03 of it) and the speed
check stopped the arm.  Two of them, with the loop started before the
browser, failed the test, as one CI run did (stopped before the page showed
it connected).  So the arm moves here once the page is up, at half the taught
motion's speed: the fastest joint at 0.07-0.18 of its limit in 12 runs, with
0-4 holds a run.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
from page_tools import (
    CHROMIUM,
    ON_A_HANG,
    launch,
    make_app,
    open_page,
    shown_time,
    status_text,
    wait_until,
)

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        not Path(CHROMIUM).exists(),
        reason="Debian's chromium is not installed (.ci/run installs it)",
    ),
    *ON_A_HANG,
]


def test_the_page_shows_the_franka_connected_moving_and_then_stopped(tmp_path):
    pytest.importorskip(
        "franky", reason="the franky extra is not installed (make test installs it)"
    )
    from playwright.sync_api import sync_playwright

    from hrc_viz.config import load_config
    from hrc_viz.robot import Pose, taught_motions
    from hrc_viz.robot.franky import FrankyRobot
    from hrc_viz.robot.franky_sim import SimProcess

    cfg = load_config()  # the taught motion over twice its time: half its joint speeds
    cfg = dataclasses.replace(
        cfg, robot=dataclasses.replace(cfg.robot, taught_duration=2 * cfg.robot.taught_duration)
    )
    slow = dataclasses.replace(cfg.robot.franky, state_timeout=5.0)  # a starved simulator is slow
    motions = taught_motions(cfg)
    with SimProcess(log=tmp_path / "sim.log") as sim:
        robot = FrankyRobot(
            sim.host, cfg, Pose(motions.pick_position, motions.pick_orientation), fcfg=slow
        )
        web = make_app(robot=robot, cfg=cfg)
        try:
            with sync_playwright() as p:
                browser = launch(p)
                page = open_page(browser, web)
                web.loop.start()  # once the page is up (the docstring)
                label = f"franky://{sim.host}: connected"
                wait_until(lambda: label in status_text(page), 30, lambda: status_text(page))
                wait_until(lambda: (shown_time(page) or 0.0) > 1.0, 60, lambda: status_text(page))
                assert robot.commands > 0
                sim.kill()  # the robot vanishes mid-session
                stopped = wait_until(
                    lambda: "stopped" in (t := status_text(page)) and t,
                    30,
                    lambda: status_text(page),
                )
                assert f"Franka at {sim.host}" in stopped and "the robot is stopped" in stopped
                assert not web.loop.state.playing  # the loop stopped with it
                browser.close()
        finally:
            web.loop.stop()
            web.server.stop()
            robot.close()
