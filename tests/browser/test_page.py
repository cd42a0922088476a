"""The web page in a real browser (Debian's chromium via playwright), checked through the supervisor's state."""

from __future__ import annotations

import shutil
import socket
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        not Path(CHROMIUM).exists(),
        reason="Debian's chromium is not installed (.ci/run installs it)",
    ),
]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(condition, timeout: float, what: str) -> None:
    deadline = time.time() + timeout
    while time.time() < deadline:
        if condition():
            return
        time.sleep(0.2)
    pytest.fail(f"timed out after {timeout} s waiting for {what}")


@pytest.fixture(scope="module")
def web():
    from hrc_viz.config import load_config
    from hrc_viz.data import load
    from hrc_viz.ui.web import WebApp

    demo = "assets/demo_recordings.npz"
    app = WebApp(
        load_config(),
        free_port(),
        load(ROOT / demo),
        demo,
        {"lstm": ROOT / "models" / "lstm.pt"},
        [demo],
    )
    app.loop.start()
    yield app
    app.loop.stop()
    app.server.stop()


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        yield b
        b.close()


def open_page(browser, web):
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    page.goto(f"http://127.0.0.1:{web.server.get_port()}")
    page.get_by_text("d_s (m)").wait_for(timeout=60_000)  # the GUI arrived over the websocket
    return page


def test_page_loads_connects_and_shows_the_panels(browser, web):
    page = open_page(browser, web)
    for label in (
        "Status",
        "Hand",
        "Safety",
        "Robot DMPs",
        "Model",
        "d_u (m)",
        "alpha_x",
        "K_p",
        "Intention model",
    ):
        assert page.get_by_text(label, exact=True).count() >= 1, label
    assert page.get_by_role("slider").count() == 5  # speed, d_s, d_u, alpha_x, K_p
    page.close()


def test_moving_the_d_s_slider_changes_the_supervisor(browser, web):
    page = open_page(browser, web)
    before = web.loop.supervisor.safety.d_s
    thumb = page.get_by_role("slider").nth(1)
    assert float(thumb.get_attribute("aria-valuenow")) == pytest.approx(before)
    thumb.evaluate("element => element.focus()")
    for _ in range(3):
        page.keyboard.press("ArrowRight")
    wait_for(
        lambda: web.loop.supervisor.safety.d_s > before + 0.005,
        15,
        "d_s to change in the supervisor",
    )
    page.close()


def test_replay_moves_the_robot_fills_slots_and_draws(browser, web, tmp_path):
    from hrc_viz.policy import Occupant

    web.loop.send("speed", 4.0)
    page = open_page(browser, web)
    sup = lambda: web.loop.supervisor  # noqa: E731 (the loop may start a fresh supervisor on reset)
    goals = set()

    def progressed() -> bool:
        goals.add(sup().goal)
        kinds = {e["event"] for e in sup().events}
        return "robot_place" in kinds and "human_place" in kinds and len(goals - {None}) >= 2

    wait_for(progressed, 90, "robot goal changes and placements")
    web.loop.send("play", False)
    time.sleep(0.5)  # the loop thread has applied the pause
    expected = [
        Occupant.FREE
    ] * 4  # occupancy as the events since the last new casting model tell it
    for e in sup().events:
        if e["event"] == "new_casting_model":
            expected = [Occupant.FREE] * 4
        elif e["event"] in ("robot_place", "human_place"):
            expected[e["slot"]] = Occupant.ROBOT if e["event"] == "robot_place" else Occupant.HUMAN
    assert list(sup().occupancy.slots) == expected
    time.sleep(1.0)  # the page catches up with the paused scene
    shot = tmp_path / "page.png"
    page.screenshot(path=str(shot))
    import cv2

    canvas = cv2.imread(str(shot))[80:850, 40:900]  # left of the control panel
    assert (
        len(np.unique(canvas.reshape(-1, 3), axis=0)) > 200
    )  # robot, table, boxes, trail: not blank
    page.close()
    web.loop.send("speed", 1.0)
    web.loop.send("play", True)


def test_two_tabs_share_the_session_and_closing_one_leaves_the_other(browser, web):
    first, second = open_page(browser, web), open_page(browser, web)
    first.close()
    status = second.get_by_text("onset:").first
    before = status.inner_text()
    wait_for(
        lambda: status.inner_text() != before, 20, "the remaining tab's status to keep updating"
    )
    assert web.loop._thread.is_alive()
    second.close()


def test_exported_page_plays_offline(browser, tmp_path):
    import subprocess
    import sys

    out = tmp_path / "demo.viser"
    proc = subprocess.run(
        [sys.executable, "app.py", "--export-viser", str(out), "--trajectory", "0"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    page = browser.new_page(viewport={"width": 1000, "height": 700})
    page.goto(out.with_suffix(".html").as_uri())
    time.sleep(6.0)  # the embedded recording plays from the file: no server, no network
    shot = tmp_path / "play.png"
    page.screenshot(path=str(shot))
    page.close()
    import cv2

    canvas = cv2.imread(str(shot))[100:640, 100:900]
    assert len(np.unique(canvas.reshape(-1, 3), axis=0)) > 200
