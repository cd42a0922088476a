"""Benchmark rows of a Franka through franky, against franky-sim (its own process, on the cores the bench leaves free).

* **command cycle**: wall time of one ``FrankyRobot.command`` (IK, queue,
  and the wait until the loop is no more than ``lead`` ahead of the robot's
  clock): what bounds the supervisor's loop on a robot.
* **achieved command rate**: commands per second of robot time, and per
  wall second, while streaming a taught motion.
* **command-to-state latency**: robot time from a 5 mm TCP step command
  until the measured TCP has moved 0.5 mm (10 %) towards it: the queue's
  ``lead``, the controller's and the link's delay together, on the robot's
  own clock.
* **run-on after a pause**: the loop stops commanding for 0.5 s at the
  taught motion's fastest step; the measured TCP's distance from the last
  target sent (the queue's ``lead`` is sent first), the largest during the
  pause and at its end, in mm and in seconds
  of travel at that target's speed.  The tracker keeps the last target's
  velocity, so a late loop lets the arm run on; without the watchdog
  (``hold_after`` of 1 s, the baseline) its spring stops it ahead of the
  target, and with it (config.yaml's ``hold_after``) the arm is held at the
  last target (README, Driving a Franka).
* **watchdog holds while streaming**: how often the watchdog held a target
  while the taught motion streamed with no pause (0 where the loop kept up).
* **the loop's work between samples**: the supervisor's loop (hand far away)
  on its way to a slot, with :data:`WORK` s of Python work after every hand
  sample (the shipped LSTM's update took 24-30 ms beside franky-sim here),
  for 1 s of robot time: the watchdog's holds, with the targets queued
  ``lead`` ahead (config.yaml) and, the baseline, sent by the loop itself
  (``lead`` 0), :data:`PAUSED_RUNS` runs each.
* **the supervisor after a pause**: the supervisor's loop (hand far away,
  full speed) stops on its way to a slot at over 0.45 m/s, for 0.1 s of robot
  time beyond its queued targets, then goes on for 1.5 s; :data:`PAUSED_RUNS`
  runs each.  The largest distance of the measured TCP from the target sent
  at each command after the pause, the
  fastest joint as a share of its speed limit, and how long the supervisor
  kept k_tau at 0 for the arm to come to rest (``robot_resumed``).  With the
  watchdog the supervisor waits for the arm to rest and eases back in
  (README, Driving a Franka); the baseline is without the watchdog.
* **a hand within d_u**: the supervisor's loop on its way to a slot at over
  0.45 m/s; the hand appears within d_u beside the TCP and stays.  How far
  the measured TCP goes on from where it was when the supervisor gave the
  robot that sample's k_tau (the largest over 1 s), with the queued targets
  played at the supervisor's k_tau now and, the baseline, at the pace they
  were made at (``set_speed_scale`` not given), :data:`PAUSED_RUNS` runs
  each.
* **a hand that leaves at once**: as above, the hand within d_u for 1 s of
  robot time, then far away in one sample (a dragged hand).  In the second
  after, the largest distance of the measured TCP from the target sent and
  the fastest joint as a share of its speed limit, with k_tau rising over
  ``supervisor.speed_up_time`` (config.yaml) and, the baseline, back to 1 at
  once (``speed_up_time`` 0, the paper's), :data:`PAUSED_RUNS` runs each.
"""

from __future__ import annotations

import dataclasses
import math
import os
import statistics
import sys
import time

import numpy as np

from hrc_viz.bench import Row, bench
from hrc_viz.config import default_config
from hrc_viz.robot import Pose, taught_motions

PAUSED_RUNS = 3
WORK = 0.02  # s of Python work after each hand sample (the model's, the page's)


