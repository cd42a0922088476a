"""Damped-least-squares inverse kinematics tracking a Cartesian TCP pose at every control step.

One Newton iteration (Nakamura & Hanafusa 1986; damping as Nakamura's
manipulability-based schedule) with the world-aligned frame Jacobian J (6, 7):

    e   = [p* - p ;  log3(R* R^T)]                 (m, rad; world frame)
    w   = sqrt(det(J J^T))                          manipulability
    l^2 = lambda^2 (1 - w / w0)^2  if w < w0 else 0
    J#  = J^T (J J^T + l^2 I)^-1
    dq  = J# e + (I - J# J) k_null dt (q_rest - q)

Away from singularities l = 0 and the step is the exact pseudo-inverse
(Newton converges quadratically); near them l grows smoothly, so the joint
step stays bounded instead of blowing up.  The redundant (7th) degree of
freedom drifts towards ``robot.q_rest`` in J's null space, which keeps the
arm away from its joint limits without disturbing the TCP.  Each control
step then scales dq down to the joint velocity limits and clips q into the
limits minus ``robot.joint_limit_margin``.  Iteration stops below
``ik.tolerance`` (m and rad) or after ``ik.max_iterations``; warm-started from
the last step, one iteration is usually enough at 1 kHz.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import eigenpy
import numpy as np
import pinocchio as pin

from hrc_viz import quaternion as quat
from hrc_viz.config import RobotConfig
from hrc_viz.robot.panda import Panda


@dataclass(frozen=True)
class IKResult:
    """Joint vector (7,) rad after the step and the remaining TCP error (m, rad)."""

    q: np.ndarray
    position_error: float
    orientation_error: float
    iterations: int


class IKSolver:
    """Tracks TCP poses for one ``Panda`` (holds its pinocchio data; not thread-safe)."""

    def __init__(self, panda: Panda, config: RobotConfig):
        self.panda = panda
        self.config = config.ik
        self.lower = panda.lower + config.joint_limit_margin
        self.upper = panda.upper - config.joint_limit_margin
        if np.any(self.lower >= self.upper):
            raise ValueError(
                f"robot.joint_limit_margin = {config.joint_limit_margin} rad leaves no joint range"
            )
        self.max_speed = panda.velocity_limit * self.config.velocity_scale
        self.q_rest = np.clip(panda.q_rest, self.lower, self.upper)
        self._diagonal = np.diag_indices(6)

    def _error(
        self, q: np.ndarray, position: np.ndarray, rotation: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        jacobian = pin.computeFrameJacobian(
            self.panda.model, self.panda.data, q, self.panda.tcp_id, pin.LOCAL_WORLD_ALIGNED
        )
        placement = self.panda.data.oMf[self.panda.tcp_id]
        error = np.concatenate(
            [position - placement.translation, pin.log3(rotation @ placement.rotation.T)]
        )
        return error, jacobian

    def _decompose(self, jacobian: np.ndarray) -> eigenpy.LDLT:
        """LDL^T of J J^T + lambda^2 I, lambda^2 from the manipulability schedule (zero away from singularities)."""
        jjt = jacobian @ jacobian.T
        ldlt = eigenpy.LDLT(jjt)
        w = math.sqrt(max(float(ldlt.vectorD().prod()), 0.0))  # det(J J^T) = prod(D)
        w0 = self.config.manipulability_threshold
        if w < w0:
            jjt[self._diagonal] += (self.config.damping * (1.0 - w / w0)) ** 2
            ldlt = eigenpy.LDLT(jjt)
        return ldlt

    def step(
        self, q: np.ndarray, position: np.ndarray, orientation: np.ndarray, dt: float
    ) -> IKResult:
        """One control step of length ``dt`` (s) towards the TCP pose (``position`` m, ``orientation`` wxyz).

        The joint motion is limited to the velocity limits over ``dt``, so a
        target that jumps is approached over several steps, never in one leap.
        """
        if not dt > 0.0:
            raise ValueError(f"dt must be > 0 s, got {dt}")
        return self._iterate(
            q, position, orientation, self.max_speed * dt, dt, self.config.max_iterations
        )

    def solve(
        self,
        q0: np.ndarray,
        position: np.ndarray,
        orientation: np.ndarray,
        max_iterations: int = 500,
    ) -> IKResult:
        """Converge from ``q0`` to a pose (planning, reachability checks): steps of at most 0.2 rad per joint."""
        return self._iterate(
            q0, position, orientation, np.full(self.panda.model.nq, 0.2), 0.0, max_iterations
        )

    def _iterate(self, q, position, orientation, max_step, dt, max_iterations) -> IKResult:
        q = np.minimum(np.maximum(np.asarray(q, float), self.lower), self.upper)
        position = np.asarray(position, float)
        orientation = np.asarray(orientation, float)
        if not (math.isfinite(position.sum()) and math.isfinite(orientation.sum())):
            raise ValueError(
                f"IK target is not finite: position {position}, orientation {orientation}"
            )
        rotation = quat.to_matrix(quat.normalize(orientation))
        tol2 = self.config.tolerance**2
        error, jacobian = self._error(q, position, rotation)
        start = q
        iterations = 0
        while iterations < max_iterations and (
            error[:3] @ error[:3] > tol2 or error[3:] @ error[3:] > tol2
        ):
            ldlt = self._decompose(jacobian)
            if iterations == 0 and dt > 0.0:
                # J# e + (I - J# J) n  =  n + J# (e - J n)
                null = self.config.null_space_gain * dt * (self.q_rest - q)
                dq = null + jacobian.T @ ldlt.solve(error - jacobian @ null)
            else:
                dq = jacobian.T @ ldlt.solve(error)
            # max_step bounds the joint motion of the whole control step (velocity limits x dt);
            # in solve() (dt = 0) it bounds each iteration instead
            moved = q + dq - start if dt > 0.0 else dq
            ratio = (np.abs(moved) / max_step).max()
            if ratio > 1.0:
                dq -= moved * (1.0 - 1.0 / ratio)  # the same direction, scaled back onto the bound
            q = np.minimum(np.maximum(q + dq, self.lower), self.upper)
            error, jacobian = self._error(q, position, rotation)
            iterations += 1
            if ratio > 1.0 and dt > 0.0:
                break  # this step's joint motion is used up
        return IKResult(
            q, math.sqrt(error[:3] @ error[:3]), math.sqrt(error[3:] @ error[3:]), iterations
        )
