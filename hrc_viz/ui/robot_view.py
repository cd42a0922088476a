"""The Panda in the viser scene: one mesh node per link under ``/robot/``, added once; ``update(q)`` only sets poses."""

from __future__ import annotations

import numpy as np
import viser

from hrc_viz.robot.meshes import link_meshes
from hrc_viz.robot.panda import Panda


class RobotView:
    """Owns the scene handles of the robot's links (``/robot/panda_link3_0`` ...)."""

    def __init__(
        self, server: viser.ViserServer, panda: Panda, q: np.ndarray, mesh_cell: float = 0.0
    ) -> None:
        self.server = server
        self.panda = panda
        positions, orientations = panda.visual_poses(q)
        self.links = [
            server.scene.add_mesh_trimesh(f"/robot/{link.name}", link.mesh, position=p, wxyz=o)
            for link, p, o in zip(link_meshes(panda, mesh_cell), positions, orientations)
        ]

    def update(self, q: np.ndarray) -> None:
        """Pose every link for joint vector ``q`` (7,) rad."""
        positions, orientations = self.panda.visual_poses(q)
        with self.server.atomic():
            for handle, p, o in zip(self.links, positions, orientations):
                handle.position = p
                handle.wxyz = o
