"""What the browser tests share: a fresh app and browser per test, waiting on conditions, seeing the scene.

Points of the world are found on the page by projecting them with the
camera the browser itself reports to the server (viser's OpenCV convention:
``P_world = R p_camera + t``, +z forward, +y down, vertical ``fov``).
"""

from __future__ import annotations

import os
import shutil
import socket
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
import viser.transforms as tf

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
VIEWPORT = {"width": 900, "height": 600}  # small: software WebGL renders every pixel on the CPU
DEMO = "assets/demo_recordings.npz"
# A browser test that stops getting answers (a renderer that hangs in software WebGL, a
# playwright call that never returns) fails after 240 s, with every thread's stack printed,
# instead of holding the run; that failure, and only that one, gets one more attempt, with a
# fresh browser and app.  A test that fails its checks is not run again.
ON_A_HANG = [
    pytest.mark.timeout(240),
    pytest.mark.flaky(reruns=1, only_rerun=["from pytest-timeout"]),
]


def launch(playwright):
    """Debian's chromium, started from an ordinary thread only.

    A browser started from a real-time thread inherits its priority, and a
    software-rendering chromium at ``SCHED_FIFO`` starves every core, this
    process's timeouts included (a CI run sat at a browser test for 90 minutes
    so): that is a bug elsewhere, failed here by name.
    """
    from hrc_viz.robot.franky import thread_scheduling

    if hasattr(os, "sched_getscheduler") and (now := thread_scheduling())[0] != os.SCHED_OTHER:
        pytest.fail(
            f"the test thread runs at real-time priority (policy {now[0]}, priority {now[1]}); "
            "something it called left it there"
        )
    return playwright.chromium.launch(executable_path=CHROMIUM, args=FLAGS)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_until(condition, timeout: float, what, poll: float = 0.1):
    """Poll ``condition()`` until it returns something truthy (returned), or fail naming ``what``.

    ``what`` is a text, or a function giving it when the wait fails (to show the last state seen).
    """
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > deadline:
            pytest.fail(
                f"timed out after {timeout} s waiting for {what() if callable(what) else what}"
            )
        time.sleep(poll)


def make_app(models=None, lighting: str | None = "plain", cfg=None, **kwargs):
    """The app as app.py makes it, lit by ``app.lighting = lighting`` (None: the shipped config's),
    with the config ``cfg`` (None: the shipped one).

    ``plain`` unless a test says otherwise: in software WebGL it draws about three times the
    frames of the shipped environment light, and every click, key and check of the page waits on
    frames.  The test of what the page draws (the slots' colours) runs under both.
    """
    import dataclasses

    from hrc_viz.config import load_config
    from hrc_viz.data import load
    from hrc_viz.intent.shipped import shipped_models
    from hrc_viz.ui.web import WebApp

    cfg = cfg if cfg is not None else load_config()
    if lighting is not None:
        cfg = dataclasses.replace(cfg, app=dataclasses.replace(cfg.app, lighting=lighting))
    models = models or shipped_models()  # what app.py offers; each loaded only when chosen
    return WebApp(cfg, free_port(), load(ROOT / DEMO), DEMO, models, [DEMO], **kwargs)


def open_page(browser, web):
    page = browser.new_page(viewport=VIEWPORT)
    page.goto(f"http://127.0.0.1:{web.server.get_port()}")
    page.get_by_text("d_s (m)").wait_for(timeout=60_000)  # the GUI arrived over the websocket
    return page


def status_text(page) -> str:
    """The Status panel's text as the page shows it."""
    return page.get_by_text("onset:").first.inner_text()


def shown_time(page) -> float | None:
    """The supervisor time ``t = ... s`` the page's status shows."""
    text = status_text(page)
    if not text.startswith("t = "):
        return None
    return float(text.split()[2])


def client_camera(web):
    """The camera of the one connected browser tab, once it has reported itself."""

    def reported():
        clients = list(web.server.get_clients().values())
        if len(clients) == 1 and clients[0].camera._state.update_timestamp != 0.0:
            return clients[0].camera
        return None

    return wait_until(reported, 30, "the browser to report its camera")


def project(camera, page, points: np.ndarray) -> np.ndarray:
    """Page pixel coordinates (n, 2) of world points (n, 3) m, in the canvas the camera renders."""
    box = page.locator("canvas").first.bounding_box()
    rotation = tf.SO3(np.asarray(camera.wxyz)).as_matrix()
    in_camera = (np.asarray(points, float) - camera.position) @ rotation  # R^T (p - t), row-wise
    f = 0.5 * camera.image_height / np.tan(0.5 * camera.fov)
    u = 0.5 * camera.image_width + f * in_camera[:, 0] / in_camera[:, 2]
    v = 0.5 * camera.image_height + f * in_camera[:, 1] / in_camera[:, 2]
    scale_x, scale_y = box["width"] / camera.image_width, box["height"] / camera.image_height
    return np.stack([box["x"] + u * scale_x, box["y"] + v * scale_y], axis=1)


def screenshot(page, path: Path) -> np.ndarray:
    page.screenshot(path=str(path))
    return cv2.imread(str(path))


def pixel_occupancy(bgr: np.ndarray) -> np.ndarray:
    """Which occupancy colour each BGR pixel of ``bgr`` (..., 3) shows: "robot" (blue),
    "human" (orange) or "" (anything else: a free slot's grey, the table, a trail).

    The slots are seen through the goal area's translucent green box, so every
    colour comes out tinted; only the two that mean "occupied" are told apart.
    Orange has green at about half its red, which keeps a red trail's pixels out.
    """
    b, g, r = (np.asarray(bgr, float)[..., i] for i in range(3))
    return np.where(b > r + 50, "robot", np.where((r > b + 50) & (g > 0.35 * r), "human", ""))


def occupancy_seen(image: np.ndarray, uv: np.ndarray, half: int = 4, share: float = 0.25) -> str:
    """The occupancy a slot drawn around pixel ``uv`` shows: robot, human or free.

    The (2 half + 1)^2 pixels around ``uv`` lie on the slot's sphere at the
    tests' viewport. The hand's last trail ends in a slot and may cross it in a
    band that covers the middle, so the slot is judged by its share of pixels,
    not by the middle one: an occupant's colour on at least ``share`` of them,
    and on more than the other's, is what a person sees there; else free.
    """
    u, v = (int(round(c)) for c in uv)
    seen = pixel_occupancy(image[v - half : v + half + 1, u - half : u + half + 1])
    robot, human = np.mean(seen == "robot"), np.mean(seen == "human")
    if max(robot, human) < share:
        return "free"
    return "robot" if robot > human else "human"
