"""The supervisor driving a Franka through franky, against franky-sim over the libfranka protocol.

franky-sim runs as its own process on a free loopback address (a fixture
starts it and always stops it).  Every property is checked on the state the
robot reports (joints -> TCP), never on what was commanded.
"""

from __future__ import annotations

import gc
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from hrc_viz.config import load_config
from hrc_viz.data import load
from hrc_viz.robot import Pose, taught_motions
from hrc_viz.robot.franky import FrankyRobot, RobotError, parse_robot_url, thread_scheduling
from hrc_viz.robot.franky_sim import SimProcess, free_loopback_host
from hrc_viz.supervisor import Supervisor
from hrc_viz.supervisor.replay import replay_session
from hrc_viz.supervisor.robot_cycle import RobotPhase

ROOT = Path(__file__).resolve().parent.parent
CFG = load_config()
MOTIONS = taught_motions(CFG)
START = Pose(MOTIONS.pick_position, MOTIONS.pick_orientation)
PERIOD = 1.0 / CFG.camera.rate_hz


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    pytest.importorskip(
        "franky", reason="the franky extra is not installed (make test installs it)"
    )
    with SimProcess(log=tmp_path_factory.mktemp("sim") / "franky-sim.log") as process:
        yield process


def speeds(samples: list[tuple[float, np.ndarray]], window: float = 0.02) -> np.ndarray:
    """Measured TCP speeds m/s over ``window`` s of robot time, from (time, TCP) samples."""
    t = np.array([s[0] for s in samples])
    x = np.array([s[1] for s in samples])
    j = np.searchsorted(t, t + window)
    ok = j < len(t)
    i, j = np.flatnonzero(ok), j[ok]
    return np.linalg.norm(x[j] - x[i], axis=1) / (t[j] - t[i])


# franky's joint impedance tracker keeps the last target's joint velocity until the next target
# comes: a command that comes late lets the arm run on ahead of it, at the target's speed, for as long
# as it is late, and the arm takes about the controller's response time (48 ms of robot time, the
# bench's command-to-state latency) to come back.  On a busy host the loop is often late by 1-8 ms,
# and the run-on of a few late commands in a row, not a tracking fault, made this test fail at
# 11.9-13.5 mm with two busy processes beside it (at most 4.1 mm here without them).
RUN_ON_WINDOW = 0.05  # s of robot time


def run_on(times: np.ndarray, speeds: np.ndarray, window: float = RUN_ON_WINDOW) -> np.ndarray:
    """For each command, how far (m) the arm may have run on past its targets in the last ``window`` s.

    ``times[i]`` is the robot's time when command i returned, ``speeds[i]`` the speed (m/s) of the
    target it sent (0 where a hold came before it: a hold sends no velocity).  The gap before command
    i beyond one control period, at the previous target's speed, is how far the arm ran on in it.
    """
    late = np.clip(np.diff(times, prepend=times[0]) - 1.0 / CFG.control.rate_hz, 0.0, None)
    ran = late * np.concatenate([[0.0], speeds[:-1]])
    total = np.concatenate([[0.0], np.cumsum(ran)])
    first = np.searchsorted(times, times - window)
    return total[1:] - total[first]


def test_run_on_sums_the_late_gaps_of_the_last_window_at_the_previous_targets_speed():
    period = 1.0 / CFG.control.rate_hz
    times = np.array([0.0, 1.0, 2.0, 7.0, 8.0, 70.0, 71.0]) * period
    speeds = np.array([0.3, 0.3, 0.3, 0.5, 0.0, 0.2, 0.2])
    # 4 periods late at 0.3 m/s (the target before the gap), then a hold (speed 0) before a long gap
    expected = np.array([0, 0, 0, 1.2e-3, 1.2e-3, 0, 0])
    np.testing.assert_allclose(run_on(times, speeds), expected, atol=1e-12)


