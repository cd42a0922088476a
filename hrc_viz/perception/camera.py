"""The pinhole camera of section 3.1: intrinsics A with skew, deprojection of (u, v, z_c), camera -> world.

Zhang (2000)'s model, ``s [u, v, 1]^T = A [R | t] [c, 1]^T = A c_c`` with

    A = [[alpha, gamma, u0],
         [0,     beta,  v0],
         [0,     0,     1 ]]

Writing out the three rows, ``s = z_c``, ``z_c v = beta y_c + v0 z_c`` and
``z_c u = alpha x_c + gamma y_c + u0 z_c``, hence (the paper's equations)

    y_c = z_c (v - v0) / beta
    x_c = z_c ((u - u0) / alpha - gamma (v - v0) / (alpha beta))

and the world point is ``c = R^T c_c - R^T t``.  ``z_c`` is the value of the
aligned depth image at the pixel: a RealSense depth image holds the
coordinate along the optical axis (the paper calls it the distance from the
camera origin; for the axis coordinate the equations above are exact).
OpenCV's camera model has no skew term; where we compare with
``cv2.projectPoints`` the skew is folded into a shear of the camera-frame
points, which is exact.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def intrinsic_matrix(
    alpha: float, beta: float, u0: float, v0: float, gamma: float = 0.0
) -> np.ndarray:
    """The matrix A (3, 3) from scale factors (px), principal point (px) and skew."""
    if not (alpha > 0 and beta > 0):
        raise ValueError(f"scale factors alpha, beta must be > 0 px, got {alpha}, {beta}")
    return np.array([[alpha, gamma, u0], [0.0, beta, v0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Camera:
    """Intrinsics ``A`` (3, 3) and the world -> camera transform ``R`` (3, 3), ``t`` (3,) m."""

    A: np.ndarray
    R: np.ndarray
    t: np.ndarray

    def __post_init__(self) -> None:
        A, R, t = (np.asarray(x, float) for x in (self.A, self.R, self.t))
        if A.shape != (3, 3) or A[1, 0] != 0 or A[2, 0] != 0 or A[2, 1] != 0 or A[2, 2] != 1:
            raise ValueError(
                f"A must be [[alpha, gamma, u0], [0, beta, v0], [0, 0, 1]], got {A.tolist()}"
            )
        if (
            R.shape != (3, 3)
            or not np.allclose(R @ R.T, np.eye(3), atol=1e-6)
            or np.linalg.det(R) < 0
        ):
            raise ValueError("R must be a rotation matrix (orthonormal, det +1)")
        if t.shape != (3,):
            raise ValueError(f"t must have shape (3,), got {t.shape}")
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "R", R)
        object.__setattr__(self, "t", t)

    @classmethod
    def identity_pose(cls, A: np.ndarray) -> Camera:
        """A camera whose frame is the world frame."""
        return cls(A, np.eye(3), np.zeros(3))

    def deproject(self, u, v, z_c) -> np.ndarray:
        """Camera-frame points ``c_c`` (..., 3) m of pixels ``(u, v)`` at depth ``z_c`` m (any matching shapes)."""
        u, v, z_c = np.broadcast_arrays(*(np.asarray(x, float) for x in (u, v, z_c)))
        alpha, gamma, u0 = self.A[0]
        beta, v0 = self.A[1, 1], self.A[1, 2]
        y_c = z_c * (v - v0) / beta
        x_c = z_c * ((u - u0) / alpha - gamma * (v - v0) / (alpha * beta))
        return np.stack([x_c, y_c, z_c], axis=-1)

    def to_world(self, c_c: np.ndarray) -> np.ndarray:
        """``c = R^T c_c - R^T t`` for camera-frame points (..., 3)."""
        return (np.asarray(c_c, float) - self.t) @ self.R

    def pixel_to_world(self, u, v, z_c) -> np.ndarray:
        return self.to_world(self.deproject(u, v, z_c))

    def project(self, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixels ``(u, v)`` and depth ``z_c`` of world points (..., 3): the forward model."""
        c_c = np.asarray(c, float) @ self.R.T + self.t
        uvw = c_c @ self.A.T
        return uvw[..., :2] / uvw[..., 2:3], c_c[..., 2]
