"""A real (or simulated) Franka through franky-control: TCP targets streamed, the measured state read back.

``FrankyRobot`` is a :class:`~hrc_viz.robot.interface.RobotInterface`.  It
connects to the Franka Control Interface at a host (``franky://HOST`` on the
command line), moves the arm slowly to the supervisor's start pose and then
streams joint targets to franky's joint impedance tracker (libfranka's 1 kHz
torque loop runs in franky's own thread):

* **Targets.**  Each ``command(pose)`` (one per control period) turns the TCP
  pose into joints with the project's own IK (``hrc_viz.robot.ik``, warm
  started from the last target, its step at the DMP's pace: over
  ``k_tau * dt``) and sends joints plus their velocity.  The
  FR3's and the Panda's kinematics are the same to the flange, so the TCP
  and the workcell base placement stay the project's: no frame of franky's
  is involved.  A target the IK cannot reach within ``reach_tolerance`` is a
  :class:`RobotError` and a stop.
* **Targets are queued ``lead`` s ahead of the arm.**  Each target is due
  one control period after the one before; the watchdog's thread sends each
  at its time on the robot's clock.  ``command`` and ``hold`` return once the
  loop is no more than ``lead`` s of robot time ahead of the arm, so the
  supervisor runs at the robot's pace, not the wall clock's (franky-sim runs
  slower than real time on a small machine), and its work between two hand
  samples (the intention model, a camera's hand tracker, the page) runs
  while the arm moves on the queued targets.  Without the queue every
  sample's work was a pause in the 1 kHz stream: with the shipped LSTM the
  watchdog held the arm on every other sample while the worker reached
  (README).  The arm follows the supervisor ``lead`` s late; the supervisor
  reckons the hand's distance from the last target it queued as well as
  from the measured TCP.  The queue is played at the supervisor's k_tau now
  (``set_speed_scale``, :class:`~hrc_viz.robot.target_queue.TargetQueue`):
  a hand that comes near slows the arm on the targets already queued, in
  the sample it is seen in, not ``lead`` s later.  ``state().time`` is the
  robot's time since streaming began (the end of the move to the start),
  and ``state().position_error`` the distance to the target being sent now.
* **A late loop is held.**  The tracker keeps each target's joint velocity
  until the next target comes, so a loop whose queue runs dry lets the arm
  run on at that velocity.  The watchdog holds the last target at rest (its
  velocity set to zero) once ``hold_after`` s of robot time pass after it
  was due with no new one: the arm stops at the last target instead of
  ahead of it, and the next command goes on from there, queued ``lead``
  s ahead again.  ``holds`` counts how often it did;
  the supervisor, seeing it, waits for the arm to rest at the target before
  it eases the motion back in (new targets at full speed into the swing of
  the stop threw the arm off its motion on franky-sim: README).
  It is a Python thread of the supervisor's process: it does not help where
  that whole process stalls (every thread of it late on a busy machine).
* **A joint faster than its limit stops the robot.**  The watchdog, reading
  the state every :data:`WATCH_POLL` while streaming, stops it once a joint
  moves faster than ``speed_stop`` times its speed limit (the FR3's:
  2.62 rad/s for joints 1-4); the loop's next call raises the fault.  A real
  FR3's own reflex does so at its limits; franky-sim has none, and after a
  hold it threw the arm about at over 20 rad/s without a word (README).
* **Measured state.**  ``state()`` gives the measured joints, the TCP from
  them (forward kinematics of the project's model) and the distance to the
  last target: the supervisor's speed scaling and the web app's arm use what
  the robot reports, not what was commanded.
* **Failures stop the robot.**  A refused connection, a version mismatch,
  a robot that starts with errors, a reflex or control error during the
  motion, no new state for ``state_timeout`` s (connection lost), a state
  franky cannot read (its own network error once the robot is gone) and a
  target out of reach each raise :class:`RobotError` with the host and what
  happened; the tracker is stopped (the arm brakes to rest under damping),
  and every later call raises the same error: nothing moves again until a
  person starts it again.
* **Real-time priority stays with libfranka's loop.**  libfranka raises the
  thread that runs a control loop to ``SCHED_FIFO`` 99 wherever it may (as
  root, or with an rtprio limit; ``RealtimeConfig.Ignore`` only keeps it
  from failing where it may not) and never lowers it again; every thread and
  process that thread starts later inherits it.  Each call into franky
  therefore gives the calling thread back its own scheduling afterwards
  (:func:`keeps_scheduling`): the app's loop, its web server, its model and
  a browser started from it stay ordinary threads, which a busy real-time
  thread would otherwise starve on every core it runs on.

franky is an extra: ``pip install -e '.[franky]'`` (``make test`` installs
it).  franky-sim (``make sim``) speaks the same network protocol on loopback.
"""