@bench("franky")
def franky_rows() -> list[Row]:
    try:
        import franky  # noqa: F401
    except ImportError:
        print("  franky: the franky extra is not installed; no rows", file=sys.stderr, flush=True)
        return []
    from hrc_viz.robot.franky import FrankyRobot
    from hrc_viz.robot.franky_sim import SimProcess

    cfg = default_config()
    motions = taught_motions(cfg)
    dt = 1.0 / cfg.control.rate_hz
    _, y, o = motions.to_slot[0].rollout(dt)
    start = Pose(y[0], o[0])
    with SimProcess() as sim:
        mine = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else set()
        others = set(range(os.cpu_count() or 1)) - mine
        if others:  # the simulator must not share the bench's pinned core
            os.sched_setaffinity(sim.process.pid, others)
        robot = FrankyRobot(sim.host, cfg, start)
        try:
            cycles = []
            t_robot, t_wall = robot.state().time, time.perf_counter()
            for k in range(len(y)):
                t0 = time.perf_counter()
                robot.command(Pose(y[k], o[k]))
                cycles.append(time.perf_counter() - t0)
            robot_s = robot.state().time - t_robot
            wall_s = time.perf_counter() - t_wall
            streamed_holds = robot.holds
            latencies = []
            for sign in (1.0, -1.0) * 5:
                robot.hold(0.3)  # settle
                here = robot.state()
                target = here.tcp.position + sign * np.array([0.0, 0.0, 0.005])
                t0 = here.time
                while True:
                    robot.command(Pose(target, here.tcp.orientation))
                    now = robot.state()
                    moved = sign * (now.tcp.position[2] - here.tcp.position[2])
                    if moved >= 0.0005 or now.time - t0 > 1.0:
                        latencies.append(now.time - t0)
                        break
            speed = np.linalg.norm(np.diff(y, axis=0), axis=1) / dt
            fastest = int(np.argmax(speed)) + 1
            watched = robot.fcfg
            ran = {}  # hold_after -> (largest distance from the last target, at the end), m
            for hold_after in (1.0, watched.hold_after):  # without the watchdog, then with it
                robot.fcfg = dataclasses.replace(watched, hold_after=hold_after)
                robot.reset(start)
                for k in range(fastest + 1):
                    robot.command(Pose(y[k], o[k]))
                seen, end = [], time.perf_counter() + 0.5
                while time.perf_counter() < end:  # the pause: no command
                    seen.append(robot.state().position_error)  # from the target sent
                    time.sleep(0.002)
                ran[hold_after] = (max(seen), seen[-1])
            robot.fcfg = watched
        finally:
            robot.close()
        paused = {}  # hold_after -> [(largest distance m, fastest joint share, s at rest, fault)]
        working = {}  # lead -> [holds]
        stopping = {}  # played as made -> [(m on after the hand came, m/s before, holds)]
        restarts = {}  # speed_up_time -> [(m from the target, fastest joint share, holds, fault)]
        eased = cfg.supervisor.speed_up_time
        for _ in range(PAUSED_RUNS):
            for hold_after in (1.0, watched.hold_after):
                run = _paused_supervisor(sim.host, cfg, start, hold_after)
                paused.setdefault(hold_after, []).append(run)
            for lead in (0.0, watched.lead):
                working.setdefault(lead, []).append(_working_supervisor(sim.host, cfg, start, lead))
            for played_as_made in (False, True):
                stopping.setdefault(played_as_made, []).append(
                    stopping_travel(sim.host, cfg, start, played_as_made)[:3]
                )
            for up in (0.0, eased):  # k_tau back at once (the paper's), then eased in
                up_cfg = dataclasses.replace(
                    cfg, supervisor=dataclasses.replace(cfg.supervisor, speed_up_time=up)
                )
                restarts.setdefault(up, []).append(restart_after_stop(sim.host, up_cfg, start)[:4])
    off, on = ran[1.0], ran[watched.hold_after]
    p_off, p_on = (np.array(paused[h]) for h in (1.0, watched.hold_after))
    sup_after = "through the supervisor, after a 0.1 s pause at over 0.45 m/s"
    w_off, w_on = working[0.0], working[watched.lead]
    after = f"after a 0.5 s pause at {speed.max():.2f} m/s"
    with_it = f"with the watchdog (hold_after {watched.hold_after * 1e3:g} ms)"
    s_now, s_made = (np.array(stopping[b]) for b in (False, True))
    r_on, r_off = (np.array(restarts[u], float) for u in (eased, 0.0))
    restart = "after a hand within d_u for 1 s leaves at once (at over 0.45 m/s before)"
    easing = f"k_tau rising over speed_up_time {eased:g} s (baseline: at once)"
    return [
        Row(
            "franky command cycle (IK, queue, and the wait for the robot's clock), median",
            statistics.median(cycles) * 1e3,
            "ms",
        ),
        Row("franky achieved command rate, robot time", len(y) / robot_s, "Hz", "1000 Hz"),
        Row(
            "franky achieved command rate, wall time (franky-sim runs slower than real time)",
            len(y) / wall_s,
            "Hz",
        ),
        Row(
            "franky command-to-state latency (5 mm step to 10 % moved), median",
            statistics.median(latencies) * 1e3,
            "ms",
        ),
        Row(
            f"franky run-on past the last target {after}, without the watchdog (its end)",
            off[1] * 1e3,
            "mm",
        ),
        Row(
            f"franky run-on {after}, largest, {with_it}",
            on[0] * 1e3,
            "mm",
            baseline=off[0] * 1e3,
            ratio=off[0] / on[0],
        ),
        Row(
            f"franky distance from the last target at the pause's end, {with_it}", on[1] * 1e3, "mm"
        ),
        Row(
            f"franky run-on, largest, as time at the target's speed, {with_it}",
            on[0] / speed.max() * 1e3,
            "ms",
            baseline=off[0] / speed.max() * 1e3,
        ),
        Row(
            f"franky watchdog holds while streaming the taught motion ({len(y)} commands)",
            streamed_holds,
            "holds",
            "0",
        ),
        Row(
            f"franky supervisor with {WORK * 1e3:g} ms of work after each sample, 1 s on its way "
            f"to a slot: watchdog holds, largest of {PAUSED_RUNS} runs, targets queued "
            f"{watched.lead * 1e3:g} ms ahead (baseline: sent by the loop, lead 0)",
            max(w_on),
            "holds",
            "0",
            baseline=max(w_off),
        ),
        *_following_rows(
            f"{sup_after}: largest distance from the target",
            f"{with_it}, easing back in",
            p_on,
            p_off,
        ),
        Row(
            f"franky {sup_after}: k_tau held at 0 for the arm to rest, median of {PAUSED_RUNS} runs",
            statistics.median(p_on[:, 2]) * 1e3,
            "ms",
        ),
        Row(
            f"franky {sup_after}: runs the arm had not come to rest 1.5 s after the pause "
            f"(no command since), of {PAUSED_RUNS}",
            int(np.isinf(p_on[:, 2]).sum()),
            "runs",
            "0",
        ),
        Row(
            f"franky {sup_after}: runs stopped on a fault (a joint too fast), of {PAUSED_RUNS}, "
            f"{with_it}",
            int(p_on[:, 3].sum()),
            "runs",
            "0",
            baseline=int(p_off[:, 3].sum()),
        ),
        Row(
            f"franky a hand within d_u at {s_now[:, 1].min():.2f}-{s_now[:, 1].max():.2f} m/s: "
            f"how far the measured TCP went on, largest of {PAUSED_RUNS} runs, the queue played "
            "at k_tau now (baseline: at the pace it was made at)",
            s_now[:, 0].max() * 1e3,
            "mm",
            baseline=s_made[:, 0].max() * 1e3,
            ratio=s_made[:, 0].max() / s_now[:, 0].max(),
        ),
        Row(
            f"franky a hand within d_u: runs with a watchdog hold, of {PAUSED_RUNS} (each way)",
            int((s_now[:, 2] > 0).sum()),
            "runs",
            "0",
            baseline=int((s_made[:, 2] > 0).sum()),
        ),
        *_following_rows(
            f"{restart}: largest distance of the measured TCP from the target in the second after",
            easing,
            r_on,
            r_off,
        ),
        Row(
            f"franky {restart}: runs with a watchdog hold or a fault, of {PAUSED_RUNS}, {easing}",
            int(((r_on[:, 2] > 0) | (r_on[:, 3] > 0)).sum()),
            "runs",
            "0",
            baseline=int(((r_off[:, 2] > 0) | (r_off[:, 3] > 0)).sum()),
        ),
    ]


