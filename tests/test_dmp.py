"""Third-order Cartesian DMPs: fit accuracy, goal convergence, smooth switching, temporal scaling, bad input."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hrc_viz import quaternion as quat
from hrc_viz.config import default_config
from hrc_viz.dmp import CartesianDMP, DMPState, switch_state
from hrc_viz.dmp.demos import reach_demo
from hrc_viz.safety import speed_scale

DT = 1e-3  # the 1 kHz control step
PICK = np.array([0.60, 0.05, 0.10])
SLOT_1 = np.array([0.09, 0.27, 0.03])
SLOT_4 = np.array([0.24, 0.12, 0.03])
Z = np.array([0.0, 0.0, 1.0])


def q_yaw(angle: float) -> np.ndarray:
    return quat.from_axis_angle(Z, angle)


@pytest.fixture(scope="module")
def dmp_1() -> CartesianDMP:
    return CartesianDMP.fit(
        *reach_demo(PICK, SLOT_1, q_yaw(0.0), quat.from_axis_angle([0.3, 0.2, 1.0], 1.0), 2.0)
    )


@pytest.fixture(scope="module")
def dmp_4() -> CartesianDMP:
    return CartesianDMP.fit(*reach_demo(PICK, SLOT_4, q_yaw(0.0), q_yaw(-0.8), 1.6))


def run(
    first: CartesianDMP, second: CartesianDMP | None, t_switch: float, duration: float, switch=None
):
    """Integrate ``first``, switching to ``second`` at ``t_switch`` with ``switch`` (the project's by default)."""
    state, cur = first.initial_state(), first
    n_switch = int(round(t_switch / DT))
    ys, qs = [], []
    for i in range(int(round(duration / DT))):
        if second is not None and i == n_switch:
            state = (
                switch_state(state, cur, second) if switch is None else switch(state, cur, second)
            )
            cur = second
        ys.append(state.y)
        qs.append(state.q)
        state = cur.step(state, DT)
    return np.array(ys), np.array(qs), n_switch


def jerk_steps(ys: np.ndarray, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Norms of the step-to-step change of finite-difference (angular) acceleration, per sample."""
    acc = np.diff(ys, 2, axis=0) / DT**2
    omega = 2.0 * quat.log(quat.multiply(qs[1:], quat.conjugate(qs[:-1]))) / DT
    alpha = np.diff(omega, axis=0) / DT
    return np.linalg.norm(np.diff(acc, axis=0), axis=1), np.linalg.norm(
        np.diff(alpha, axis=0), axis=1
    )


def switch_factor(steps: np.ndarray, n_switch: int) -> float:
    """Largest change within 2 samples of the switch over the largest change elsewhere in the rollout."""
    near = np.zeros(steps.size, bool)
    near[max(n_switch - 3, 0) : n_switch + 2] = True
    return float(steps[near].max() / steps[~near].max())


def naive_restart(state: DMPState, prev: CartesianDMP, nxt: CartesianDMP) -> DMPState:
    """The wrong way: copy pose and velocity, start the new DMP's filters from its goal."""
    return dataclasses.replace(state, r=nxt.g_.copy(), o=nxt.go_.copy(), y0=nxt.y0_.copy())


# ---------------------------------------------------------------------- fit and rollout


def test_rollout_reproduces_demo_within_1mm(dmp_1):
    t, y, q = reach_demo(PICK, SLOT_1, q_yaw(0.0), quat.from_axis_angle([0.3, 0.2, 1.0], 1.0), 2.0)
    tt, yy, qq = dmp_1.rollout(DT)
    y_demo = np.stack([np.interp(tt, t, y[:, k]) for k in range(3)], axis=1)
    rmse = np.sqrt(np.mean(np.sum((yy - y_demo) ** 2, axis=1)))
    assert dmp_1.params.n_basis == 30
    assert rmse < 1e-3, f"position RMSE {rmse * 1e3:.3f} mm with 30 basis functions"
    q_demo = quat.normalize(np.stack([np.interp(tt, t, q[:, k]) for k in range(4)], axis=1))
    assert np.degrees(np.sqrt(np.mean(quat.angle_between(qq, q_demo) ** 2))) < 0.5


def test_goal_is_reached_and_quaternion_stays_unit(dmp_1):
    _, yy, qq = dmp_1.rollout(DT, duration=3 * dmp_1.tau_)
    assert np.linalg.norm(yy[-1] - dmp_1.g_) < 1e-4
    assert quat.angle_between(qq[-1], dmp_1.go_) < 1e-3
    assert np.max(np.abs(np.linalg.norm(qq, axis=1) - 1.0)) < 1e-9


def test_fewer_basis_functions_fit_worse(dmp_1):
    # The fit test can fail: a too-coarse basis misses the 1 mm bound.
    demo = reach_demo(PICK, SLOT_1, q_yaw(0.0), q_yaw(1.0), 2.0)
    coarse = CartesianDMP.fit(*demo, n_basis=3)
    tt, yy, _ = coarse.rollout(DT)
    y_demo = np.stack([np.interp(tt, demo[0], demo[1][:, k]) for k in range(3)], axis=1)
    assert np.sqrt(np.mean(np.sum((yy - y_demo) ** 2, axis=1))) > 1e-3


# ---------------------------------------------------------------------- switching


@pytest.mark.parametrize("t_switch", [0.3, 0.6, 1.2])
def test_mid_motion_switch_keeps_acceleration_continuous(dmp_1, dmp_4, t_switch):
    ys, qs, n = run(dmp_1, dmp_4, t_switch, 4.0)
    pos, rot = jerk_steps(ys, qs)
    assert switch_factor(pos, n) < 2.0
    assert switch_factor(rot, n) < 2.0
    assert np.linalg.norm(ys[-1] - dmp_4.g_) < 1e-3


def test_naive_restart_breaks_acceleration_by_orders_of_magnitude(dmp_1, dmp_4):
    ys, qs, n = run(dmp_1, dmp_4, 0.6, 3.0, switch=naive_restart)
    pos, rot = jerk_steps(ys, qs)
    assert switch_factor(pos, n) > 100.0
    assert switch_factor(rot, n) > 100.0


def test_switch_matches_paper_eq12_after_the_start(dmp_1, dmp_4):
    state = dmp_1.initial_state()
    for _ in range(700):
        state = dmp_1.step(state, DT)
    x = state.x
    assert 1.0 - x > dmp_4.params.switch_min_progress
    new = switch_state(state, dmp_1, dmp_4)
    # Eq. 12 as printed in the seed, with K = K_p I and D = D_p I.
    tp, tn = dmp_1.tau_, dmp_4.tau_
    K, D = dmp_4.K_p, dmp_4.D_p
    f_p, f_n = dmp_1.forcing(x)[0], dmp_4.forcing(x)[0]
    rho = tn**2 / tp**2
    r_eq12 = (
        rho * state.r
        + (1 - rho) / (1 - x) * state.y
        + (tp * tn - tn**2) / (tp**2 * (1 - x)) * D / K * state.v
        + (rho * (x * dmp_1.y0_ + f_p) - x * dmp_4.y0_ - f_n) / (1 - x)
    )
    np.testing.assert_allclose(new.r, r_eq12, atol=1e-12)
    np.testing.assert_allclose(new.v, tn / tp * state.v, atol=1e-15)
    np.testing.assert_array_equal(new.y, state.y)


def test_seed_transcription_of_o_n_breaks_angular_acceleration(dmp_1, dmp_4):
    """The seed's ``log(o_p * o_bar_p)`` is always zero; with it the angular acceleration jumps."""

    def garbled(state, prev, nxt):
        good = switch_state(state, prev, nxt)
        ratio = nxt.tau_ / prev.tau_
        f_op, f_on = prev.forcing(state.x)[1], nxt.forcing(state.x)[1]
        log_term = quat.log(quat.multiply(state.o, quat.conjugate(state.o)))  # as transcribed: zero
        w = (
            (1 - ratio) * nxt.tau_ * nxt.D_o * state.eta / (2 * prev.tau_ * nxt.K_o)
            + ratio**2 * (log_term + f_op / 2)
            - f_on / 2
        )
        return dataclasses.replace(good, o=quat.multiply(quat.exp(w), state.q))

    ys, qs, n = run(dmp_1, dmp_4, 0.6, 2.0, switch=garbled)
    _, rot = jerk_steps(ys, qs)
    assert switch_factor(rot, n) > 100.0


@pytest.mark.parametrize("t_switch", [0.0, 1e-3, 5e-3])
def test_early_switch_is_finite_bounded_and_smooth(dmp_1, t_switch):
    # The worst case for eq. 12: the new DMP starts 8 cm away from where the robot is.
    other = CartesianDMP.fit(
        *reach_demo(PICK + [0.0, 0.08, 0.0], SLOT_4, q_yaw(0.0), q_yaw(-0.8), 1.6)
    )
    ys, qs, n = run(dmp_1, other, t_switch, 3.0)
    assert np.all(np.isfinite(ys)) and np.all(np.isfinite(qs))
    pos, rot = jerk_steps(ys, qs)
    assert (
        np.max(np.linalg.norm(np.diff(ys, 2, axis=0) / DT**2, axis=1)) < 20.0
    )  # m/s^2: no wild swing
    assert switch_factor(pos, n) < 2.0 and switch_factor(rot, n) < 2.0
    # The path stays inside a box around start and goal (10 cm margin).
    lo, hi = np.minimum(PICK, SLOT_4) - 0.1, np.maximum(PICK, SLOT_4) + 0.2
    assert np.all((ys >= lo) & (ys <= hi))
    assert np.linalg.norm(ys[-1] - other.g_) < 1e-3


def test_unregularised_eq12_blows_up_near_the_start(dmp_1):
    other = CartesianDMP.fit(
        *reach_demo(PICK + [0.0, 0.08, 0.0], SLOT_4, q_yaw(0.0), q_yaw(-0.8), 1.6)
    )
    state = dmp_1.step(dmp_1.initial_state(), 1e-9)  # 1 - x ~ 2e-9
    unreg = CartesianDMP(
        other.tau_,
        other.y0_,
        other.g_,
        other.q0_,
        other.go_,
        other.weights_,
        dataclasses.replace(other.params, switch_min_progress=1e-15),
    )
    r_plain = switch_state(state, dmp_1, unreg).r
    r_safe = switch_state(state, dmp_1, other).r
    assert np.linalg.norm(r_plain - other.g_) > 1e5  # metres: far outside any workcell
    assert np.linalg.norm(r_safe - other.g_) < 2.0


# ---------------------------------------------------------------------- orientation goals


@pytest.mark.parametrize("degrees", [179.0, 180.0, 181.0])
def test_large_turns_take_the_short_way_without_nan(degrees):
    goal = q_yaw(np.radians(degrees))
    t = np.linspace(0, 1, 101)
    y = PICK + np.outer(t, [0.1, 0.0, 0.0])
    q = np.broadcast_to(quat.IDENTITY, (101, 4))
    dmp = CartesianDMP.fit(t, y, q)
    dmp = CartesianDMP(
        dmp.tau_, dmp.y0_, dmp.g_, dmp.q0_, goal, np.zeros_like(dmp.weights_), dmp.params
    )
    _, _, qq = dmp.rollout(DT, duration=4.0)
    assert np.all(np.isfinite(qq))
    assert quat.angle_between(qq[-1], goal) < 1e-2
    # The largest angle passed on the way is the turn itself (short way), never more.
    assert (
        np.max(quat.angle_between(qq, quat.IDENTITY))
        <= np.radians(min(degrees, 360 - degrees)) + 1e-2
    )


def test_goal_given_as_minus_q_is_the_same_motion(dmp_1):
    flipped = CartesianDMP(
        dmp_1.tau_, dmp_1.y0_, dmp_1.g_, dmp_1.q0_, -dmp_1.go_, dmp_1.weights_, dmp_1.params
    )
    _, _, qa = dmp_1.rollout(DT)
    _, _, qb = flipped.rollout(DT)
    assert np.max(quat.angle_between(qa, qb)) < 1e-6  # arccos near 1 resolves ~1e-8


def test_demo_with_quaternion_sign_flips_fits_like_the_clean_one():
    t, y, q = reach_demo(PICK, SLOT_1, q_yaw(0.0), q_yaw(1.2), 2.0)
    flipped = q * np.where(np.arange(len(q)) % 2 == 0, 1.0, -1.0)[:, None]
    a, b = CartesianDMP.fit(t, y, q), CartesianDMP.fit(t, y, flipped)
    np.testing.assert_allclose(a.weights_, b.weights_, atol=1e-9)


# ---------------------------------------------------------------------- temporal scaling


def test_temporal_scaling_keeps_the_path(dmp_1):
    _, nominal, _ = dmp_1.rollout(DT)
    state, ys = dmp_1.initial_state(), []
    for _ in range(4000):
        ys.append(state.y)
        state = dmp_1.step(state, DT, tau_scale=0.5)
    ys = np.array(ys)
    # Half speed: sample 2i of the slow run is sample i of the nominal run (same phase).
    np.testing.assert_allclose(ys[::2][: len(nominal) - 1], nominal[:-1], atol=1e-4)


def test_k_tau_to_epsilon_stops_and_resumes_smoothly(dmp_1):
    """The hand approaches mid-motion (d: 0.4 m -> 0 -> 0.4 m, smooth): the robot stops, then carries on."""
    cfg = default_config().safety
    n = 3600
    t = np.arange(n) * DT
    distance = 0.4 - 0.4 * np.exp(-(((t - 1.2) / 0.35) ** 2))
    state, ys, ks = dmp_1.initial_state(), [], []
    for i in range(n):
        k = speed_scale(distance[i], cfg.d_s, cfg.d_u, cfg.delta)
        ys.append(state.y)
        ks.append(k)
        state = dmp_1.step(state, DT, tau_scale=k)
    ys, ks = np.array(ys), np.array(ks)
    speed = np.linalg.norm(np.diff(ys, axis=0), axis=1) / DT
    stopped = ks[:-1] < 1e-6
    assert stopped.any()
    assert speed[stopped].max() < 1e-6  # m/s
    after = np.arange(speed.size) > np.flatnonzero(stopped)[-1]
    assert speed[after].max() > 0.1  # m/s: moving again afterwards
    assert np.linalg.norm(ys[-1] - dmp_1.g_) < 0.02
    # No velocity jump anywhere: the per-step change of velocity stays under 5 mm/s.
    assert np.max(np.linalg.norm(np.diff(np.diff(ys, axis=0), axis=0), axis=1) / DT) < 5e-3


# ---------------------------------------------------------------------- bad input


def test_bad_demonstrations_get_clear_errors():
    t, y, q = reach_demo(PICK, SLOT_1, q_yaw(0.0), q_yaw(1.0), 1.0)
    with pytest.raises(ValueError, match="at least 5 samples"):
        CartesianDMP.fit(t[:0], y[:0], q[:0])
    y_nan = y.copy()
    y_nan[7, 1] = np.nan
    with pytest.raises(ValueError, match="positions has NaN or inf at sample 7"):
        CartesianDMP.fit(t, y_nan, q)
    with pytest.raises(ValueError, match="not a unit quaternion"):
        CartesianDMP.fit(t, y, q * 1.5)
    with pytest.raises(ValueError, match="strictly increasing; sample 3"):
        CartesianDMP.fit(np.r_[t[:3], t[2], t[4:]], y, q)
    with pytest.raises(ValueError, match=r"positions must have shape \(101, 3\)"):
        CartesianDMP.fit(t, y[:, :2], q)


def test_bad_step_arguments_get_clear_errors(dmp_1):
    s = dmp_1.initial_state()
    with pytest.raises(ValueError, match="dt must be a positive"):
        dmp_1.step(s, 0.0)
    with pytest.raises(ValueError, match="tau_scale"):
        dmp_1.step(s, DT, tau_scale=0.0)
    with pytest.raises(ValueError, match="tau_scale"):
        dmp_1.step(s, DT, tau_scale=float("nan"))
    with pytest.raises(ValueError, match="tau must be a positive"):
        CartesianDMP(-1.0, dmp_1.y0_, dmp_1.g_, dmp_1.q0_, dmp_1.go_, dmp_1.weights_, dmp_1.params)
    with pytest.raises(ValueError, match="NaN"):
        switch_state(dataclasses.replace(s, y=np.full(3, np.nan)), dmp_1, dmp_1)


def _fields(state: DMPState) -> np.ndarray:
    return np.concatenate([np.ravel(getattr(state, f.name)) for f in dataclasses.fields(state)])


@pytest.mark.parametrize(
    "start_steps, n_steps, tau_scale",
    [(0, 1, 1.0), (0, 33, 1.0), (700, 33, 0.4), (1500, 100, 0.05)],
)
def test_advance_equals_repeated_steps(dmp_1, dmp_4, start_steps, n_steps, tau_scale):
    state = dmp_1.initial_state()
    for _ in range(start_steps):
        state = dmp_1.step(state, 1e-3)
    if start_steps:
        # mid-motion, so r, o and y0 are not at their defaults
        state = switch_state(state, dmp_1, dmp_4)
    ref, path = state, []
    for _ in range(n_steps):
        ref = dmp_4.step(ref, 1e-3, tau_scale=tau_scale)
        path.append(np.concatenate([ref.y, ref.q]))
    final, ys, qs = dmp_4.advance(state, 1e-3, n_steps, tau_scale=tau_scale)
    np.testing.assert_allclose(_fields(final), _fields(ref), atol=1e-12)
    np.testing.assert_allclose(np.hstack([ys, qs]), path, atol=1e-12)
    # the tolerance is tight enough to see an off-by-one step (a wrong phase or filter index)
    if n_steps > 1:
        assert np.abs(np.hstack([ys, qs])[1:] - np.array(path)[:-1]).max() > 1e-9


def test_advance_rejects_bad_arguments(dmp_1):
    with pytest.raises(ValueError, match="n_steps"):
        dmp_1.advance(dmp_1.initial_state(), 1e-3, 0)
    with pytest.raises(ValueError, match="tau_scale"):
        dmp_1.advance(dmp_1.initial_state(), 1e-3, 5, tau_scale=0.0)


@pytest.mark.parametrize("substeps", [1, 4])
def test_batch_rollout_equals_repeated_steps(dmp_1, dmp_4, substeps):
    """The vectorised eq. 2 of dmp/batch.py (augmentation) is pinned to CartesianDMP.step."""
    from hrc_viz.dmp.batch import rollout_positions

    sample_dt, counts = 1.0 / 30.0, [40, 55]
    batch = rollout_positions([dmp_1, dmp_4], sample_dt, counts, substeps=substeps)

    def stepped(dmp, n, h):
        state, out = dmp.initial_state(), []
        for _ in range(n):
            out.append(state.y)
            for _ in range(substeps):
                state = dmp.step(state, h)
        return np.array(out)

    for dmp, n, ys in zip((dmp_1, dmp_4), counts, batch):
        assert ys.shape == (n, 3)
        np.testing.assert_allclose(ys, stepped(dmp, n, sample_dt / substeps), rtol=0, atol=1e-12)
        # the bound can fail: the same steps at a 10 % longer dt are millimetres away
        assert np.abs(ys - stepped(dmp, n, 1.1 * sample_dt / substeps)).max() > 1e-3
