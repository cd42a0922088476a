"""The Franka Panda as a pinocchio model placed in the workcell: fingers locked, a TCP frame, forward kinematics.

The URDF is the one the example-robot-data wheel installs under the cmeel
prefix (``.../cmeel.prefix/share/example-robot-data/robots/panda_description``);
it is found from the installed distribution's file list, never from a fixed
path.  The base pose from ``workcell.robot_base`` is folded into the model
(the first joint's placement and the frames and visuals fixed to the
universe), so every pose pinocchio returns is already in the world frame.
Quaternions cross the pinocchio boundary (``xyzw``) only through
``hrc_viz.quaternion``.
"""

from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from hrc_viz import quaternion as quat
from hrc_viz.config import Config

URDF_IN_PACKAGE = "robots/panda_description/urdf/panda.urdf"
FINGER_OPENING = 0.04  # m, each finger; the locked (open) gripper
TCP_FRAME = "tcp"


class RobotModelError(RuntimeError):
    """The robot description is missing or not what this module expects."""


def panda_urdf() -> tuple[Path, Path]:
    """Return ``(urdf, package_root)``: the installed Panda URDF and the folder ``package://`` URIs resolve in."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise RobotModelError(
            "the example-robot-data package is not installed; run `make test` or `pip install -e .`"
        ) from None
    for file in dist.files or []:
        if file.as_posix().endswith(URDF_IN_PACKAGE):
            urdf = Path(file.locate()).resolve()
            if urdf.is_file():
                # .../share/example-robot-data/robots/panda_description/urdf/panda.urdf -> .../share
                return urdf, urdf.parents[4]
    raise RobotModelError(f"example-robot-data {dist.version} ships no {URDF_IN_PACKAGE}")


def base_placement(position, yaw: float) -> pin.SE3:
    """The robot base in the world: at ``position`` (m), turned by ``yaw`` (rad) about world z."""
    return pin.SE3(pin.utils.rotate("z", float(yaw)), np.asarray(position, float))


@dataclass
class Panda:
    """A 7-joint Panda in world coordinates.

    ``q`` is always a (7,) array in rad, ``lower``/``upper`` the URDF's joint
    limits, ``velocity_limit`` rad/s.  ``tcp_id`` is the frame between the
    fingertips, ``tcp_offset`` m along the hand's z axis.
    """

    model: pin.Model
    data: pin.Data
    visual_model: pin.GeometryModel
    visual_data: pin.GeometryData
    tcp_id: int
    q_rest: np.ndarray

    @classmethod
    def from_config(cls, cfg: Config) -> Panda:
        urdf, package_root = panda_urdf()
        return cls.from_urdf(cfg, urdf, package_root, "panda")

    @classmethod
    def from_urdf(cls, cfg: Config, urdf: Path, package_root: Path, prefix: str) -> Panda:
        """A Franka arm from ``urdf`` whose joints are ``{prefix}_joint1..7`` (fingers
        ``{prefix}_finger_joint1/2``, hand frame ``{prefix}_hand``): the Panda, or the FR3 franky-sim ships."""
        arm = tuple(f"{prefix}_joint{i}" for i in range(1, 8))
        fingers = (f"{prefix}_finger_joint1", f"{prefix}_finger_joint2")
        full, _, visual = pin.buildModelsFromUrdf(
            str(urdf), package_dirs=[str(package_root)], geometry_types=[pin.COLLISION, pin.VISUAL]
        )
        names = [full.names[i] for i in range(1, full.njoints)]
        if tuple(n for n in names if n not in fingers) != arm:
            raise RobotModelError(f"{urdf}: unexpected joints {names}")
        q_full = pin.neutral(full)
        for name in fingers:
            q_full[full.idx_qs[full.getJointId(name)]] = FINGER_OPENING
        lock = [full.getJointId(n) for n in fingers]
        model, visual_model = pin.buildReducedModel(full, visual, lock, q_full)

        base = base_placement(cfg.workcell.robot_base.position, cfg.workcell.robot_base.yaw)
        model.jointPlacements[1] = base * model.jointPlacements[1]
        for frame in model.frames:
            if frame.parentJoint == 0 and frame.name != "universe":
                frame.placement = base * frame.placement
        for geometry in visual_model.geometryObjects:
            if geometry.parentJoint == 0:
                geometry.placement = base * geometry.placement

        hand = model.getFrameId(f"{prefix}_hand")
        if hand >= model.nframes:
            raise RobotModelError(f"{urdf}: no {prefix}_hand frame")
        hand_frame = model.frames[hand]
        tcp = pin.Frame(
            TCP_FRAME,
            hand_frame.parentJoint,
            hand,
            hand_frame.placement * pin.SE3(np.eye(3), np.array([0.0, 0.0, cfg.robot.tcp_offset])),
            pin.FrameType.OP_FRAME,
        )
        tcp_id = model.addFrame(tcp)
        q_rest = np.asarray(cfg.robot.q_rest, float)
        panda = cls(
            model, model.createData(), visual_model, pin.GeometryData(visual_model), tcp_id, q_rest
        )
        if not panda.within_limits(q_rest):
            raise RobotModelError(
                f"robot.q_rest = {list(q_rest)} is outside the joint limits {panda.lower} .. {panda.upper}"
            )
        return panda

    @property
    def lower(self) -> np.ndarray:
        return self.model.lowerPositionLimit.copy()

    @property
    def upper(self) -> np.ndarray:
        return self.model.upperPositionLimit.copy()

    @property
    def velocity_limit(self) -> np.ndarray:
        return self.model.velocityLimit.copy()

    def within_limits(self, q: np.ndarray, margin: float = 0.0) -> bool:
        q = np.asarray(q, float)
        return bool(
            np.all(q >= self.model.lowerPositionLimit + margin)
            and np.all(q <= self.model.upperPositionLimit - margin)
        )

    def _check_q(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, float)
        if q.shape != (self.model.nq,):
            raise ValueError(f"joint vector must have shape ({self.model.nq},), got {q.shape}")
        if not np.all(np.isfinite(q)):
            raise ValueError(f"joint vector is not finite: {q}")
        return q

    def tcp_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """TCP position (3,) m and orientation (4,) wxyz in the world for joint vector ``q``."""
        q = self._check_q(q)
        pin.framesForwardKinematics(self.model, self.data, q)
        placement = self.data.oMf[self.tcp_id]
        return placement.translation.copy(), quat.from_matrix(placement.rotation)

    def visual_poses(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World pose of every visual geometry: positions (g, 3) m and orientations (g, 4) wxyz.

        Row ``i`` belongs to ``self.visual_model.geometryObjects[i]`` (see
        ``hrc_viz.robot.meshes``), so a viewer sets poses and never reloads meshes.
        """
        q = self._check_q(q)
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateGeometryPlacements(self.model, self.data, self.visual_model, self.visual_data)
        placements = self.visual_data.oMg
        positions = np.array([p.translation for p in placements])
        orientations = np.array([quat.from_matrix(p.rotation) for p in placements])
        return positions, orientations