from __future__ import annotations

import functools
import os
import socket
import threading
import time
from pathlib import Path

import numpy as np

from hrc_viz.config import FrankyConfig
from hrc_viz.robot.ik import IKSolver
from hrc_viz.robot.interface import Pose, RobotInterface, RobotState
from hrc_viz.robot.panda import Panda
from hrc_viz.robot.target_queue import CLOCK_TICK, TargetQueue

SCHEME = "franky://"
FCI_PORT = 1337  # libfranka's command port on the robot
WATCH_POLL = 5e-4  # s (wall): how often the watchdog sends the targets due, looks for a late loop


class RobotError(RuntimeError):
    """The robot cannot be used (or no longer): the message names the host and what happened."""


def thread_scheduling() -> tuple[int, int]:
    """The calling thread's scheduling policy and priority (Linux: pid 0 is the calling thread)."""
    return os.sched_getscheduler(0), os.sched_getparam(0).sched_priority


def keeps_scheduling(method):
    """``method`` leaves its calling thread with the scheduling policy and priority it came with.

    Lowering them again is always allowed; where the platform has no
    scheduling calls there is nothing to keep.
    """
    if not hasattr(os, "sched_getscheduler"):
        return method

    @functools.wraps(method)
    def kept(*args, **kwargs):
        before = thread_scheduling()
        try:
            return method(*args, **kwargs)
        finally:
            if thread_scheduling() != before:
                os.sched_setscheduler(0, before[0], os.sched_param(before[1]))

    return kept


def parse_robot_url(url: str) -> str:
    """The host of ``franky://HOST`` (an IP address or name); anything else is refused."""
    if not url.startswith(SCHEME) or not url[len(SCHEME) :].strip("/"):
        raise ValueError(f"--robot {url!r}: expected franky://HOST, e.g. franky://172.16.0.2")
    return url[len(SCHEME) :].strip("/")


def _import_franky():
    try:
        import franky
    except ImportError:
        raise RobotError(
            "driving a Franka needs the franky extra: pip install -e '.[franky]' "
            "(README: Driving a Franka)"
        ) from None
    return franky


def fr3_model(cfg) -> Panda:
    """The FR3 (franky-control 2.0 speaks only to one) from franky-sim's URDF and meshes, else the Panda.

    Its kinematics equal the Panda model's (tested to 1e-9 m at the TCP); its
    joint limits are the FR3's (joint 6, for one, stops at 0.44 rad, not -0.02),
    so the IK keeps the real arm's targets inside them.
    """
    try:
        import franky_sim
    except ImportError:
        return Panda.from_config(cfg)
    assets = Path(franky_sim.__file__).parent / "assets"
    return Panda.from_urdf(cfg, assets / "fr3.urdf", assets, "fr3")


