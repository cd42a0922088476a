"""Running totals of one supervisor run: parts, conflicts, and the safety figures over every 1 kHz control step."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class Metrics:
    """Running totals of one supervisor run (seconds unless stated)."""

    time: float = 0.0
    min_distance: float = math.inf  # m, hand-TCP, over every control step with a seen hand
    time_below_d_u: float = 0.0
    max_speed_below_d_u: float = 0.0  # m/s, TCP speed while the hand was within d_u
    slowed_time: float = 0.0  # k_tau < 1
    stopped_time: float = 0.0  # k_tau = 0 or a stand-still factor (< 1e-3)
    waiting_time: float = 0.0  # robot with no free slot
    switches: int = 0
    robot_parts: int = 0
    human_parts: int = 0
    conflicts: int = 0  # a part that could not go where its agent took it
    casting_models: int = 0
    tracking_stops: int = 0
    frames_dropped: int = 0  # samples a live camera missed: dropped while the tracker was busy,
    frames_unmade: int = 0  # or, of those, never made (the camera ran below its rate)

    def measure_distance(
        self,
        hand: np.ndarray,
        path: np.ndarray | None,
        tcp: np.ndarray,
        n_steps: int,
        dt: float,
        d_u: float,
    ) -> None:
        """One hand sample: ``path`` (n_steps, 3) m the TCP went through, or ``None`` if it stood at ``tcp``."""
        points = path if path is not None else tcp[None]
        d = np.linalg.norm(points - hand, axis=1)
        self.min_distance = min(self.min_distance, float(d.min()))
        below = d < d_u
        if below.any():
            steps = n_steps if path is None else int(below.sum())
            self.time_below_d_u += steps * dt
            if path is not None and len(path) > 1:
                speed = np.linalg.norm(np.diff(path, axis=0), axis=1) / dt
                fastest = float(speed[below[1:]].max(initial=0.0))
                self.max_speed_below_d_u = max(self.max_speed_below_d_u, fastest)