def test_a_replayed_worker_for_20_s_the_measured_tcp_follows_the_dmp(sim):
    robot = FrankyRobot(sim.host, CFG, START)
    try:
        demo = load(ROOT / "assets" / "demo_recordings.npz")
        sup, source = replay_session(CFG, demo, range(len(demo)), oracle=True, robot=robot)
        errors, path, times, speeds = [], [], [], []
        command, hold = robot.command, robot.hold
        last = [None]  # the last target sent, None after a hold (it sends no velocity)

        def recorded(pose: Pose) -> None:
            command(pose)
            measured = robot.state()
            errors.append(measured.position_error)  # from the target sent now (queued lead s ago)
            path.append(measured.tcp.position)
            times.append(measured.time)
            step = 0.0 if last[0] is None else np.linalg.norm(pose.position - last[0])
            speeds.append(float(step) * CFG.control.rate_hz)
            last[0] = pose.position.copy()

        def held(period: float) -> None:
            hold(period)
            last[0] = None

        robot.command, robot.hold = recorded, held
        t = 0.0
        while robot.state().time < 20.0:
            sup.tick(source.read(t), PERIOD)
            t += PERIOD
    finally:
        robot.close()
    travelled = float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))
    assert robot.commands > 5000 and travelled > 1.0, (robot.commands, travelled)
    assert sup.metrics.robot_parts >= 1
    # The loop ran on the robot's clock: never ahead of it (a wall-clock or free-running loop would
    # be, franky-sim running slower than real time), and behind it only by the periods it missed
    # (sup.t counts ticks; a tick that comes late finds the robot's clock further on: 0.23 s of 20
    # on a machine with both cores busy, 1.17 s with a third process on them).  A loop that waited
    # two of the robot's periods per tick would be at 10 s.
    assert 16.0 < sup.t < 20.2, sup.t
    # Within 1 cm of the DMP's target at every step, beyond what the arm ran on while late (above).
    errors, ran = np.array(errors), run_on(np.array(times), np.array(speeds))
    worst = int(np.argmax(errors - ran))
    assert errors[worst] - ran[worst] < 0.01, (
        f"measured TCP {errors[worst] * 1e3:.1f} mm from the DMP's, of which "
        f"{ran[worst] * 1e3:.1f} mm run on while late; largest {errors.max() * 1e3:.1f} mm"
    )


def test_a_loop_that_stops_commanding_leaves_the_arm_held_at_its_last_target(sim):
    """The loop stops at the taught motion's fastest step (0.52 m/s) for 0.6 s.  The tracker would
    keep that target's velocity and the arm rest about 40 mm past it (the bench's baseline row);
    the watchdog holds the target at rest after hold_after, and the arm comes back to it.  With
    the watchdog's hold_after at 1 s (never within the pause) this fails at 40 mm (tried)."""
    _, y, o = MOTIONS.to_slot[0].rollout(1.0 / CFG.control.rate_hz)
    fastest = int(np.argmax(np.linalg.norm(np.diff(y, axis=0), axis=1))) + 1
    robot = FrankyRobot(sim.host, CFG, Pose(y[0], o[0]))
    try:
        for k in range(fastest + 1):
            robot.command(Pose(y[k], o[k]))
        paused = robot.state().time + 0.6  # the queued targets (lead), the hold, the swing
        while robot.state().time < paused:
            time.sleep(0.01)
        rested = float(np.linalg.norm(robot.state().tcp.position - y[fastest]))
        assert rested < 0.005, f"{rested * 1e3:.1f} mm past the last target"
        assert robot.holds == 1
        # and the loop goes on from there: from rest, at 0.5 m/s at once, the arm swings about
        # its targets (up to 25 mm behind, then 22 mm ahead on franky-sim) for about 0.5 s; the
        # supervisor instead waits for the arm to rest and eases in (the test after this one)
        for k in range(fastest + 1, fastest + 700):
            robot.command(Pose(y[k], o[k]))
        error = robot.state().position_error  # from the target sent now (queued lead s ago)
        assert error < 0.005 and robot.fault is None and robot.holds == 1, error
    finally:
        robot.close()


def test_a_late_loop_holds_the_arm_itself_where_the_watchdog_was_kept_from_it(sim):
    """The watchdog's thread kept from running (stopped here; on a busy machine, starved) while
    the loop is 50 ms late at the taught motion's fastest step: the loop's next command holds
    the last target sent at rest itself and drops its own, which would start the arm again at
    full speed; the arm rests at the held target.  (lead 0: the loop sends its targets itself,
    with no watchdog to send the queue.)  Without the loop's own hold the arm went on, no hold
    counted, and this fails (tried)."""
    import dataclasses

    fcfg = dataclasses.replace(CFG.robot.franky, lead=0.0)
    _, y, o = MOTIONS.to_slot[0].rollout(1.0 / CFG.control.rate_hz)
    fastest = int(np.argmax(np.linalg.norm(np.diff(y, axis=0), axis=1))) + 1
    robot = FrankyRobot(sim.host, CFG, Pose(y[0], o[0]), fcfg=fcfg)
    try:
        for k in range(fastest + 1):
            robot.command(Pose(y[k], o[k]))
        robot._watch_stop.set()  # the watchdog's thread ends within a poll
        late = robot.state().time + 0.05
        while robot.state().time < late:
            time.sleep(0.002)
        robot.command(Pose(y[fastest + 1], o[fastest + 1]))
        assert robot.holds == 1
        robot.hold(0.6)  # what the supervisor does after a hold, on the robot's clock
        rested = float(np.linalg.norm(robot.state().tcp.position - y[fastest]))
        assert rested < 0.005 and robot.state().position_error < 0.005, rested
    finally:
        robot.close()