class FrankyRobot(RobotInterface):
    """A Franka at ``host`` through franky; see the module docstring for the contract."""

    @keeps_scheduling
    def __init__(
        self,
        host: str,
        cfg,
        start: Pose,
        panda: Panda | None = None,
        fcfg: FrankyConfig | None = None,
    ) -> None:
        self.host = host
        self._cfg = cfg
        self.fcfg = fcfg or cfg.robot.franky
        self.rate_hz = cfg.control.rate_hz
        self.panda = panda or fr3_model(cfg)
        self.ik = IKSolver(self.panda, cfg.robot)
        self._too_fast = self.panda.velocity_limit * self.fcfg.speed_stop  # rad/s: a stop
        self.fault: RobotError | None = None
        self.commands = 0
        self.holds = 0  # targets the watchdog held at rest, the loop coming late
        self.lead = self.fcfg.lead
        self._scheduling = thread_scheduling() if hasattr(os, "sched_getscheduler") else None
        self._lock = threading.RLock()  # the queue, and one thread at a time sends a target
        self._targets: TargetQueue | None = None  # those sent ahead of the arm (reset)
        self._watch_stop: threading.Event | None = None
        self._franky = _import_franky()
        self._robot = None
        self._tracker = None
        self._check_reachable()
        try:
            self._robot = self._franky.Robot(
                host, realtime_config=self._franky.RealtimeConfig.Ignore
            )
        except Exception as exc:  # franky raises its own NetworkException, IncompatibleVersion...
            raise RobotError(
                f"cannot connect to the Franka at {host}: {type(exc).__name__}: {exc}"
            ) from None
        if self._robot.has_errors:
            errors = self._robot.state.current_errors
            raise RobotError(
                f"the Franka at {host} reports errors ({errors}); check the cell, clear them "
                "(Desk, or franky's robot.recover_from_errors()) and start again"
            )
        self.reset(start)

    # ------------------------------------------------------------------ RobotInterface

    @keeps_scheduling
    def command(self, pose: Pose) -> None:
        self._alive()
        dt = 1.0 / self.rate_hz
        # The IK's step at the DMP's pace: its velocity limit and its pull towards the rest pose
        # over k_tau * dt, so that all of a target's joint motion is made at k_tau, and the
        # queue plays it at the k_tau now as a whole (TargetQueue; the pull alone, at full
        # pace while the DMP stood at epsilon, would be played up to 1000 times too fast after
        # a stop: tests/test_target_queue.py).
        k_tau = self._targets.k if self._targets is not None else 1.0
        pace = dt * k_tau if k_tau > 0.0 else dt
        result = self.ik.step(self._q_cmd, pose.position, pose.orientation, pace)
        if result.position_error > self.fcfg.reach_tolerance:
            self._fail(
                f"target {np.round(pose.position, 3).tolist()} m is out of reach: the IK ends "
                f"{result.position_error * 1e3:.1f} mm away"
            )
        dq = (result.q - self._q_cmd) / dt
        self._q_cmd = result.q
        self._cmd_position = np.asarray(pose.position, float)
        self._enqueue(result.q, dq, self._cmd_position, dt)
        self.commands += 1
        self._wait_until(self._targets.due - self.fcfg.lead)

    @keeps_scheduling
    def hold(self, period: float) -> None:
        """Keep the last target for ``period`` s of robot time (queued as a target at rest)."""
        self._alive()
        self._enqueue(self._q_cmd, np.zeros(7), self._cmd_position, period)
        self._wait_until(self._targets.due - self.fcfg.lead)

    @keeps_scheduling
    def set_speed_scale(self, k_tau: float) -> None:
        """The supervisor's k_tau from now on: the targets already queued are played at it too.

        A target made at ``k`` and played at ``k_tau`` lasts ``k / k_tau`` times its length, at
        ``k_tau / k`` times its joint velocity (the DMP's path at ``k_tau``), from the next poll
        of the watchdog on (at once for the target at the tracker): a hand that comes near
        slows the arm on the targets queued ``lead`` s ahead, not ``lead`` s later.  At 0 the
        arm stands on the target it is at.  The loop keeps to the robot's clock, so while the
        queue is played slower it grows, and once faster, its targets made at a lower k_tau
        pass quicker until it is ``lead`` s long again."""
        self._alive()
        k_tau = float(k_tau)
        if not 0.0 <= k_tau <= 1.0:  # (NaN too) a speed the supervisor cannot mean: stop
            self._fail(f"k_tau {k_tau!r} is outside 0..1")
        now = self._robot_time()
        with self._lock:
            self._alive()
            try:
                self._targets.set_speed(now, k_tau)
            except Exception as exc:
                self._fail(f"sending a target failed: {type(exc).__name__}: {exc}")

    @keeps_scheduling
    def state(self) -> RobotState:
        self._alive()
        st = self._read_state()
        q = np.array(st.q, dtype=float)
        position, orientation = self.panda.tcp_pose(q)
        sent = self._targets.sent_position  # (the target at the tracker, read once)
        error = float(np.linalg.norm(position - sent))
        return RobotState(self._robot_time() - self._t0, q, Pose(position, orientation), error, 0.0)

    @keeps_scheduling
    def reset(self, start: Pose) -> None:
        """Bring the arm to ``start`` (slowly, with a planned joint motion), then stream targets from there."""
        self._stop_tracker()
        self._alive()
        q_now = np.array(self._read_state().q, dtype=float)
        solved = self.ik.solve(q_now, start.position, start.orientation)
        if solved.position_error > self.fcfg.reach_tolerance:
            self._fail(
                f"start pose {np.round(start.position, 3).tolist()} m is out of reach "
                f"({solved.position_error * 1e3:.1f} mm)"
            )
        f = self._franky
        try:
            self._robot.move(
                f.JointMotion(
                    f.JointState(solved.q.tolist()), relative_dynamics_factor=self.fcfg.start_speed
                )
            )
        except Exception as exc:
            self._fail(f"moving to the start pose failed: {type(exc).__name__}: {exc}")
        self._q_cmd = solved.q
        self._cmd_position = np.asarray(start.position, float)
        settle = time.perf_counter() + 2.0  # the arm comes to rest before streaming starts
        while time.perf_counter() < settle and np.abs(self._read_state().dq).max() > 0.005:
            time.sleep(0.01)
        try:
            self._tracker = f.JointImpedanceTracker(
                self._robot, stiffness=np.array(self.fcfg.joint_stiffness)
            )
        except Exception as exc:
            self._fail(f"starting the joint impedance tracker failed: {type(exc).__name__}: {exc}")
        self._t0 = self._robot_time()
        self._targets = TargetQueue(
            self._send,
            solved.q,
            self._cmd_position,
            self._t0,
            self.fcfg.lead,
            self.fcfg.hold_after,
            self.panda.velocity_limit,
        )
        self._watch_stop = threading.Event()
        threading.Thread(
            target=self._watch, args=(self._watch_stop,), name="franky watchdog", daemon=True
        ).start()

    @keeps_scheduling
    def close(self) -> None:
        """Stop streaming (the arm comes to rest) and let the connection go."""
        self._stop_tracker()
        self._robot = None

    def display_model(self) -> Panda:
        """The arm model the browser draws: the Panda's light meshes (the FR3's, several MB each,
        kept a software-rendered browser busy for minutes); the same kinematics as the FR3's."""
        return Panda.from_config(self._cfg)

    @property
    def label(self) -> str:
        return f"{SCHEME}{self.host}"

    # ------------------------------------------------------------------ inside

    def _check_reachable(self) -> None:
        try:
            socket.create_connection(
                (self.host, FCI_PORT), timeout=self.fcfg.connect_timeout
            ).close()
        except OSError as exc:
            raise RobotError(
                f"cannot connect to the Franka at {self.host}:{FCI_PORT} ({exc.strerror or exc}): "
                "is the robot on and FCI enabled in Desk, or franky-sim running (make sim)?"
            ) from None

    def _read_state(self):
        """franky's latest robot state; a failed read (franky raises its own network errors
        once the robot is gone, e.g. ``RuntimeError: Net Exception``) is a fault that stops the robot."""
        try:
            return self._robot.state
        except Exception as exc:
            self._fail(f"reading the robot's state failed: {type(exc).__name__}: {exc}")

    def _in_control(self) -> bool:
        try:
            return bool(self._robot.is_in_control)
        except Exception as exc:
            self._fail(
                f"asking whether the robot is in control failed: {type(exc).__name__}: {exc}"
            )

    def _robot_time(self) -> float:
        return float(self._read_state().time.to_sec())

    def _check_speed(self, st, fail) -> None:
        """``fail(what)`` where a joint of the state ``st`` moves faster than ``speed_stop``
        times its limit (the watchdog's check, on every poll)."""
        dq = np.abs(np.asarray(st.dq, dtype=float))
        over = np.flatnonzero(dq > self._too_fast)
        if over.size:
            j = int(over[np.argmax(dq[over] / self._too_fast[over])])
            fail(
                f"joint {j + 1} moved at {dq[j]:.2f} rad/s, faster than "
                f"{self._too_fast[j]:.2f} rad/s ({self.fcfg.speed_stop:g} x its speed limit)"
            )

    def _enqueue(self, q: np.ndarray, dq: np.ndarray, position: np.ndarray, length: float) -> None:
        """Queue a target for ``length`` s of robot time (:class:`TargetQueue`): a target due
        now goes out from this thread at once (all of them at ``lead`` 0)."""
        now = self._robot_time()
        with self._lock:
            self._alive()  # (the watchdog may have stopped the robot since the last check)
            try:
                self._targets.play(now)  # (where the watchdog was kept from it)
                if self._targets.late(now):
                    # the watchdog was kept from holding: hold here, and drop the target (it
                    # would restart the arm from rest)
                    self._hold_now(now)
                    if np.any(dq):
                        return
                self._targets.enqueue(now, q, dq, position, length)
            except RobotError:
                raise
            except Exception as exc:
                self._fail(f"sending a target failed: {type(exc).__name__}: {exc}")

    def _send(self, q: np.ndarray, dq: np.ndarray) -> None:
        """Give the tracker a target (the queue's, holding the lock); franky's errors are the caller's."""
        self._tracker.set_target(q, dq)

    def _hold_now(self, now: float) -> None:
        """Hold the target at the tracker at rest (holding the lock): the targets still queued
        are dropped, and the next commands go on from the held target."""
        self._targets.hold(now)
        self._q_cmd, self._cmd_position = self._targets.sent_q, self._targets.sent_position
        self.holds += 1

    def _watch(self, stop: threading.Event) -> None:
        """The watchdog's thread: send each queued target at its time, and hold the last one
        at rest once nothing has come due for ``hold_after`` s of robot time (the tracker
        would go on at its velocity); a state it cannot read, a joint too fast or a target it
        cannot send stops the robot, as the loop's own would."""
        if self._scheduling is not None and thread_scheduling() != self._scheduling:
            # started from a call into franky, which may run with libfranka's priority
            os.sched_setscheduler(0, self._scheduling[0], os.sched_param(self._scheduling[1]))
        while not stop.wait(WATCH_POLL):
            try:
                st = self._robot.state
                now = st.time.to_sec()
            except Exception as exc:
                with self._lock:
                    self._watch_failed(
                        stop, f"reading the robot's state failed: {type(exc).__name__}: {exc}"
                    )
                return
            faults: list[str] = []
            self._check_speed(st, faults.append)
            if faults:
                with self._lock:
                    self._watch_failed(stop, faults[0])
                return
            with self._lock:
                if stop.is_set() or self._tracker is None:
                    return
                try:
                    self._targets.play(now)
                    if self._targets.late(now):
                        self._hold_now(now)
                except Exception as exc:
                    self._watch_failed(
                        stop, f"sending a target failed: {type(exc).__name__}: {exc}"
                    )
                    return

    def _watch_failed(self, stop: threading.Event, what: str) -> None:
        """Stop the robot from the watchdog's thread (holding the lock); the loop's next call
        raises the fault, in the words the loop's own check would have used."""
        if stop.is_set() or self.fault is not None:
            return
        self.fault = RobotError(f"Franka at {self.host}: {what}; the robot is stopped")
        self._stop_tracker()

    def _wait_until(self, when: float) -> None:
        """Return once the robot's clock has reached ``when`` (at once where it has)."""
        target = when - CLOCK_TICK / 2
        deadline = time.perf_counter() + self.fcfg.state_timeout
        last_seen = None
        while True:
            self._alive()  # (the watchdog may have stopped the robot: its fault, in its words)
            if not self._in_control():
                self._fail(self._why_stopped())
            now = self._robot_time()
            if now >= target:
                return
            if now != last_seen:
                last_seen = now
                deadline = time.perf_counter() + self.fcfg.state_timeout
            elif time.perf_counter() > deadline:
                self._fail(
                    f"no new state for {self.fcfg.state_timeout:.1f} s: the connection is lost"
                )
            time.sleep(1e-4)

    def _why_stopped(self) -> str:
        """What ended the tracker's motion: franky's stored exception, or the robot's errors."""
        try:
            self._robot.join_motion(timeout=0.5)
        except Exception as exc:
            return f"the robot stopped the motion: {type(exc).__name__}: {exc}"
        try:
            errors = self._robot.state.last_motion_errors
        except Exception:
            errors = "unknown"
        return f"the robot stopped the motion (errors: {errors})"

    def _alive(self) -> None:
        if self.fault is not None:
            raise self.fault
        if self._robot is None:
            raise RobotError(f"the Franka at {self.host} is closed")

    def _fail(self, what: str):
        """Record the fault, stop the robot, raise: every later call raises the same."""
        self.fault = RobotError(f"Franka at {self.host}: {what}; the robot is stopped")
        self._stop_tracker()
        raise self.fault

    def _stop_tracker(self) -> None:
        if self._watch_stop is not None:
            self._watch_stop.set()
        with self._lock:
            tracker, self._tracker = self._tracker, None
            if self._targets is not None:
                self._targets.clear()
        if tracker is None or self._robot is None:
            return
        try:
            tracker.stop()
        except Exception:  # already faulted or disconnected: nothing more to stop here
            try:
                self._robot.stop()
            except Exception:
                pass