def _following_rows(what: str, how: str, on: np.ndarray, off: np.ndarray) -> list[Row]:
    """How the arm followed its targets in runs (rows: largest distance m, fastest joint's share
    of its limit) done ``how`` against the baseline's: the largest of each, two rows."""
    distance, fastest = what, what.split(":")[0] + ": fastest joint, share of its speed limit"
    return [
        Row(
            f"franky {distance}, largest of {PAUSED_RUNS} runs, {how}",
            np.nanmax(on[:, 0]) * 1e3,
            "mm",
            baseline=np.nanmax(off[:, 0]) * 1e3,
            ratio=np.nanmax(off[:, 0]) / np.nanmax(on[:, 0]),
        ),
        Row(
            f"franky {fastest}, largest of {PAUSED_RUNS} runs, {how}",
            np.nanmax(on[:, 1]),
            "1",
            "< 1",
            baseline=np.nanmax(off[:, 1]),
        ),
    ]


def _following(robot) -> tuple[list[float], list[float]]:
    """From now on, at each of ``robot``'s commands: the measured TCP's distance (m) from the
    target sent and the fastest joint's share of its speed limit, in the two lists returned."""
    errors, shares, command = [], [], robot.command
    limits = robot.panda.velocity_limit

    def recorded(pose: Pose) -> None:
        command(pose)
        errors.append(robot.state().position_error)  # from the target sent
        shares.append(float(np.max(np.abs(np.array(robot._robot.state.dq)) / limits)))

    robot.command = recorded
    return errors, shares


