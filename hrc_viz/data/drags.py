"""Scripted mouse drags of the web app's hand: which model to choose when a person drags it.

In the web app a person grabs the hand sphere and drags it over the table at
its height (``hrc_viz/ui/drag.py``): no lift, no lowering into the slot, a
path as straight or as bowed as the wrist makes it, at the pace of a mouse.
That is unlike the synthetic workers' reaches every shipped model learnt
from.  ``mouse_drags`` makes such drags, one grid of them per slot, so that
``python -m hrc_viz.intent evaluate`` can say beforehand what a model tells
the robot when the hand is dragged (README, *The web app*).

Each drag rests at the start area's centre (where the app's hand starts) for
``REST_BEFORE`` s, goes to its slot's xy at the start's height, for every
combination of ``DURATIONS`` (s), ``PROFILES`` and ``BOWS`` (m, sideways at
mid-path, positive to the left of the direction of travel), with the
pointer's jitter (``JITTER_M``, a Gaussian per sample in x and y), and rests
there for ``REST_AFTER`` s.  These are a model of a drag, not recordings of
people dragging.
"""

from __future__ import annotations

import numpy as np

from hrc_viz.config import WorkcellConfig
from hrc_viz.data.format import Dataset, from_trajectories

DURATIONS = (1.0, 1.5, 2.0, 3.0)  # s, start to slot
PROFILES = ("minimum-jerk", "constant")  # the speed along the path; constant ramps up and down
BOWS = (-0.04, 0.0, 0.04)  # m, sideways at mid-path
RAMP_S = 0.15  # s, the constant profile's ramp at each end
JITTER_M = 0.001  # m, the pointer's jitter per sample (x, y)
REST_BEFORE = 0.3  # s
REST_AFTER = 0.2  # s


def progress(profile: str, n: int, duration: float) -> np.ndarray:
    """How far along the path (0..1) at each of ``n`` samples over ``duration`` s."""
    s = np.linspace(0.0, 1.0, n)
    if profile == "minimum-jerk":
        return 10 * s**3 - 15 * s**4 + 6 * s**5
    if profile == "constant":
        ramp = min(RAMP_S / duration, 0.5)
        speed = np.clip(np.minimum(s, 1.0 - s) / ramp, 0.0, 1.0)
        along = np.concatenate([[0.0], np.cumsum((speed[1:] + speed[:-1]) / 2)])
        return along / along[-1]
    raise ValueError(f"profile must be one of {', '.join(PROFILES)}, got {profile!r}")


def mouse_drags(cell: WorkcellConfig, rate_hz: float, seed: int = 0) -> Dataset:
    """Every slot x duration x profile x bow, in that order, as one dataset (labels: the slot)."""
    if not rate_hz > 0.0:
        raise ValueError(f"rate_hz must be > 0, got {rate_hz}")
    rng = np.random.default_rng([seed, 0xD7A6])
    start = np.array(cell.start_area.center, float)
    paths, labels = [], []
    for k, slot in enumerate(cell.slots):
        end = np.array([slot.position[0], slot.position[1], start[2]])
        way = end - start
        left = np.array([-way[1], way[0], 0.0]) / np.linalg.norm(way[:2])
        for duration in DURATIONS:
            for profile in PROFILES:
                for bow in BOWS:
                    n = int(round(duration * rate_hz)) + 1
                    u = progress(profile, n, duration)
                    path = start + u[:, None] * way + (bow * np.sin(np.pi * u))[:, None] * left
                    path[:, :2] += rng.normal(0.0, JITTER_M, (n, 2))
                    before = np.repeat(path[:1], int(round(REST_BEFORE * rate_hz)), axis=0)
                    after = np.repeat(path[-1:], int(round(REST_AFTER * rate_hz)), axis=0)
                    paths.append(np.vstack([before, path, after]))
                    labels.append(k)
    names = [slot.name for slot in cell.slots]
    return from_trajectories(paths, labels, names, rate_hz)
