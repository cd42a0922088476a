"""A worker's session as a camera would give it, for the tests of tracking, the app's camera and the page.

:func:`session` is the fingertip's path at 30 Hz (rests, a reach to slot_4,
back, a reach to slot_2, back); :func:`table_recording` writes it as an RGB-D
recording whose frame i holds i in its first pixel, and :class:`TableTracker`
reads each frame's fingertip from the table (a stand-in for MediaPipe, exact
and fast; a NaN row is a frame without a hand).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hrc_viz.perception.camera import Camera, intrinsic_matrix
from hrc_viz.perception.recording import Recording


def session(cfg) -> np.ndarray:
    """A worker's hand at 30 Hz: rest, a reach to slot_4, back, rest, a reach to slot_2, back."""
    start = np.asarray(cfg.workcell.start_area.center, float)
    slot = [np.asarray(s.position, float) + [0, 0, 0.02] for s in cfg.workcell.slots]
    legs = [(start, 8), (slot[3], 15), (slot[3], 6), (start, 15), (start, 8), (slot[1], 15)]
    legs += [(slot[1], 6), (start, 12)]
    stream, here = [np.tile(start, (8, 1))], start
    for to, n in legs:
        stream.append(np.linspace(here, to, n + 1)[1:])
        here = to
    return np.concatenate(stream)


class TableTracker:
    """Frame i's fingertip is ``positions[i]``, i read from the frame's first pixel; NaN: no hand."""

    def __init__(self, positions: np.ndarray) -> None:
        self.positions = positions
        self.closed = False

    def track(self, color, depth):
        point = self.positions[int(color[0, 0, 0])]
        return None if np.isnan(point).any() else point.copy()

    def close(self) -> None:
        self.closed = True


def table_recording(positions: np.ndarray, path: Path, rate_hz: float = 30.0) -> Path:
    """An RGB-D recording of ``len(positions)`` (< 256) tiny frames, frame i holding i, at ``rate_hz``."""
    n = len(positions)
    assert n < 256, "a frame's index is kept in one byte"
    frames = np.broadcast_to(np.arange(n, dtype=np.uint8)[:, None, None, None], (n, 4, 4, 3))
    cam = Camera.identity_pose(intrinsic_matrix(600, 600, 2, 2))
    depth = np.zeros((n, 4, 4), np.uint16)
    Recording(frames.copy(), depth, 0.001, cam, np.arange(n) / rate_hz).save(path)
    return path


FINGERTIP = (
    303.0,
    98.0,
)  # px, the index fingertip in tests/data/hand.jpg (its README: about (303, 98))


def overhead_camera() -> Camera:
    """A camera 1 m above the middle of the cell, looking straight down, 400 x 480 px."""
    R = np.diag([1.0, -1.0, -1.0])  # camera z down, x along the world's x
    above = np.array([-0.03, 0.01, 1.0])
    return Camera(intrinsic_matrix(250.0, 250.0, 200.0, 200.0), R, -R @ above)


def photo_recording(positions: np.ndarray, path: Path, photo: np.ndarray) -> Camera:
    """An RGB-D recording of the real hand photo, pasted (at half size) so that its fingertip is seen
    where each of ``positions`` is, with a flat depth at that point's distance; a NaN row is a frame
    without a hand.  Returns the camera, whose calibration the recording carries."""
    import cv2

    camera = overhead_camera()
    small = cv2.resize(photo, None, fx=0.5, fy=0.5, interpolation=cv2.INTER_AREA)
    tip = np.array(FINGERTIP) * 0.5
    h, w = 480, 400
    frames = np.full((len(positions), h, w, 3), 255, np.uint8)
    depth = np.zeros((len(positions), h, w), np.uint16)
    for i, p in enumerate(positions):
        if np.isnan(p).any():
            continue
        (u, v), z = camera.project(p)
        x0, y0 = int(round(u - tip[0])), int(round(v - tip[1]))
        xs, ys = (
            slice(max(x0, 0), min(x0 + small.shape[1], w)),
            slice(max(y0, 0), min(y0 + small.shape[0], h)),
        )
        frames[i, ys, xs] = small[ys.start - y0 : ys.stop - y0, xs.start - x0 : xs.stop - x0]
        depth[i] = int(round(z * 1000))
    Recording(frames, depth, 0.001, camera, np.arange(len(positions)) / 30.0).save(path)
    return camera
