"""The workcell scene in viser: table, areas, slots by occupancy, robot goal and DMP path, hand and its trail.

Nodes are named as paths (``/workcell/slot_2``, ``/robot/path``, ``/trail``)
and added once; ``update`` only sets poses, colours and line data.
"""

from __future__ import annotations

import numpy as np
import viser

from hrc_viz.policy import Occupant
from hrc_viz.workcell import Box, Workcell

OCCUPANCY_COLOURS = {
    Occupant.FREE: (200, 200, 200),
    Occupant.HUMAN: (230, 120, 40),
    Occupant.ROBOT: (60, 110, 230),
}
SLOT_COLOURS = [
    (214, 39, 40),
    (44, 160, 44),
    (148, 103, 189),
    (23, 190, 207),
]  # a slot's colour in plots and trails
RIGHT, WRONG, UNKNOWN = (40, 170, 60), (220, 40, 40), (150, 150, 150)
HAND_COLOUR = (200, 60, 170)  # not the worker's occupancy orange


def slot_colour(slot: int) -> tuple[int, int, int]:
    return SLOT_COLOURS[slot % len(SLOT_COLOURS)]


def light(server: viser.ViserServer, lighting: str) -> None:
    """Light the scene: ``environment`` leaves viser's image-based light and shadows as they are;
    ``plain`` puts a sky light and viser's default lights without shadows in their place.

    A browser without a GPU renders WebGL on the CPU, where the environment map and the shadows
    cost most of each frame: ``plain`` draws about three times as many frames there (README,
    under the web app), and every click and drag waits on frames.
    """
    if lighting == "plain":
        server.scene.configure_environment_map(None)
        server.scene.configure_default_lights(True, cast_shadow=False)
        server.scene.add_light_hemisphere(
            "/lights/sky", sky_color=(255, 255, 255), ground_color=(120, 120, 120), intensity=2.0
        )
    elif lighting != "environment":
        raise ValueError(f"app.lighting must be environment or plain, got {lighting!r}")


class WorkcellScene:
    """Owns the scene handles of the workcell; ``update`` only sets poses, colours and lines."""

    def __init__(self, server: viser.ViserServer, cell: Workcell) -> None:
        self.server = server
        self.cell = cell
        scene = server.scene
        scene.add_grid(
            "/grid",
            width=2.0,
            height=2.0,
            cell_size=0.1,
            position=(0.0, 0.0, cell.table_height - 0.021),
        )
        scene.add_box(
            "/workcell/table",
            color=(205, 190, 165),
            dimensions=(1.5, 1.3, 0.02),
            position=(0.15, 0.1, cell.table_height - 0.011),
        )
        self._box("/workcell/start_area", cell.start_area, (230, 180, 60))
        self._box("/workcell/goal_area", cell.goal_area, (80, 180, 120))
        self._box("/workcell/loading_area", cell.loading_area, (90, 130, 220))
        self.slots = [
            scene.add_icosphere(
                f"/workcell/slot_{i + 1}",
                radius=0.022,
                color=OCCUPANCY_COLOURS[Occupant.FREE],
                position=p,
            )
            for i, p in enumerate(cell.slot_positions)
        ]
        for i in range(cell.n_slots):
            # high enough above its slot that the label never hides the slot's occupancy colour
            scene.add_label(f"/workcell/slot_{i + 1}/label", str(i + 1), position=(0.0, 0.0, 0.07))
        # Look at the table from the worker's side, a little above.
        centre = 0.5 * (cell.start_area.center + cell.robot_base[:3, 3])
        server.initial_camera.look_at = tuple(centre)
        server.initial_camera.position = tuple(centre + np.array([-0.55, -0.75, 0.6]))
        self.goal = scene.add_icosphere(
            "/robot/goal", radius=0.012, color=(60, 110, 230), opacity=0.5
        )
        self.path = None
        # large enough to find and grab at the starting view (the web app makes it draggable)
        self.hand = scene.add_icosphere("/hand", radius=0.035, color=HAND_COLOUR)
        self.trail = None
        self._trail_key: tuple | None = None

    def _box(self, name: str, box: Box, colour: tuple[int, int, int]) -> None:
        self.server.scene.add_box(
            name, color=colour, dimensions=tuple(box.size), position=tuple(box.center), opacity=0.25
        )

    def update(self, hand: np.ndarray | None, goal_slot: int | None, occupancy) -> None:
        """Move the hand sphere, mark the robot's goal and colour the slots by occupancy."""
        with self.server.atomic():
            if hand is not None and np.all(np.isfinite(hand)):
                self.hand.position = tuple(hand)
            self.hand.visible = hand is not None
            self.goal.visible = goal_slot is not None
            if goal_slot is not None:
                self.goal.position = tuple(
                    self.cell.slot_positions[goal_slot] + np.array([0.0, 0.0, 0.05])
                )
            for handle, occ in zip(self.slots, occupancy):
                handle.color = OCCUPANCY_COLOURS[occ]

    def set_path(self, positions: np.ndarray | None) -> None:
        """The robot's remaining DMP path (n, 3), or none."""
        if self.path is not None:
            self.path.remove()
            self.path = None
        if positions is not None and len(positions) > 1:
            segments = np.stack([positions[:-1], positions[1:]], axis=1)
            self.path = self.server.scene.add_line_segments(
                "/robot/path", segments, (60, 110, 230), thickness=0.004
            )

    def set_trail(self, points: np.ndarray, colours: list[tuple[int, int, int]]) -> None:
        """The hand's trail in the current motion: ``points`` (n, 3), one colour per segment ending at each sample."""
        key = (len(points), tuple(colours[-1:]) if colours else ())
        if key == self._trail_key:
            return
        self._trail_key = key
        if self.trail is not None:
            self.trail.remove()
            self.trail = None
        finite = np.all(np.isfinite(points), axis=1)
        pairs = [(i - 1, i) for i in range(1, len(points)) if finite[i - 1] and finite[i]]
        if not pairs:
            return
        segments = np.array([[points[a], points[b]] for a, b in pairs])
        rgb = np.array([[colours[b], colours[b]] for _, b in pairs], dtype=np.uint8)
        self.trail = self.server.scene.add_line_segments("/trail", segments, rgb, thickness=0.006)
