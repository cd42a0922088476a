"""Unit-quaternion math in the project's ``wxyz`` order: the one copy of it.

Conventions (as in the seed paper, section 3.3):

* ``q = [w, x, y, z]``; the product ``a * b`` is the Hamilton product.
* ``log(q)`` is the paper's unit-quaternion logarithm, ``arccos(w) u/|u|``: a
  3-vector of *half* the rotation angle.  ``2 log(q)`` is the rotation vector.
* ``exp(v) = [cos|v|, sin|v| v/|v|]`` is its inverse.
* ``q_dot = 0.5 * omega * q`` (omega as a pure quaternion, world frame), so one
  integration step is ``q(t + dt) = exp(0.5 dt omega) * q(t)``.

pinocchio stores quaternions ``xyzw``; :func:`to_xyzw` / :func:`from_xyzw` are
the only place that order is converted.  The tests check every function here
against pinocchio's ``Quaternion``, ``exp3`` and ``log3``.

All functions accept a single quaternion ``(4,)`` or a stack ``(..., 4)``.
:func:`multiply`, :func:`log` and :func:`exp` take a scalar path with the
``math`` module for a single quaternion (the DMP's 1 kHz step calls them a few
times per step, and numpy's per-call overhead would dominate); the tests check
that both paths agree.
"""

from __future__ import annotations

import math

import numpy as np

IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])

# Below this |u| the log is taken from its series (arccos(w)/|u| -> 1).
_SMALL = 1e-12


# ---------------------------------------------------------------- float kernels
# The scalar paths below and the DMP's multi-step kernel (hrc_viz.dmp.cartesian)
# work on plain float 4-tuples: numpy's per-call overhead would dominate a 1 kHz loop.


