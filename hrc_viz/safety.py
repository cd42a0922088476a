"""Speed scaling near the worker's hand: the paper's k_tau(d) (section 3.4) and an ISO/TS 15066 SSM mode.

Both return a factor ``k`` in ``[epsilon, 1]`` that the DMP uses as
``tau~ = tau / k`` (``CartesianDMP.step(..., tau_scale=k)``).  In this safety
path every doubtful input fails towards stopping: a NaN or negative distance
gives the smallest factor, never full speed.
"""

from __future__ import annotations

import math

import numpy as np

from hrc_viz.config import ISOSSMConfig, SafetyConfig


def minimum_jerk(s: np.ndarray) -> np.ndarray:
    """``10 s^3 - 15 s^4 + 6 s^5``: 0 -> 1 on [0, 1] with zero first and second derivatives at both ends."""
    s = np.asarray(s, dtype=float)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s**2)


def speed_scale_epsilon(d_s: float, d_u: float, delta: float = 1e-8) -> float:
    """``epsilon = k_tau(d_u + delta)``: the smallest factor, used below ``d_u + delta``."""
    return float(minimum_jerk(np.float64(delta / (d_s - d_u))))


def speed_scale(
    d: np.ndarray | float, d_s: float, d_u: float, delta: float = 1e-8
) -> np.ndarray | float:
    """``k_tau(d)`` of section 3.4 for hand-TCP distances ``d`` (m).

    ``1`` for ``d >= d_s``; the minimum-jerk polynomial of ``(d - d_u)/(d_s - d_u)``
    for ``d_u + delta <= d < d_s``; ``epsilon = k_tau(d_u + delta)`` below, so that
    ``tau / k_tau`` stays finite.  A NaN distance (hand position unknown) gives
    ``epsilon``: stop, do not guess.
    """
    if not (0.0 <= d_u < d_s) or not math.isfinite(d_s):
        raise ValueError(f"need 0 <= d_u < d_s (metres), got d_u = {d_u}, d_s = {d_s}")
    if not (0.0 < delta < d_s - d_u):
        raise ValueError(f"delta must lie in (0, d_s - d_u), got {delta}")
    d_arr = np.asarray(d, dtype=float)
    eps = speed_scale_epsilon(d_s, d_u, delta)
    s = np.clip((d_arr - d_u) / (d_s - d_u), 0.0, 1.0)
    k = np.where(d_arr >= d_s, 1.0, minimum_jerk(s))
    k = np.where((d_arr < d_u + delta) | np.isnan(d_arr), eps, k)
    return float(k) if k.ndim == 0 else k


def ssm_allowed_speed(d: np.ndarray | float, p: ISOSSMConfig) -> np.ndarray | float:
    """The largest robot speed (m/s) toward the human that ISO/TS 15066 SSM allows at separation ``d`` (m).

    The protective separation distance is

        S_p = v_h (T_r + T_s) + v_r T_r + S_s + C + Z_d + Z_r,

    with the robot's stopping distance ``S_s = v_r T_s / 2`` (constant
    deceleration from ``v_r`` over ``T_s``).  Requiring ``S_p <= d`` and solving for
    the robot speed gives

        v_r <= (d - v_h (T_r + T_s) - C - Z_d - Z_r) / (T_r + T_s / 2),

    clamped at 0.  NaN distances give 0.
    """
    d_arr = np.asarray(d, dtype=float)
    margin = d_arr - p.v_h * (p.T_r + p.T_s) - p.C - p.Z_d - p.Z_r
    denom = p.T_r + 0.5 * p.T_s
    if denom <= 0.0:
        raise ValueError("ISO/TS 15066 mode needs T_r + T_s / 2 > 0 s")
    v = np.where(np.isnan(d_arr), 0.0, np.maximum(margin, 0.0) / denom)
    return float(v) if v.ndim == 0 else v


def ssm_speed_scale(
    d: np.ndarray | float, robot_speed: np.ndarray | float, p: ISOSSMConfig, epsilon: float
) -> np.ndarray | float:
    """Factor ``k`` that keeps the robot's speed ``k * robot_speed`` within :func:`ssm_allowed_speed`.

    ``robot_speed`` is the TCP speed (m/s) the DMP would have at ``k = 1``.  The
    result lies in ``[epsilon, 1]``; it is ``epsilon`` where the allowed speed is 0.
    """
    allowed = np.asarray(ssm_allowed_speed(d, p), dtype=float)
    speed = np.asarray(robot_speed, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(speed > 0.0, allowed / np.where(speed > 0.0, speed, 1.0), 1.0)
    k = np.where(np.isnan(speed), epsilon, k)
    k = np.where(allowed <= 0.0, epsilon, np.clip(k, epsilon, 1.0))
    return float(k) if k.ndim == 0 else k


def speed_factor(d: float, robot_speed: float, cfg: SafetyConfig) -> float:
    """The speed factor ``k_tau`` for the configured mode (``paper`` or ``iso_ts_15066``)."""
    if cfg.mode == "paper":
        return float(speed_scale(d, cfg.d_s, cfg.d_u, cfg.delta))
    eps = speed_scale_epsilon(cfg.d_s, cfg.d_u, cfg.delta)
    return float(ssm_speed_scale(d, robot_speed, cfg.iso_ts_15066, eps))
