"""Quaternion helpers against pinocchio (the reference implementation) and against each other."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from hrc_viz import quaternion as quat

RNG = np.random.default_rng(0)


def random_unit(n: int) -> np.ndarray:
    return quat.normalize(RNG.normal(size=(n, 4)))


def pin_quat(q: np.ndarray) -> pin.Quaternion:
    x, y, z, w = quat.to_xyzw(q)
    return pin.Quaternion(w, x, y, z)


def test_multiply_matches_pinocchio_and_scalar_path():
    a, b = random_unit(20), random_unit(20)
    stacked = quat.multiply(a, b)
    for i in range(20):
        ref = quat.from_xyzw((pin_quat(a[i]) * pin_quat(b[i])).coeffs())
        np.testing.assert_allclose(stacked[i], ref, atol=1e-12)
        np.testing.assert_allclose(quat.multiply(a[i], b[i]), ref, atol=1e-12)


def test_log_is_half_rotation_vector_of_pinocchio_log3():
    qs = random_unit(50)
    stacked = quat.log(qs)
    for i, q in enumerate(qs):
        ref = 0.5 * pin.log3(pin_quat(q).toRotationMatrix())
        np.testing.assert_allclose(stacked[i], ref, atol=1e-9)
        np.testing.assert_allclose(quat.log(q), ref, atol=1e-9)
        # q and -q are one rotation: the shortest log is the same.
        np.testing.assert_allclose(quat.log(-q), ref, atol=1e-9)


def test_exp_matches_pinocchio_exp3_and_inverts_log():
    vs = RNG.normal(size=(50, 3)) * 0.7
    stacked = quat.exp(vs)
    for i, v in enumerate(vs):
        np.testing.assert_allclose(quat.to_matrix(stacked[i]), pin.exp3(2.0 * v), atol=1e-12)
        np.testing.assert_allclose(quat.exp(v), stacked[i], atol=1e-15)
    small = vs[np.linalg.norm(vs, axis=1) < np.pi / 2]
    np.testing.assert_allclose(quat.log(quat.exp(small)), small, atol=1e-12)


def test_tiny_angles_have_no_nan():
    q = quat.exp(np.array([1e-15, 0.0, 0.0]))
    assert np.all(np.isfinite(quat.log(q)))
    np.testing.assert_allclose(quat.log(quat.IDENTITY), np.zeros(3), atol=0)


def test_half_turn_log_is_finite_and_pi_over_two():
    q = quat.from_axis_angle([0, 0, 1], np.pi)
    v = quat.log(q)
    assert np.all(np.isfinite(v))
    assert np.linalg.norm(v) == pytest.approx(np.pi / 2, abs=1e-12)


def test_xyzw_round_trip_and_matrix_agree_with_pinocchio():
    q = random_unit(1)[0]
    np.testing.assert_array_equal(quat.from_xyzw(quat.to_xyzw(q)), q)
    np.testing.assert_allclose(quat.to_matrix(q), pin_quat(q).toRotationMatrix(), atol=1e-12)
    batch = random_unit(5)  # the batched path and the scalar fast path agree
    np.testing.assert_allclose(
        quat.to_matrix(batch), [quat.to_matrix(b) for b in batch], atol=1e-15
    )


def test_from_matrix_inverts_to_matrix_and_matches_pinocchio_also_near_half_turns():
    half_turns = [quat.from_axis_angle(axis, np.pi - 1e-9) for axis in np.eye(3)]
    for q in list(random_unit(200)) + half_turns:
        q = q if q[0] >= 0 else -q
        got = quat.from_matrix(quat.to_matrix(q))
        assert (
            quat.angle_between(got, q) < 1e-7
        )  # sign of a half turn is ambiguous, the rotation is not
        np.testing.assert_allclose(quat.to_matrix(got), pin_quat(q).toRotationMatrix(), atol=1e-12)
    assert quat.from_matrix(np.eye(3))[0] == 1.0
    with pytest.raises(ValueError, match="shape"):
        quat.from_matrix(np.eye(4))


def test_make_continuous_removes_sign_flips():
    qs = quat.exp(np.linspace(0, 1, 30)[:, None] * np.array([0.0, 0.0, 1.0]))
    flipped = qs * np.where(np.arange(30) % 3 == 0, -1.0, 1.0)[:, None]
    fixed = quat.make_continuous(flipped)
    assert np.all(np.sum(fixed[1:] * fixed[:-1], axis=1) > 0)
    np.testing.assert_allclose(np.abs(np.sum(fixed * qs, axis=1)), 1.0, atol=1e-12)


def test_angle_between_ignores_sign():
    a = quat.from_axis_angle([1, 0, 0], 0.3)
    assert quat.angle_between(a, -a) == pytest.approx(0.0, abs=1e-7)
    assert quat.angle_between(a, quat.IDENTITY) == pytest.approx(0.3, abs=1e-12)


@pytest.mark.parametrize("bad", [np.zeros(4), np.array([np.nan, 0, 0, 1.0])])
def test_normalize_rejects_zero_and_nan(bad):
    with pytest.raises(ValueError, match="finite and non-zero"):
        quat.normalize(bad)


def test_check_unit_names_the_problem():
    with pytest.raises(ValueError, match="not a unit quaternion"):
        quat.check_unit(np.array([2.0, 0, 0, 0]))
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 4\)"):
        quat.check_unit(np.zeros(3))