def test_after_a_hold_the_supervisor_waits_for_the_arm_to_rest_then_eases_it_back_in(sim):
    """The supervisor's loop stops on its way to a slot, at over 0.45 m/s, for 0.1 s of robot
    time beyond its queued targets.  The watchdog holds the target, and the arm, stopped from
    full speed, swings about it for about 0.4 s.  The supervisor keeps k_tau at 0 until it
    rests there, then raises it over resume_after_hold.  Given its targets at full speed at
    once instead, the arm was thrown off its motion in 4 of 4 runs here (up to 1.1 m off,
    joints at 6-28 rad/s), and in 1 of 3 when the supervisor waited for the arm to rest but
    did not ease in (152 mm, 4.8 rad/s; README, Driving a Franka).  Now it stays within 20 mm
    of its targets (5-9 mm in the README's runs), its joints within the FR3's speed limits; at
    resume_after_hold 0 this fails (tried)."""
    robot = FrankyRobot(sim.host, CFG, START)
    try:
        limits = robot.panda.velocity_limit
        sup = Supervisor(CFG, robot=robot, motions=MOTIONS)
        away = START.position + np.array([0.0, 0.0, 0.6])  # far above: full speed
        while not (sup.phase is RobotPhase.TO_SLOT and sup.cycle.tcp_speed(sup.k_tau) > 0.45):
            sup.tick(away, PERIOD)
        errors, joint_speeds, command = [], [], robot.command

        def recorded(pose: Pose) -> None:
            command(pose)
            errors.append(robot.state().position_error)  # from the target sent now
            joint_speeds.append(np.abs(np.array(robot._robot.state.dq)) / limits)

        robot.command = recorded
        pause = robot.state().time + robot.lead + 0.1  # the queued targets, then 0.1 s
        while robot.state().time < pause:
            time.sleep(0.005)
        assert robot.holds == 1
        end = robot.state().time + 1.5
        while robot.state().time < end and sup.phase is RobotPhase.TO_SLOT:
            sup.tick(away, PERIOD)
    finally:
        robot.close()
    kinds = [e.kind for e in sup.events]
    assert kinds.count("robot_held") == 1 and kinds.count("robot_resumed") == 1, kinds[-6:]
    assert len(errors) > 500 and robot.fault is None, len(errors)
    assert max(errors) < 0.02, f"{max(errors) * 1e3:.1f} mm from its target after the hold"
    fastest = float(np.max(joint_speeds))
    assert fastest < 1.0, f"a joint at {fastest:.2f} of its speed limit after the hold"