def mul_floats(a, b) -> tuple[float, float, float, float]:
    """Hamilton product of two wxyz float 4-sequences."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def log_floats(q, shortest: bool = True) -> tuple[float, float, float]:
    """:func:`log` of one wxyz float 4-sequence."""
    w, x, y, z = q
    if shortest and w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    norm_u = math.sqrt(x * x + y * y + z * z)
    scale = math.acos(max(-1.0, min(1.0, w))) / norm_u if norm_u > _SMALL else 1.0
    return (x * scale, y * scale, z * scale)


def exp_floats(v) -> tuple[float, float, float, float]:
    """:func:`exp` of one float 3-sequence."""
    x, y, z = v
    n = math.sqrt(x * x + y * y + z * z)
    sinc = math.sin(n) / n if n > _SMALL else 1.0
    return (math.cos(n), x * sinc, y * sinc, z * sinc)


def multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of quaternions ``(..., 4)``, wxyz."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.ndim == 1 and b.ndim == 1:
        return np.array(mul_floats(a.tolist(), b.tolist()))
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def conjugate(q: np.ndarray) -> np.ndarray:
    """Conjugate ``q_bar`` (the inverse of a unit quaternion)."""
    q = np.asarray(q, dtype=float)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def normalize(q: np.ndarray) -> np.ndarray:
    """Scale to unit norm; raises ``ValueError`` on a zero or non-finite quaternion."""
    q = np.asarray(q, dtype=float)
    if q.ndim == 1:
        norm = math.sqrt(sum(c * c for c in q.tolist()))
        if not (1e-12 <= norm < math.inf):
            raise ValueError("quaternion must be finite and non-zero to normalise")
        return q / norm
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    if not np.all(np.isfinite(q)) or np.any(norm < 1e-12):
        raise ValueError("quaternion must be finite and non-zero to normalise")
    return q / norm


def check_unit(q: np.ndarray, name: str = "quaternion", atol: float = 1e-6) -> np.ndarray:
    """Return ``q`` as float array if it is a finite unit quaternion (within ``atol``), else raise."""
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (4,):
        raise ValueError(f"{name} must have shape (..., 4) in wxyz order, got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError(f"{name} contains NaN or inf")
    norm = np.linalg.norm(q, axis=-1)
    bad = np.abs(norm - 1.0) > atol
    if np.any(bad):
        first = np.flatnonzero(bad.ravel())[0]
        raise ValueError(
            f"{name} is not a unit quaternion (norm {norm.ravel()[first]:.6g} at index {first}); "
            "normalise it first"
        )
    return q


def log(q: np.ndarray, shortest: bool = True) -> np.ndarray:
    """Unit-quaternion logarithm of the paper: ``arccos(w) u/|u|`` (half-angle vector, ``(..., 3)``).

    With ``shortest=True`` (the default) ``q`` and ``-q`` (the same rotation) give
    the same result, the one of angle <= pi: a DMP attractor built on it then
    turns the short way round.  Exactly at 180 degrees (w = 0) the axis of ``q``
    is kept, so the result is finite and well defined.
    """
    q = np.asarray(q, dtype=float)
    if q.ndim == 1:
        return np.array(log_floats(q.tolist(), shortest))
    if shortest:
        q = np.where(q[..., :1] < 0.0, -q, q)
    w = np.clip(q[..., 0], -1.0, 1.0)
    u = q[..., 1:]
    norm_u = np.linalg.norm(u, axis=-1)
    angle = np.arccos(w)
    # arccos(w)/|u| -> 1 as |u| -> 0 (w -> 1): |u| = sin(angle).
    scale = np.where(norm_u > _SMALL, angle / np.maximum(norm_u, _SMALL), 1.0)
    return u * scale[..., None]


def exp(v: np.ndarray) -> np.ndarray:
    """Inverse of :func:`log`: ``[cos|v|, sin|v| v/|v|]`` for half-angle vectors ``(..., 3)``."""
    v = np.asarray(v, dtype=float)
    if v.ndim == 1:
        return np.array(exp_floats(v.tolist()))
    norm_v = np.linalg.norm(v, axis=-1)
    # sin(n)/n -> 1 as n -> 0.
    sinc = np.where(norm_v > _SMALL, np.sin(norm_v) / np.maximum(norm_v, _SMALL), 1.0)
    return np.concatenate([np.cos(norm_v)[..., None], v * sinc[..., None]], axis=-1)


def rotation_vector(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``2 log(a * b_bar)``: the rotation vector (radians) that turns ``b`` into ``a``, the short way."""
    return 2.0 * log(multiply(a, conjugate(b)))


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation angle (radians, in [0, pi]) between two orientations; ``q`` and ``-q`` are equal."""
    dot = np.abs(np.sum(np.asarray(a, float) * np.asarray(b, float), axis=-1))
    return 2.0 * np.arccos(np.clip(dot, 0.0, 1.0))


def make_continuous(quaternions: np.ndarray) -> np.ndarray:
    """Flip signs along a sequence ``(n, 4)`` so that consecutive quaternions have a positive dot product.

    Recorded or interpolated orientations may jump between ``q`` and ``-q``
    (the same rotation); differentiating such a sequence would give huge
    spurious angular velocities.
    """
    q = np.array(quaternions, dtype=float)
    if q.ndim != 2 or q.shape[1] != 4:
        raise ValueError(f"quaternion sequence must have shape (n, 4), got {q.shape}")
    dots = np.sum(q[1:] * q[:-1], axis=1)
    flips = np.concatenate([[1.0], np.cumprod(np.where(dots < 0.0, -1.0, 1.0))])
    return q * flips[:, None]


def from_axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    """Quaternion of a rotation by ``angle`` radians about ``axis`` (normalised here)."""
    axis = np.asarray(axis, dtype=float)
    norm = np.linalg.norm(axis)
    if norm < 1e-12:
        raise ValueError("rotation axis must be non-zero")
    return exp(0.5 * angle * axis / norm)


def to_xyzw(q: np.ndarray) -> np.ndarray:
    """wxyz -> xyzw (pinocchio's and scipy's order)."""
    q = np.asarray(q, dtype=float)
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


def from_xyzw(q: np.ndarray) -> np.ndarray:
    """xyzw (pinocchio's and scipy's order) -> wxyz."""
    q = np.asarray(q, dtype=float)
    return np.concatenate([q[..., 3:], q[..., :3]], axis=-1)


def to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix ``(..., 3, 3)`` of unit quaternions ``(..., 4)``."""
    q = np.asarray(q, dtype=float)
    if q.shape == (4,):  # scalar fast path: the IK converts one target per control step
        w, x, y, z = q.tolist()
        return np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
            ]
        )
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=-2,
    )


def from_matrix(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion (4,) wxyz with ``w >= 0`` of a (3, 3) rotation matrix (Shepperd's method).

    Of the four equivalent formulas it uses the one with the largest
    denominator, so it stays exact near half turns where ``1 + trace`` is ~0.
    """
    m = np.asarray(rotation, dtype=float)
    if m.shape != (3, 3):
        raise ValueError(f"rotation matrix must have shape (3, 3), got {m.shape}")
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    k = int(np.argmax([trace, m[0, 0], m[1, 1], m[2, 2]]))
    if k == 0:
        s = 2.0 * np.sqrt(1.0 + trace)
        q = np.array(
            [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
        )
    elif k == 1:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = np.array(
            [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
        )
    elif k == 2:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = np.array(
            [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
        )
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = np.array(
            [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
        )
    q /= np.linalg.norm(q)
    return -q if q[0] < 0.0 else q
