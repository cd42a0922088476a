"""Benchmark rows of the DMP module: one combined position + orientation step, a switch, a fit."""

from __future__ import annotations

import numpy as np

from hrc_viz import quaternion as quat
from hrc_viz.bench import Row, bench, median_time
from hrc_viz.dmp import CartesianDMP, switch_state
from hrc_viz.dmp.demos import reach_demo


def _demo(goal: np.ndarray, yaw: float, duration: float = 2.0) -> CartesianDMP:
    q_goal = quat.from_axis_angle([0.0, 0.0, 1.0], yaw)
    return CartesianDMP.fit(*reach_demo([0.6, 0.05, 0.1], goal, quat.IDENTITY, q_goal, duration))


@bench("dmp")
def dmp_rows() -> list[Row]:
    a = _demo(np.array([0.09, 0.27, 0.03]), 1.0)
    b = _demo(np.array([0.24, 0.12, 0.03]), -0.8, 1.6)
    state = a.initial_state()
    for _ in range(500):
        state = a.step(state, 1e-3)
    step = median_time(lambda: a.step(state, 1e-3), number=2000)
    switch = median_time(lambda: switch_state(state, a, b), number=500)
    advance = median_time(lambda: a.advance(state, 1e-3, 33), number=50) / 33
    t = np.linspace(0.0, 2.0, 201)
    y, q = a.rollout(0.01)[1:]
    fit = median_time(lambda: CartesianDMP.fit(t, y, q), number=5, repeat=7)
    return [
        Row("dmp_step (position + orientation)", step * 1e6, "us", "<= 50 us"),
        Row(
            "dmp_advance (33 steps in one call, per step)",
            advance * 1e6,
            "us",
            baseline=step * 1e6,
            ratio=step / advance,
        ),
        Row("dmp_switch_state", switch * 1e6, "us"),
        Row("dmp_fit (201 samples, 30 basis)", fit * 1e3, "ms"),
    ]