def _to_full_speed(sup, start: Pose) -> tuple[float, np.ndarray]:
    """Ticks ``sup`` with the hand far above the cell (full speed) until it is on its way to a
    slot at over 0.45 m/s; returns the hand's sample period (s) and that hand's position."""
    from hrc_viz.supervisor.robot_cycle import RobotPhase

    period = 1.0 / sup.cfg.camera.rate_hz
    away = start.position + np.array([0.0, 0.0, 0.6])
    while not (sup.phase is RobotPhase.TO_SLOT and sup.cycle.tcp_speed(sup.k_tau) > 0.45):
        sup.tick(away, period)
    return period, away


def _paused_supervisor(host: str, cfg, start: Pose, hold_after: float) -> tuple:
    """One run of the paused supervisor (module docstring) on a new connection: the largest
    distance (m) from the targets after the pause, the fastest joint's share of its limit, the
    time (s) at k_tau 0 (inf: not at rest 1.5 s on), and whether the robot stopped on a fault."""
    from hrc_viz.robot.franky import FrankyRobot, RobotError
    from hrc_viz.supervisor import Supervisor
    from hrc_viz.supervisor.robot_cycle import RobotPhase

    fcfg = dataclasses.replace(cfg.robot.franky, hold_after=hold_after)
    robot = FrankyRobot(host, cfg, start, fcfg=fcfg)
    sup = Supervisor(cfg, robot=robot, motions=taught_motions(cfg))
    errors, shares, fault = [], [], None
    try:
        period, away = _to_full_speed(sup, start)
        errors, shares = _following(robot)
        pause = robot.state().time + robot.lead + 0.1  # the queued targets, then 0.1 s
        while robot.state().time < pause:  # the pause, on the robot's clock
            time.sleep(0.005)
        end = robot.state().time + 1.5
        while robot.state().time < end and sup.phase is RobotPhase.TO_SLOT:
            sup.tick(away, period)
    except RobotError as exc:
        fault = exc
        print(f"  franky: the paused supervisor's run stopped: {exc}", file=sys.stderr, flush=True)
    finally:
        robot.close()
    rested = [e.after for e in sup.events if e.kind == "robot_resumed"]
    at_rest = rested[0] if rested else (math.inf if robot.holds else 0.0)
    if not errors:
        return math.nan, math.nan, at_rest, fault is not None
    return max(errors), max(shares), at_rest, fault is not None


