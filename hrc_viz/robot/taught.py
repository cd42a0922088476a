"""The robot's taught motions: one demonstration per slot from its pick pose to the slot, each encoded as a DMP.

The paper teaches one trajectory per slot kinesthetically (section 4.4).
Here each demonstration is generated at start-up, smooth in position and
orientation: from ``approach_height`` above the loading area's centre, with
the gripper pointing down and turned like the robot's base, rising by
``lift`` mid-way, to ``approach_height`` above the slot with the gripper's
yaw along the casting model's row of slots.  The path is a quadratic Bezier
curve whose control point lies ``approach_from`` behind the slot, on the
robot's side of the row, so the gripper comes to each slot from the robot's
side instead of sweeping over its neighbours (where the worker's hand may
be).  The way back is the same demonstration reversed, fitted as its own DMP.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hrc_viz import quaternion as quat
from hrc_viz.config import Config
from hrc_viz.dmp import CartesianDMP
from hrc_viz.dmp.demos import reach_demo
from hrc_viz.workcell import Workcell

DEMO_RATE_HZ = 100.0  # Hz, sampling of the generated demonstrations


def gripper_down(yaw: float) -> np.ndarray:
    """Orientation (4,) wxyz of a gripper pointing along world -z, its fingers' axis turned by ``yaw`` rad about z."""
    turn = quat.from_axis_angle([0.0, 0.0, 1.0], yaw)
    return quat.multiply(turn, quat.from_axis_angle([1.0, 0.0, 0.0], np.pi))


def _nearest_equivalent_yaw(yaw: float, reference: float) -> float:
    """A two-finger gripper is symmetric under half turns: the yaw + k pi closest to ``reference``."""
    return yaw + np.pi * np.round((reference - yaw) / np.pi)


@dataclass(frozen=True)
class TaughtMotions:
    """Demonstrations and DMPs, index ``i`` for slot ``i``.

    ``demos[i]`` is ``(times (n,) s, positions (n, 3) m, orientations (n, 4) wxyz)``.
    """

    pick_position: np.ndarray
    pick_orientation: np.ndarray
    place_positions: np.ndarray
    place_orientations: np.ndarray
    demos: list[tuple[np.ndarray, np.ndarray, np.ndarray]]
    to_slot: list[CartesianDMP]
    back: list[CartesianDMP]


def taught_motions(cfg: Config, cell: Workcell | None = None) -> TaughtMotions:
    cell = cell or Workcell.from_config(cfg.workcell)
    rc = cfg.robot
    above = np.array([0.0, 0.0, rc.approach_height])
    pick = cell.loading_area.center + above
    base_yaw = cfg.workcell.robot_base.yaw
    pick_q = gripper_down(base_yaw)
    slots = cell.slot_positions
    row = slots[-1] - slots[0]
    slot_yaw = _nearest_equivalent_yaw(float(np.arctan2(row[1], row[0])), base_yaw)
    slot_q = gripper_down(slot_yaw)
    normal = np.array([-row[1], row[0], 0.0]) / np.linalg.norm(row[:2])
    base = np.asarray(cfg.workcell.robot_base.position, float)
    if normal @ (base - slots.mean(axis=0)) < 0.0:
        normal = -normal  # towards the robot
    demos, to_slot, back = [], [], []
    for slot in slots:
        t, y, q = reach_demo(
            pick, slot + above, pick_q, slot_q, rc.taught_duration, DEMO_RATE_HZ, rc.lift
        )
        # bend the straight reach into a Bezier curve through a control point behind the slot
        s = np.linalg.norm(y[:, :2] - pick[:2], axis=1) / max(
            np.linalg.norm(slot[:2] - pick[:2]), 1e-9
        )
        s = np.clip(s, 0.0, 1.0)[:, None]
        control = slot + above + rc.approach_from * normal
        straight = pick + (slot + above - pick) * s
        curve = (1 - s) ** 2 * pick + 2 * s * (1 - s) * control + s**2 * (slot + above)
        y = y + (curve - straight) * np.array([1.0, 1.0, 0.0])
        demos.append((t, y, q))
        to_slot.append(CartesianDMP.fit(t, y, q, config=cfg.dmp))
        back.append(CartesianDMP.fit(t, y[::-1].copy(), q[::-1].copy(), config=cfg.dmp))
    places = slots + above
    return TaughtMotions(
        pick, pick_q, places, np.repeat(slot_q[None], len(slots), 0), demos, to_slot, back
    )
