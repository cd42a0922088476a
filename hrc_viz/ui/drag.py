"""Dragging the virtual hand with the mouse: the pointer's ray onto the table plane, or straight up and down.

viser reports a drag as the pointer projected onto a camera-aligned plane
through the grabbed point (``end_position``).  A person dragging a hand over
a table expects it to slide along the table at its height, so the ray from
the camera through that point is intersected with the horizontal plane of
the hand's height; with Shift held the hand moves only up and down, by the
pointer's height on the camera-aligned plane.
"""

from __future__ import annotations

import numpy as np

MIN_HEIGHT = 0.0  # m, the table top: the hand is never dragged into the table
MAX_REACH = (
    2.0  # m from the camera along the table: a ray almost parallel to the table goes no farther
)


def on_table_plane(
    camera_position: np.ndarray, pointer: np.ndarray, height: float
) -> np.ndarray | None:
    """Where the ray from ``camera_position`` through ``pointer`` (3,) m meets the plane z = ``height``.

    ``None`` when the ray does not go down to (or up to) that plane in front
    of the camera; the point is kept within ``MAX_REACH`` of the camera in xy.
    """
    camera = np.asarray(camera_position, float)
    direction = np.asarray(pointer, float) - camera
    if abs(direction[2]) < 1e-9:
        return None
    s = (height - camera[2]) / direction[2]
    if s <= 0.0:
        return None
    point = camera + s * direction
    xy = point[:2] - camera[:2]
    distance = float(np.linalg.norm(xy))
    if distance > MAX_REACH:
        point[:2] = camera[:2] + xy * (MAX_REACH / distance)
    point[2] = height
    return point


def vertical(hand: np.ndarray, pointer: np.ndarray, grab_offset: float) -> np.ndarray:
    """The hand moved only in height, to the pointer's height less the grab point's offset above the centre."""
    out = np.array(hand, float)
    out[2] = max(MIN_HEIGHT, float(pointer[2]) - grab_offset)
    return out
