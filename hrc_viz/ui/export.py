"""Export a replay as a ``.viser`` recording and a self-contained ``.html`` page that plays it offline.

The scene of the web app (workcell, Panda, hand trail, slots) is recorded
with viser's scene serializer while the supervisor runs the replay on a
simulated clock, one ``insert_sleep`` per hand sample, so the recording plays
at real time.  The ``.html`` is viser's own client page with the recording
embedded (``window.__VISER_EMBED_DATA__``): open it in a browser, no server
and no network needed.  The ``.viser`` file plays in viser's client with
``?playbackPath=URL``.
"""

from __future__ import annotations

import base64
import socket
from pathlib import Path

import numpy as np
import viser

CLIENT_PAGE = Path(viser.__file__).parent / "client" / "build" / "index.html"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def embed_html(recording: bytes) -> str:
    """viser's client page with ``recording`` embedded, so it plays from a file."""
    if not CLIENT_PAGE.is_file():
        raise FileNotFoundError(f"viser's client page is missing: {CLIENT_PAGE}")
    page = CLIENT_PAGE.read_text()
    data = base64.b64encode(recording).decode("ascii")
    script = f'<script>window.__VISER_EMBED_DATA__ = "{data}";</script>'
    head = page.index("<script")
    return page[:head] + script + page[head:]


def export_replay(
    cfg,
    replay,
    replay_name: str,
    trajectory: int | None,
    model_files: dict,
    model: str,
    out: Path,
    max_seconds: float = 600.0,
) -> tuple[Path, Path, float]:
    """Record the replay (all trajectories, or one) to ``out`` (.viser) and ``out``.html; returns paths and seconds."""
    from hrc_viz.ui.web import WebApp

    out = Path(out)
    if out.suffix != ".viser":
        raise ValueError(f"{out}: the recording's name must end in .viser")
    app = WebApp(cfg, _free_port(), replay, replay_name, model_files, [replay_name], model=model)
    try:
        loop = app.loop
        if trajectory is not None:
            loop.send("trajectory", trajectory)
            loop.apply_commands()
        serializer = app.server.get_scene_serializer()
        period = 1.0 / loop.source.rate_hz
        while not loop.replay_finished() and loop.supervisor.t < max_seconds:
            loop.tick()
            serializer.insert_sleep(period)
        # the robot's last cycle, with the worker's hand resting in the start area
        rest = np.array(cfg.workcell.start_area.center, float)
        while not loop.robot_resting() and loop.supervisor.t < max_seconds:
            loop.tick(hand_override=rest)
            serializer.insert_sleep(period)
        seconds = loop.supervisor.t
        recording = serializer.serialize()
    finally:
        app.server.stop()
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(recording)
    html = out.with_suffix(".html")
    html.write_text(embed_html(recording))
    return out, html, seconds
