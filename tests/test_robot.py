"""The Panda model, reachability of the workcell, IK tracking at 1 kHz, meshes and the robot interface."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pinocchio as pin
import pytest

from hrc_viz import quaternion as quat
from hrc_viz.config import default_config
from hrc_viz.dmp import switch_state
from hrc_viz.robot import IKSolver, Panda, Pose, SimulatedPanda, panda_urdf, taught_motions
from hrc_viz.robot.meshes import link_meshes, load_mesh

DT = 0.001  # s, the 1 kHz control period
MM, DEG = 1e-3, np.radians(1.0)


@functools.lru_cache(maxsize=1)
def setup():
    cfg = default_config()
    panda = Panda.from_config(cfg)
    return cfg, panda, IKSolver(panda, cfg.robot), taught_motions(cfg)


def pick_q():
    cfg, panda, ik, tm = setup()
    return ik.solve(panda.q_rest, tm.pick_position, tm.pick_orientation).q


def track(ik: IKSolver, panda: Panda, q0, positions, orientations):
    """Follow a sampled pose path one IK step per sample; return joints (n, 7) and the true TCP errors."""
    q, qs, pos_err, ori_err = q0, [], [], []
    for y, o in zip(positions, orientations):
        q = ik.step(q, y, o, DT).q
        p, r = panda.tcp_pose(q)
        qs.append(q)
        pos_err.append(np.linalg.norm(p - y))
        ori_err.append(quat.angle_between(r, o))
    return np.array(qs), np.array(pos_err), np.array(ori_err)


def test_urdf_comes_from_the_installed_package_and_the_model_is_the_arm():
    urdf, root = panda_urdf()
    assert (
        urdf.is_file() and "cmeel.prefix" in urdf.parts and (root / "example-robot-data").is_dir()
    )
    _, panda, _, _ = setup()
    assert panda.model.nq == 7  # fingers locked
    assert [panda.model.names[i] for i in range(1, 8)] == [f"panda_joint{i}" for i in range(1, 8)]


def test_tcp_frame_sits_between_the_fingertips_where_the_urdf_puts_its_own_tcp():
    cfg, panda, _, _ = setup()
    q = panda.q_rest
    pin.framesForwardKinematics(panda.model, panda.data, q)
    hand = panda.data.oMf[panda.model.getFrameId("panda_hand")]
    tcp = panda.data.oMf[panda.tcp_id]
    offset = hand.actInv(tcp)
    np.testing.assert_allclose(offset.translation, [0.0, 0.0, cfg.robot.tcp_offset], atol=1e-12)
    urdf_tcp = panda.data.oMf[panda.model.getFrameId("panda_hand_tcp")]
    np.testing.assert_allclose(tcp.translation, urdf_tcp.translation, atol=1e-9)
    left = panda.data.oMf[panda.model.getFrameId("panda_leftfinger")].translation
    right = panda.data.oMf[panda.model.getFrameId("panda_rightfinger")].translation
    assert np.linalg.norm(left - right) == pytest.approx(0.08, abs=1e-9)  # locked open, 4 cm each


def test_base_placement_comes_from_config():
    cfg, panda, _, _ = setup()
    pin.framesForwardKinematics(panda.model, panda.data, panda.q_rest)
    base = panda.data.oMf[panda.model.getFrameId("panda_link0")]
    np.testing.assert_allclose(base.translation, cfg.workcell.robot_base.position, atol=1e-12)
    yaw = cfg.workcell.robot_base.yaw
    np.testing.assert_allclose(base.rotation, pin.utils.rotate("z", yaw), atol=1e-12)
    moved = dataclasses.replace(
        cfg,
        workcell=dataclasses.replace(
            cfg.workcell,
            robot_base=dataclasses.replace(cfg.workcell.robot_base, position=(0.0, 0.0, 0.1)),
        ),
    )
    shift = np.array([0.0, 0.0, 0.1]) - np.array(cfg.workcell.robot_base.position)
    np.testing.assert_allclose(
        Panda.from_config(moved).tcp_pose(panda.q_rest)[0],
        panda.tcp_pose(panda.q_rest)[0] + shift,
        atol=1e-12,
    )


def test_loading_area_and_every_slot_are_reachable_within_joint_limits_with_margin():
    cfg, panda, ik, tm = setup()
    margin = 0.1  # rad, twice the IK's clamp, so the clamp is not what keeps the solution inside
    q = pick_q()
    targets = [
        (tm.pick_position, tm.pick_orientation),
        (tm.pick_position - [0, 0, cfg.robot.approach_height], tm.pick_orientation),
    ]
    for place, orientation in zip(tm.place_positions, tm.place_orientations):
        targets += [
            (place, orientation),
            (place - [0, 0, cfg.robot.approach_height], orientation),
        ]  # above and at the slot
    for position, orientation in targets:
        result = ik.solve(q, position, orientation)
        assert max(result.position_error, result.orientation_error) <= ik.config.tolerance, position
        assert panda.within_limits(result.q, margin), (position, result.q)


def test_a_pose_out_of_reach_is_reported_not_faked():
    _, panda, ik, _ = setup()
    result = ik.solve(panda.q_rest, np.array([2.0, 2.0, 0.5]), quat.IDENTITY)
    assert (
        result.position_error > 0.5
        and np.all(np.isfinite(result.q))
        and panda.within_limits(result.q)
    )


@pytest.mark.parametrize("slot", range(4))
def test_ik_tracks_each_taught_rollout_within_1mm_and_1deg(slot):
    _, panda, ik, tm = setup()
    _, y, o = tm.to_slot[slot].rollout(DT)
    qs, pos_err, ori_err = track(ik, panda, pick_q(), y, o)
    assert pos_err.max() <= 1 * MM and ori_err.max() <= 1 * DEG, (pos_err.max(), ori_err.max())
    assert all(panda.within_limits(q) for q in qs)
    assert np.all(np.abs(np.diff(qs, axis=0)) <= panda.velocity_limit * DT + 1e-12)


def test_ik_tracks_a_mid_motion_switch():
    _, panda, ik, tm = setup()
    state = tm.to_slot[0].initial_state()
    ys, qs = [], []
    for k in range(4500):  # the third-order DMP settles within 1 mm 2 s after its nominal end
        if k == 1000:  # switch slot 1 -> slot 4 mid-motion (eqs. 10-12)
            state = switch_state(state, tm.to_slot[0], tm.to_slot[3])
        dmp = tm.to_slot[0] if k < 1000 else tm.to_slot[3]
        ys.append(state.y)
        qs.append(state.q)
        state = dmp.step(state, DT)
    _, pos_err, ori_err = track(ik, panda, pick_q(), np.array(ys), np.array(qs))
    assert pos_err.max() <= 1 * MM and ori_err.max() <= 1 * DEG
    np.testing.assert_allclose(ys[-1], tm.place_positions[3], atol=1 * MM)


def test_tracking_bound_can_fail_a_too_slow_arm():
    """The same check on a deliberately crippled solver (5 % of the velocity limits) must fail."""
    cfg, panda, _, tm = setup()
    slow = IKSolver(
        panda,
        dataclasses.replace(cfg.robot, ik=dataclasses.replace(cfg.robot.ik, velocity_scale=0.05)),
    )
    _, y, o = tm.to_slot[0].rollout(DT)
    _, pos_err, _ = track(slow, panda, pick_q(), y, o)
    assert pos_err.max() > 1 * MM


def test_a_jumping_target_is_approached_within_velocity_limits_and_reached():
    _, panda, ik, tm = setup()
    q = pick_q()
    target = tm.place_positions[0]
    steps = []
    for _ in range(3000):
        result = ik.step(q, target, tm.place_orientations[0], DT)
        steps.append(np.abs(result.q - q))
        q = result.q
    assert np.all(np.array(steps) <= panda.velocity_limit * DT + 1e-12)
    assert result.position_error < 1e-5 and result.orientation_error < 1e-5


def test_near_the_wrist_singularity_steps_stay_bounded_and_finite():
    """Joint 6 near 0 aligns the axes of joints 5 and 7: J loses rank; damping must keep dq bounded."""
    _, panda, ik, _ = setup()
    q = np.array([0.0, 0.3, 0.0, -1.5, 0.0, 0.05, 0.0])
    jacobian = pin.computeFrameJacobian(
        panda.model, panda.data, q, panda.tcp_id, pin.LOCAL_WORLD_ALIGNED
    )
    assert np.sqrt(np.linalg.det(jacobian @ jacobian.T)) < ik.config.manipulability_threshold
    position, orientation = panda.tcp_pose(q)
    # a turn about the singular direction (tool x) asks for large joint rates in an undamped pseudo-inverse
    turned = quat.multiply(orientation, quat.from_axis_angle([1.0, 0.0, 0.0], 0.3))
    for _ in range(500):
        result = ik.step(q, position, turned, DT)
        assert np.all(np.isfinite(result.q))
        assert np.all(np.abs(result.q - q) <= panda.velocity_limit * DT + 1e-12)
        q = result.q
    assert result.orientation_error < 0.3  # it made progress


def test_non_finite_targets_and_bad_joint_vectors_are_refused():
    _, panda, ik, _ = setup()
    with pytest.raises(ValueError, match="not finite"):
        ik.step(panda.q_rest, np.array([np.nan, 0.0, 0.3]), quat.IDENTITY, DT)
    with pytest.raises(ValueError, match="shape"):
        panda.tcp_pose(np.zeros(9))
    with pytest.raises(ValueError, match="dt"):
        ik.step(panda.q_rest, np.zeros(3), quat.IDENTITY, 0.0)


def test_meshes_load_once_and_poses_follow_the_joints():
    cfg, panda, _, _ = setup()
    meshes = link_meshes(panda)
    assert [m.name for m in meshes] == [g.name for g in panda.visual_model.geometryObjects]
    assert all(
        len(m.mesh.faces) > 100 and m.mesh.visual.vertex_colors.shape == (len(m.mesh.vertices), 4)
        for m in meshes
    )
    assert link_meshes(panda)[3].mesh is meshes[3].mesh  # cached: a second call loads nothing
    assert load_mesh.cache_info().currsize >= len(
        {g.meshPath for g in panda.visual_model.geometryObjects}
    )
    positions, orientations = panda.visual_poses(panda.q_rest)
    assert positions.shape == (len(meshes), 3) and orientations.shape == (len(meshes), 4)
    np.testing.assert_allclose(
        positions[0], cfg.workcell.robot_base.position, atol=1e-12
    )  # link0 sits on the base
    hand_before = positions[8].copy()
    q = panda.q_rest.copy()
    q[0] += 0.2
    moved, _ = panda.visual_poses(q)
    np.testing.assert_allclose(moved[0], positions[0], atol=1e-12)  # the base does not move
    assert np.linalg.norm(moved[8] - hand_before) > 0.05


def test_simulated_panda_follows_commands_on_its_clock():
    cfg, panda, _, tm = setup()
    robot = SimulatedPanda(cfg, Pose(tm.pick_position, tm.pick_orientation), panda=panda)
    _, y, o = tm.to_slot[2].rollout(DT)
    for position, orientation in zip(y, o):
        robot.command(Pose(position, orientation))
    state = robot.state()
    assert state.time == pytest.approx(len(y) * DT)
    np.testing.assert_allclose(state.tcp.position, tm.place_positions[2], atol=1 * MM)
    assert state.position_error < 1 * MM
    with pytest.raises(ValueError, match="not reachable"):
        SimulatedPanda(cfg, Pose(np.array([2.0, 2.0, 0.5]), quat.IDENTITY), panda=panda)