def test_a_joint_faster_than_its_limit_is_a_robot_error_and_a_stop(sim):
    """With speed_stop at 0.05 (0.13 rad/s for joints 1-4), the taught motion's joints go faster
    than it within its first half: a RobotError names the joint and its speed, the tracker is
    stopped, and every later call raises the same.  At 1.0 the same motion streams through
    (the other tests), so the check can pass and fail."""
    import dataclasses

    fcfg = dataclasses.replace(CFG.robot.franky, speed_stop=0.05)
    _, y, o = MOTIONS.to_slot[0].rollout(1.0 / CFG.control.rate_hz)
    robot = FrankyRobot(sim.host, CFG, Pose(y[0], o[0]), fcfg=fcfg)
    try:
        with pytest.raises(
            RobotError, match=r"joint \d moved at \d+\.\d\d rad/s, faster than"
        ) as err:
            for k in range(len(y) // 2):
                robot.command(Pose(y[k], o[k]))
        assert "0.05 x its speed limit" in str(err.value) and "the robot is stopped" in str(
            err.value
        )
        assert robot._tracker is None and robot.fault is err.value
        with pytest.raises(RobotError) as again:
            robot.state()
        assert again.value is err.value
    finally:
        robot.close()


def busy(seconds: float) -> None:
    """Python work holding the interpreter (the worst case for the watchdog's thread), as the
    intention model's numpy LSTM does between two samples."""
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        pass


def test_the_loops_work_between_samples_runs_while_the_arm_moves_on_its_queued_targets(sim):
    """15 ms of work after every sample, more than hold_after (the shipped LSTM's update took
    24-30 ms here beside franky-sim before one torch thread, 11-15 ms in the whole demo replay
    since), on the way to a slot at full speed.  The targets are queued lead (50 ms) ahead, so
    the arm moves on them meanwhile: no hold, the arm within 1 cm of the target sent (0 holds
    in 6 runs here).  Sent by the loop itself (lead 0), the watchdog held the arm 7-8 times in
    the same second (tried).  At 20 ms (the bench's row) the loop, with its 33 IK steps a
    sample, has about 7 ms a sample to spare here: it held the arm once in 1-2 of 6 runs, at
    this commit and before it, and this test failed so in 3 of 10 runs of the file.  (At 30 ms
    the queue ran dry every 13 samples or so.)"""
    gc.collect()  # the earlier tests' robots collected now, not within the timed second
    robot = FrankyRobot(sim.host, CFG, START)
    try:
        sup = Supervisor(CFG, robot=robot, motions=MOTIONS)
        away = START.position + np.array([0.0, 0.0, 0.6])  # far above: full speed
        while sup.phase is not RobotPhase.TO_SLOT:
            sup.tick(away, PERIOD)
        errors, fastest, end = [], 0.0, robot.state().time + 1.0
        while robot.state().time < end and sup.phase is RobotPhase.TO_SLOT:
            sup.tick(away, PERIOD)
            errors.append(robot.state().position_error)
            fastest = max(fastest, sup.cycle.tcp_speed(sup.k_tau))
            busy(0.015)
    finally:
        robot.close()
    assert robot.holds == 0 and robot.fault is None, robot.holds
    assert len(errors) > 20 and fastest > 0.45, (len(errors), fastest)
    assert max(errors) < 0.01, f"{max(errors) * 1e3:.1f} mm from the target sent"


def test_the_hand_within_d_u_keeps_the_measured_tcp_below_1_cm_per_s(sim):
    """Held near the TCP from the start, then put there mid-motion; moved away, the robot goes on."""
    d_u = CFG.safety.d_u
    robot = FrankyRobot(sim.host, CFG, START)
    try:
        sup = Supervisor(CFG, robot=robot, motions=MOTIONS)
        samples: list[tuple[float, np.ndarray]] = []

        def run(seconds: float, hand) -> list[tuple[float, np.ndarray]]:
            out = []
            end = robot.state().time + seconds
            while robot.state().time < end:
                sup.tick(hand() if callable(hand) else hand, PERIOD)
                st = robot.state()
                out.append((st.time, st.tcp.position))
            return out

        near = START.position + np.array([0.0, 0.6 * d_u, 0.0])
        held = run(2.0, near)
        assert sup.phase is RobotPhase.PICKING  # k_tau = epsilon pauses the pick too
        assert speeds(held).max() < 0.01, speeds(held).max()

        away = START.position + np.array([0.0, 0.0, 0.6])  # far above: full speed
        while sup.phase is not RobotPhase.TO_SLOT:
            run(PERIOD, away)
        moving = run(0.5, away)
        assert speeds(moving).max() > 0.05  # the measure sees motion when there is some

        tcp = sup.tcp.copy()  # the hand appears beside the moving TCP and stays
        stopping = run(2.0, tcp + np.array([0.0, 0.0, 0.6 * d_u]))
        t0 = stopping[0][0]
        # the arm, at 0.23-0.29 m/s when the hand came, was below 1 cm/s from 0.20 s on in half of
        # 12 runs and from 0.30-0.34 s in the others (README): checked from 0.5 s
        late = [s for s in stopping if s[0] > t0 + 0.5]
        v = speeds(late)
        samples = stopping
        assert v.max() < 0.01, f"{v.max() * 100:.2f} cm/s after 0.5 s within d_u"
    finally:
        robot.close()
    assert len(samples) > 30


def test_a_hand_within_d_u_stops_the_arm_on_the_targets_already_queued(sim):
    """The targets are queued lead (50 ms) ahead; the supervisor's k_tau is played on them too
    (``set_speed_scale``), so the hand that comes within d_u stops the arm from the sample it
    is seen in.  From 0.44 m/s the measured TCP went on 20.6-21.1 mm in 4 runs here (20.4-22.0
    with a busy process beside them): the arm trails its targets by the controller's lag, and
    brakes from there.  Played at the pace they were made at (``played_as_made``), the
    queued targets ran on at full speed for their 50 ms, the arm went on 43.4-43.6 mm, and this
    fails (tried; the bench runs both).  Not run beside it here: on a busy machine the loop
    comes late, its queue runs short, and how far that one runs on varies (18.9 mm once)."""
    from hrc_viz.bench.franky import stopping_travel

    travel, speed, _, k_tau = stopping_travel(sim.host, CFG, START)
    assert k_tau < 1e-6, k_tau  # (the hand within d_u: epsilon)
    assert speed > 0.3, speed  # (measured: the arm moved when the hand came)
    assert travel < 0.025, f"{travel * 1e3:.1f} mm on after the hand came within d_u"


def test_a_hand_that_leaves_at_once_restarts_the_arm_without_a_jump(sim):
    """The hand within d_u beside the TCP for 1 s at 0.45 m/s, then far away in one sample (a
    dragged hand).  k_tau rises over speed_up_time (0.2 s), so in the second after, the arm
    stays within 7.5-7.8 mm of its targets, its fastest joint at 0.52 of its limit (3 runs;
    the whole taught motion without a stop: 4.5 mm, 0.48-0.49).  With k_tau back at once
    (``speed_up_time: 0``, the paper's) the targets start at full speed from rest: 22.5-23.2 mm
    and 0.86-0.87 of the limit (3 runs), and this fails (tried; the bench runs both)."""
    from hrc_viz.bench.franky import restart_after_stop

    error, fastest, holds, fault, k_tau = restart_after_stop(sim.host, CFG, START)
    assert not fault and holds == 0 and k_tau == 1.0, (fault, holds, k_tau)
    assert error < 0.012, f"{error * 1e3:.1f} mm from the targets after the restart"
    assert fastest < 0.65, f"a joint at {fastest:.2f} of its speed limit after the restart"


def may_raise_to_real_time() -> bool:
    import resource

    return os.geteuid() == 0 or resource.getrlimit(resource.RLIMIT_RTPRIO)[0] > 0


def test_real_time_priority_stays_in_libfrankas_loop_and_leaves_the_caller_as_it_was(sim):
    # libfranka raises the thread that runs a control loop to SCHED_FIFO 99 where it may and
    # never lowers it; left in the caller, every thread and browser started later inherited
    # it, and a software-rendering chromium at that priority starved both cores of a CI run
    if not may_raise_to_real_time():
        pytest.skip("this process may not raise a thread to real time (not root, no rtprio)")
    caller = thread_scheduling()
    assert caller[0] == os.SCHED_OTHER
    robot = FrankyRobot(sim.host, CFG, START)
    try:
        assert thread_scheduling() == caller, "connecting and the move to the start"
        robot.hold(0.01)
        robot.command(START)
        robot.state()
        assert thread_scheduling() == caller, "streaming targets"
        real_time = [
            int(tid)
            for tid in os.listdir("/proc/self/task")
            if os.sched_getscheduler(int(tid)) == os.SCHED_FIFO
        ]
        assert real_time, "libfranka's 1 kHz loop thread runs at real-time priority"
        started: list[tuple[int, int]] = []
        thread = threading.Thread(target=lambda: started.append(thread_scheduling()))
        thread.start()
        thread.join()
        assert started == [caller], "a thread started after the robot inherits ordinary priority"
    finally:
        robot.close()
    assert thread_scheduling() == caller, "closing"


def test_a_simulator_killed_mid_motion_is_a_clear_error_and_a_stopped_loop(tmp_path):
    pytest.importorskip(
        "franky", reason="the franky extra is not installed (make test installs it)"
    )
    with SimProcess(log=tmp_path / "sim.log") as own:
        robot = FrankyRobot(own.host, CFG, START)
        sup = Supervisor(CFG, robot=robot, motions=MOTIONS)
        away = START.position + np.array([0.0, 0.0, 0.6])
        while sup.phase is not RobotPhase.TO_SLOT:
            sup.tick(away, PERIOD)
        own.kill()
        started = time.perf_counter()
        with pytest.raises(RobotError, match=f"Franka at {own.host}:.*robot is stopped") as info:
            for _ in range(300):
                sup.tick(away, PERIOD)
        assert time.perf_counter() - started < 5.0  # no hang
        with pytest.raises(RobotError) as again:  # and it stays stopped
            sup.tick(away, PERIOD)
        assert str(again.value) == str(info.value)
        robot.close()


class Vanished:
    """franky's Robot once the network to the robot is gone: still "in control", but its state
    cannot be read (franky raises ``RuntimeError: Net Exception``, seen when franky-sim was killed)."""

    def __init__(self, robot) -> None:
        self._robot = robot

    def __getattr__(self, name):
        return getattr(self._robot, name)

    @property
    def state(self):
        raise RuntimeError("Net Exception")


def test_a_state_that_cannot_be_read_is_a_robot_error_and_a_stop(sim):
    robot = FrankyRobot(sim.host, CFG, START)
    try:
        sup = Supervisor(CFG, robot=robot, motions=MOTIONS)
        away = START.position + np.array([0.0, 0.0, 0.6])
        while sup.phase is not RobotPhase.TO_SLOT:
            sup.tick(away, PERIOD)
        robot._robot = Vanished(robot._robot)
        expected = (
            f"Franka at {sim.host}: reading the robot's state failed: "
            "RuntimeError: Net Exception; the robot is stopped"
        )
        with pytest.raises(RobotError) as info:
            sup.tick(away, PERIOD)
        assert str(info.value) == expected
        assert robot._tracker is None  # the tracker was stopped
        with pytest.raises(RobotError, match="Net Exception"):  # and it stays stopped
            robot.state()
    finally:
        robot.close()


def test_a_refused_connection_names_the_address():
    pytest.importorskip(
        "franky", reason="the franky extra is not installed (make test installs it)"
    )
    host = free_loopback_host()
    started = time.perf_counter()
    with pytest.raises(RobotError, match=f"cannot connect to the Franka at {host}:1337"):
        FrankyRobot(host, CFG, START)
    assert time.perf_counter() - started < 5.0
    proc = subprocess.run(
        [sys.executable, "app.py", "--headless", "--robot", f"franky://{host}"],
        cwd=ROOT, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 2 and f"cannot connect to the Franka at {host}" in proc.stderr


def test_robot_urls():
    assert parse_robot_url("franky://172.16.0.2") == "172.16.0.2"
    with pytest.raises(ValueError, match="expected franky://HOST"):
        parse_robot_url("172.16.0.2")


def test_the_fr3_drawn_in_the_browser_has_the_panda_models_kinematics():
    pytest.importorskip("franky_sim", reason="the franky extra is not installed")
    from hrc_viz.robot.franky import fr3_model
    from hrc_viz.robot.meshes import link_meshes
    from hrc_viz.robot.panda import Panda

    fr3 = fr3_model(CFG)
    panda = Panda.from_config(CFG)
    assert fr3.lower[5] > 0.4 > panda.lower[5]  # the FR3's own limits, for the IK
    rng = np.random.default_rng(0)
    lower, upper = np.maximum(panda.lower, fr3.lower), np.minimum(panda.upper, fr3.upper)
    for q in rng.uniform(lower, upper, (100, 7)):
        assert np.linalg.norm(fr3.tcp_pose(q)[0] - panda.tcp_pose(q)[0]) < 1e-9
    meshes = link_meshes(fr3, CFG.robot.display_mesh_cell)
    assert len(meshes) == len(fr3.visual_model.geometryObjects) and all(
        len(m.mesh.faces) > 0 for m in meshes
    )


def test_the_status_says_how_often_the_watchdog_held_a_late_loops_target():
    from types import SimpleNamespace

    from hrc_viz.ui.web import WebApp

    robot = SimpleNamespace(label="franky://10.0.0.2", fault=None, commands=1200, holds=0)
    sup = SimpleNamespace(waiting_after_hold=None)
    app = SimpleNamespace(loop=SimpleNamespace(robot=robot, supervisor=sup))
    assert WebApp._robot_line(app).endswith("franky://10.0.0.2: connected, 1200 commands")
    robot.holds = 3
    assert WebApp._robot_line(app).endswith(
        "connected, 1200 commands, 3 held at rest (the loop came late)"
    )
    sup.waiting_after_hold = 0.2  # the supervisor waits for the arm to rest at the held target
    assert WebApp._robot_line(app).endswith(
        "3 held at rest (the loop came late); waiting 0.2 s for the arm to rest at its target"
    )
    assert "stopped" not in WebApp._robot_line(app)  # the word of a fault (the browser test's)