def stopping_travel(host: str, cfg, start: Pose, played_as_made: bool = False) -> tuple:
    """One run of the hand within d_u (module docstring; ``tests/test_franky.py`` runs it too) on
    a new connection: how far (m) the measured TCP went on from where it was when the supervisor
    gave the robot that sample's k_tau (not from the sample's start: the Python work of the tick
    before it, late on a busy machine, is the loop's, not the queue's), at most over the next
    1 s; its speed (m/s) just before; the watchdog's holds; and the supervisor's k_tau at the
    end.  ``played_as_made``: the queue played at the pace its targets were made at (the
    robot not given ``set_speed_scale``), the baseline."""
    from hrc_viz.robot.franky import FrankyRobot
    from hrc_viz.supervisor import Supervisor

    class PlayedAsMade(FrankyRobot):
        """The queue played at the pace its targets were made at, whatever the k_tau now."""

        def set_speed_scale(self, k_tau: float) -> None:
            pass

    robot = (PlayedAsMade if played_as_made else FrankyRobot)(host, cfg, start)
    sup = Supervisor(cfg, robot=robot, motions=taught_motions(cfg))
    try:
        period, away = _to_full_speed(sup, start)
        before = robot.state()
        sup.tick(away, period)
        after = robot.state()
        speed = float(np.linalg.norm(after.tcp.position - before.tcp.position))
        speed /= after.time - before.time
        given, set_speed = [], robot.set_speed_scale

        def recorded(k_tau: float) -> None:  # where the arm is when the stop reaches the robot
            if k_tau < 1e-6 and not given:
                given.append(robot.state())
            set_speed(k_tau)

        robot.set_speed_scale = recorded
        hand = sup.tcp + np.array([0.0, 0.0, 0.6 * cfg.safety.d_u])
        sup.tick(hand, period)
        at, travel = given[0], 0.0
        while robot.state().time < at.time + 1.0:
            sup.tick(hand, period)
            travel = max(
                travel, float(np.linalg.norm(robot.state().tcp.position - at.tcp.position))
            )
    finally:
        robot.close()
    return travel, speed, robot.holds, sup.k_tau


def restart_after_stop(host: str, cfg, start: Pose, stop: float = 1.0) -> tuple:
    """One run of the hand that leaves at once (module docstring; ``tests/test_franky.py`` runs
    it too) on a new connection: the supervisor on its way to a slot at over 0.45 m/s, the hand
    within d_u beside the TCP for ``stop`` s of robot time, then far away in one sample.  Over
    the next 1 s, at each command: the largest distance (m) of the measured TCP from the target
    sent and the fastest joint's share of its speed limit; then the watchdog's holds, whether
    the robot stopped on a fault, and the supervisor's k_tau at the end."""
    from hrc_viz.robot.franky import FrankyRobot, RobotError
    from hrc_viz.supervisor import Supervisor

    robot = FrankyRobot(host, cfg, start)
    sup = Supervisor(cfg, robot=robot, motions=taught_motions(cfg))
    errors, shares, fault, stage = [], [], None, "on its way to full speed"
    try:
        period, away = _to_full_speed(sup, start)
        hand = sup.tcp + np.array([0.0, 0.0, 0.6 * cfg.safety.d_u])
        end, stage = robot.state().time + stop, "with the hand within d_u"
        while robot.state().time < end:
            sup.tick(hand, period)
        errors, shares = _following(robot)
        end, stage = robot.state().time + 1.0, "after the hand left"
        while robot.state().time < end:
            sup.tick(away, period)
    except RobotError as exc:
        fault = exc
        print(f"  franky: the restart's run stopped {stage}: {exc}", file=sys.stderr, flush=True)
    finally:
        robot.close()
    if not errors:
        return math.nan, math.nan, robot.holds, fault is not None, sup.k_tau
    return max(errors), max(shares), robot.holds, fault is not None, sup.k_tau


def _working_supervisor(host: str, cfg, start: Pose, lead: float) -> int:
    """The watchdog's holds in 1 s of the supervisor's loop on its way to a slot with
    :data:`WORK` s of Python work after every hand sample (module docstring), targets queued
    ``lead`` s ahead, on a new connection."""
    from hrc_viz.robot.franky import FrankyRobot
    from hrc_viz.supervisor import Supervisor
    from hrc_viz.supervisor.robot_cycle import RobotPhase

    robot = FrankyRobot(host, cfg, start, fcfg=dataclasses.replace(cfg.robot.franky, lead=lead))
    sup = Supervisor(cfg, robot=robot, motions=taught_motions(cfg))
    period = 1.0 / cfg.camera.rate_hz
    away = start.position + np.array([0.0, 0.0, 0.6])  # far above the cell: full speed
    try:
        while sup.phase is not RobotPhase.TO_SLOT:
            sup.tick(away, period)
        end = robot.state().time + 1.0
        while robot.state().time < end and sup.phase is RobotPhase.TO_SLOT:
            sup.tick(away, period)
            busy = time.perf_counter() + WORK
            while time.perf_counter() < busy:  # Python work, holding the interpreter
                pass
    finally:
        robot.close()
    return robot.holds
