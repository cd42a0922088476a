"""k_tau(d) of section 3.4 and the ISO/TS 15066 speed and separation mode."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hrc_viz.config import default_config
from hrc_viz.safety import (
    speed_factor,
    speed_scale,
    speed_scale_epsilon,
    ssm_allowed_speed,
    ssm_speed_scale,
)

D_S, D_U, DELTA = 0.30, 0.05, 1e-8


def test_full_speed_at_and_beyond_d_s():
    np.testing.assert_array_equal(speed_scale(np.array([0.30, 0.31, 2.0, np.inf]), D_S, D_U), 1.0)


def test_polynomial_values_between():
    mid = (D_S + D_U) / 2
    assert speed_scale(mid, D_S, D_U) == pytest.approx(0.5, abs=1e-12)  # symmetric polynomial
    s = 0.25
    assert speed_scale(D_U + s * (D_S - D_U), D_S, D_U) == pytest.approx(
        10 * s**3 - 15 * s**4 + 6 * s**5
    )


def test_monotone_never_zero_and_tau_finite():
    d = np.linspace(-0.1, 0.5, 20001)
    k = speed_scale(d, D_S, D_U, DELTA)
    assert np.all(np.diff(k) >= 0.0)
    assert np.all(k > 0.0)
    assert np.all(np.isfinite(2.0 / k))  # tau~ = tau / k_tau
    eps = speed_scale_epsilon(D_S, D_U, DELTA)
    assert eps == pytest.approx(10 * (DELTA / (D_S - D_U)) ** 3, rel=1e-6)
    np.testing.assert_array_equal(k[d < D_U + DELTA], eps)


def end_derivatives(fn, h: float = 1e-6) -> list[tuple[float, float]]:
    """Central finite-difference (first, second) derivatives just inside both ends of [d_u, d_s]."""
    out = []
    for d0 in (D_U + 2 * h, D_S - 2 * h):
        k = fn(d0 + h * np.arange(-1, 2))
        out.append(((k[2] - k[0]) / (2 * h), (k[2] - 2 * k[1] + k[0]) / h**2))
    return out


def test_first_and_second_derivatives_vanish_at_both_ends():
    for first, second in end_derivatives(lambda d: speed_scale(d, D_S, D_U)):
        assert abs(first) < 1e-3 and abs(second) < 0.05

    # The check can fail: the cubic smoothstep 3s^2 - 2s^3 has a second derivative of 6/(d_s-d_u)^2 there.
    def smoothstep(d):
        s = np.clip((d - D_U) / (D_S - D_U), 0, 1)
        return 3 * s**2 - 2 * s**3

    assert all(abs(second) > 50 for _, second in end_derivatives(smoothstep))


def test_unknown_distance_fails_towards_stopping():
    eps = speed_scale_epsilon(D_S, D_U, DELTA)
    assert speed_scale(float("nan"), D_S, D_U) == eps


def test_bad_parameters_raise():
    with pytest.raises(ValueError, match="d_u < d_s"):
        speed_scale(0.1, 0.05, 0.30)
    with pytest.raises(ValueError, match="delta"):
        speed_scale(0.1, D_S, D_U, delta=1.0)


def test_ssm_allowed_speed_formula():
    p = default_config().safety.iso_ts_15066
    # d = v_h (T_r + T_s) + C + Z_d + Z_r + v (T_r + T_s / 2), solved for v.
    fixed = p.v_h * (p.T_r + p.T_s) + p.C + p.Z_d + p.Z_r
    assert ssm_allowed_speed(fixed, p) == pytest.approx(0.0, abs=1e-12)
    assert ssm_allowed_speed(fixed + 0.2, p) == pytest.approx(0.2 / (p.T_r + p.T_s / 2))
    assert ssm_allowed_speed(0.0, p) == 0.0
    assert ssm_allowed_speed(float("nan"), p) == 0.0


def test_ssm_speed_scale_limits_the_robot_speed():
    p = default_config().safety.iso_ts_15066
    eps = 1e-20
    d = np.linspace(0.0, 2.0, 401)
    robot_speed = 0.5
    k = ssm_speed_scale(d, robot_speed, p, eps)
    allowed = ssm_allowed_speed(d, p)
    moving = allowed > 0
    assert moving.any() and (~moving).any()
    assert np.all(k[moving] * robot_speed <= allowed[moving] + 1e-12)
    assert np.all(k[~moving] == eps)
    assert np.all((k >= eps) & (k <= 1.0))
    assert k[-1] == 1.0
    assert ssm_speed_scale(0.1, float("nan"), p, eps) == eps


def test_speed_factor_selects_the_mode():
    cfg = default_config().safety
    assert speed_factor(0.2, 0.3, cfg) == pytest.approx(speed_scale(0.2, cfg.d_s, cfg.d_u))
    iso = dataclasses.replace(cfg, mode="iso_ts_15066")
    # 0.2 m is well inside the ISO protective distance (> 0.56 m for v_h = 1.6 m/s): stop.
    assert speed_factor(0.2, 0.3, iso) == speed_scale_epsilon(cfg.d_s, cfg.d_u, cfg.delta)
