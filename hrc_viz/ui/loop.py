"""The app's loop thread: the supervisor on the wall clock, fed by a virtual hand, replay or camera, steered by a queue.

GUI callbacks run in viser's thread pool; they never touch the supervisor.
They put commands on :attr:`AppLoop.commands` (a ``queue.Queue``, through
:meth:`AppLoop.send`), and the loop thread applies them between two hand
samples (:meth:`AppLoop.apply_commands`), so the loop never waits on
the UI and the supervisor is only ever used from one thread.  After each
sample the loop publishes a :class:`~hrc_viz.supervisor.SupervisorView` (under
a lock) and calls the ``on_tick`` observer (the scene update).

With a camera (``python app.py --camera camera.yaml``, a live RealSense, or
``--frames REC.npz``, an RGB-D recording) the loop has a third mode,
``camera``: the tracked fingertip is the hand.  A live camera's ``read``
waits for its next frame, so the loop runs at the camera's pace: it adds no
wait of its own, whatever the speed (a slower loop would fall behind the
camera, and the hand it shows would lag the worker's).  A frame
without a hand is a missing sample (the supervisor's lost-tracking stop); a
camera that fails stops the loop like any other error, the robot with it.
"""

from __future__ import annotations

import dataclasses
import queue
import sys
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hrc_viz.config import Config
from hrc_viz.data import Dataset, load
from hrc_viz.perception.hand import PerceptionError
from hrc_viz.policy import make_policy
from hrc_viz.robot import Pose, RobotInterface, SimulatedPanda, taught_motions
from hrc_viz.robot.franky import RobotError
from hrc_viz.sources import HandSource, VirtualHand, WorkerReplay
from hrc_viz.supervisor import IntentModel, OracleIntent, Supervisor, SupervisorView
from hrc_viz.supervisor.loop import RESTING
from hrc_viz.ui.decision import explain

MODES = ("virtual hand", "replay")
CAMERA = "camera"  # the third mode, where the app was given a camera


@dataclass
class LoopState:
    """What the loop thread publishes after each sample (read under ``AppLoop.lock``)."""

    view: SupervisorView | None = None
    mode: str = "replay"
    playing: bool = True
    speed: float = 1.0
    model: str = "lstm"
    policy: str = "paper"  # the robot's slot policy (hrc_viz.policy)
    adapt: bool = False  # online adaptation of the intention model to this worker
    rule_probabilities: bool = True  # a fitted rule streams its p (else always sure)
    replay_file: str = ""
    trajectory: int | None = None
    target: int | None = None  # the replayed reach's recorded slot, if any
    trail: list = field(
        default_factory=list
    )  # [(position or None, colour key)] of the current motion
    probabilities: list = field(default_factory=list)  # p rows of the current motion
    path: np.ndarray | None = None  # remaining DMP path of the robot
    message: str = ""
    decision: str = ""  # the robot's latest decision in words
    reach: tuple[int, int] | None = None  # replay: (trajectory, recorded slot) under way
    source_time: float = 0.0  # s into the replay


class AppLoop:
    """Runs the supervisor for the web app; ``start()`` spawns the thread, ``stop()`` ends it."""

    def __init__(
        self,
        cfg: Config,
        replay: Dataset,
        replay_file: str,
        predictors: dict[str, Callable[[], IntentModel] | None],
        model: str = "lstm",
        on_tick: Callable[[AppLoop], None] | None = None,
        with_robot: bool = True,
        robot: RobotInterface | None = None,
        camera: HandSource | None = None,
        camera_label: str = "",
    ) -> None:
        """``robot``: a robot of the caller's (a Franka) instead of a fresh simulated Panda per reset.

        ``camera``: a camera hand source (``camera_label`` names it, e.g. its
        file); the loop then starts in mode ``camera``.
        """
        self.cfg = cfg
        self.commands: queue.Queue = queue.Queue()
        self.lock = threading.Lock()
        self.camera, self.camera_label = camera, camera_label
        self.modes = MODES if camera is None else (*MODES, CAMERA)
        self.state = LoopState(
            mode="replay" if camera is None else CAMERA,
            model=model,
            replay_file=replay_file,
            policy=cfg.supervisor.policy,
            adapt=cfg.intent.adapt.enabled,
            rule_probabilities=cfg.intent.rule_probabilities,
        )
        self.predictors = predictors
        self.on_tick = on_tick
        self.with_robot = with_robot or robot is not None
        self.robot = robot  # an external robot: kept over resets, brought back to the pick pose
        self._display = None  # its display model, loaded once
        self._replay = replay
        self._replay_duration = 0.0
        self.motions = taught_motions(cfg)  # the taught DMPs the next supervisor starts with
        self.panda = getattr(
            robot, "panda", None
        )  # the Panda model, loaded once with the first robot
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.virtual_hand = VirtualHand(
            np.array(cfg.workcell.start_area.center), cfg.camera.rate_hz
        )
        self._reset()

    # ------------------------------------------------------------------ lifecycle

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="hrc_viz-loop", daemon=True)
        self._thread.start()

    @property
    def running(self) -> bool:
        """Whether the loop thread is alive."""
        return self._thread is not None and self._thread.is_alive()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)

    def send(self, command: str, *args) -> None:
        """Queue a command for the loop thread (safe from any thread)."""
        self.commands.put((command, args))

    # ------------------------------------------------------------------ loop thread

    def replay_finished(self) -> bool:
        """Whether the replayed worker has nothing more to give (a virtual hand never finishes)."""
        return self.source.finished(self.source_time)

    def _predictor(self, name: str, source: HandSource) -> IntentModel | None:
        if name == "oracle":
            return OracleIntent(source, len(self.cfg.workcell.slots))
        make = self.predictors.get(name)
        return make() if make is not None else None

    def _reset(self) -> None:
        """A fresh supervisor and source for the current mode (an empty casting model, the robot at pick)."""
        cfg, st = self.cfg, self.state
        if st.mode == "replay":
            indices = range(len(self._replay)) if st.trajectory is None else [st.trajectory]
            self.source: HandSource = WorkerReplay.from_order(self._replay, indices, cfg)
            self._replay_duration = self.source.duration()  # lays out the whole (finite) replay
        elif st.mode == CAMERA:
            self.source = self.camera  # a recording starts again from its first frame
        else:
            self.source = self.virtual_hand
        robot = None
        start = Pose(self.motions.pick_position, self.motions.pick_orientation)
        if self.robot is not None:
            robot = self.robot
            robot.reset(start)
        elif self.with_robot:
            from hrc_viz.robot import Panda

            self.panda = self.panda or Panda.from_config(cfg)
            robot = SimulatedPanda(cfg, start, panda=self.panda)
        self.supervisor = Supervisor(
            cfg,
            predictor=self._predictor(st.model, self.source),
            robot=robot,
            motions=self.motions,
            policy=make_policy(st.policy, cfg.supervisor.slot_separation),
        )
        self.supervisor.set_adaptation(st.adapt)
        self.source_time = 0.0
        self._reading = False  # whether the last tick read the source while playing
        self._plan_version: int | None = None
        self._was_active = False
        self._events_seen = 0
        with self.lock:
            st.trail, st.probabilities, st.path, st.target = [], [], None, None
            st.decision = ""
            st.view = self.supervisor.view()

    def _apply(self, command: str, args: tuple) -> None:
        st, sup = self.state, self.supervisor
        if command == "safety":
            d_s, d_u = args
            safety = dataclasses.replace(sup.safety, d_s=float(d_s), d_u=float(d_u))
            sup.set_safety(safety)
            self.cfg = dataclasses.replace(self.cfg, safety=safety)  # kept by a reset or seek
        elif command == "speed_up":
            up = float(args[0])
            sup.set_speed_up_time(up)
            sup_cfg = dataclasses.replace(self.cfg.supervisor, speed_up_time=up)
            self.cfg = dataclasses.replace(self.cfg, supervisor=sup_cfg)  # kept by a reset or seek
        elif command == "dmp":
            alpha_x, k_p = args
            dmp = dataclasses.replace(self.cfg.dmp, alpha_x=float(alpha_x), K_p=float(k_p))
            self.cfg = dataclasses.replace(self.cfg, dmp=dmp)
            self.motions = taught_motions(self.cfg)
            sup.set_motions(self.motions)
        elif command == "confidence":
            c = float(args[0])
            sup.set_prediction_confidence(c)
            sup_cfg = dataclasses.replace(self.cfg.supervisor, prediction_confidence=c)
            self.cfg = dataclasses.replace(self.cfg, supervisor=sup_cfg)  # kept by a reset or seek
        elif command == "policy":
            sup.set_policy(make_policy(args[0], self.cfg.supervisor.slot_separation))
            st.policy = args[0]
        elif command == "adapt":
            st.adapt = bool(args[0])
            if not sup.set_adaptation(st.adapt) and st.adapt and st.model not in ("none", "oracle"):
                raise ValueError(
                    f"the {st.model} model cannot adapt: only an LSTM or a fitted rule can"
                )
        elif command == "model":
            st.model = args[0]
            sup.set_predictor(self._predictor(st.model, self.source))
        elif command == "rule_probabilities":
            from hrc_viz.intent.streaming import BaselineStream

            on, before = bool(args[0]), self.cfg
            intent = dataclasses.replace(before.intent, rule_probabilities=on)
            self.cfg = dataclasses.replace(before, intent=intent)  # the factories read it
            coming = sup.intent.models()[-1:]  # queued for the next onset, else the one in use
            if coming and isinstance(coming[0], BaselineStream):
                try:  # a rule made anew (a file fit before the rules had p is refused)
                    remade = self._predictor(st.model, self.source)
                    remade.take_adaptation(coming[0])  # what it has learnt of this worker kept
                except Exception:
                    self.cfg = before  # nothing changed: the rule in use goes on as it was
                    raise
                sup.set_predictor(remade)
            st.rule_probabilities = on
        elif command == "mode":
            if args[0] not in self.modes:
                raise ValueError(
                    f"mode {args[0]!r}: one of {', '.join(self.modes)}"
                    + ("" if self.camera else " (camera: start the app with --camera or --frames)")
                )
            st.mode = args[0]
            self._reset()
        elif command == "replay_file":
            path = Path(args[0])
            self._replay = load(path)
            st.replay_file, st.trajectory = str(path), None
            self._reset()
        elif command == "trajectory":
            j = args[0]
            st.trajectory = None if j is None or j < 0 else int(j)
            self._reset()
        elif command == "play":
            st.playing = bool(args[0])
            self._reading = False  # the frames the camera gave while paused were not dropped
        elif command == "speed":
            st.speed = float(args[0])
        elif command == "step":
            self.tick()
        elif command == "reset":
            self._reset()
        elif command == "hand":
            self.virtual_hand.set(args[0])
            if st.mode == "virtual hand":
                self.source = self.virtual_hand  # a person's hand takes over from a scripted reach
        elif command == "seek":
            self.seek(float(args[0]))
        elif command == "reach":
            self._scripted_reaches(*args)
        else:
            raise ValueError(f"unknown command {command!r}")

    def _scripted_reaches(self, slots, subject: int = 0, speed: float = 1.0) -> None:
        """Virtual hand mode: the hand makes a synthetic subject's reaches to ``slots`` (0-based) in turn."""
        from hrc_viz.data.synthetic import scripted_reaches

        if self.state.mode != "virtual hand":
            raise ValueError("switch Mode to virtual hand to send the hand to a slot")
        cfg = self.cfg
        cell = self.supervisor.cell
        reaches = scripted_reaches(
            cell, cfg.synthetic, list(slots), cfg.camera.rate_hz, subject, speed
        )
        self._use_source(WorkerReplay.from_order(reaches, range(len(reaches)), cfg))

    def _use_source(self, source: HandSource) -> None:
        """Feed the running supervisor from ``source`` (the oracle, if chosen, then knows its targets)."""
        self.source, self.source_time = source, 0.0
        self._reading = False
        if self.state.model == "oracle":
            self.supervisor.set_predictor(self._predictor("oracle", source))

    def seek(self, t: float) -> None:
        """Replay mode: jump to replay time ``t`` s, the supervisor rebuilt by running it there from the start."""
        if self.state.mode != "replay":
            raise ValueError("seeking needs Mode replay")
        if self.robot is not None:
            raise ValueError("seeking would drive the robot through the replay: not with a Franka")
        self._reset()
        source, sup = self.source, self.supervisor
        period = 1.0 / source.rate_hz
        end = min(t, self.replay_duration)
        while self.source_time + period <= end + 1e-9 and not source.finished(self.source_time):
            sup.tick(source.read(self.source_time), period)
            self.source_time += period
        with self.lock:
            self.state.view = sup.view()
            self.state.path = sup.remaining_path()
            self.state.source_time, self.state.reach = self.source_time, source.current
            self._plan_version = sup.plan_version
            self._events_seen = len(sup.events)

    @property
    def replay_duration(self) -> float:
        """Length of the current replay in s (the file, or the one trajectory chosen)."""
        return self._replay_duration

    def apply_commands(self) -> None:
        """Apply every queued command (loop thread); a failing one is reported in ``state.message``.

        While paused, the page is redrawn after the commands, so that what they
        changed (a seek, a reset, a new replay) shows without a tick.
        """
        applied = False
        while True:
            try:
                command, args = self.commands.get_nowait()
            except queue.Empty:
                break
            applied = True
            try:
                self._apply(command, args)
                message = ""
            except (
                Exception
            ) as exc:  # a bad value from the UI is shown there, it never kills the loop
                message = f"{command}: {exc}"
            with self.lock:
                self.state.message = message
        if applied and not self.state.playing and self.on_tick is not None:
            self.on_tick(self)

    def tick(self, hand_override: np.ndarray | None = None) -> None:
        """One hand sample through the supervisor, then publish the view and call ``on_tick``.

        The sample comes from the current source (a finished replay starts
        again); ``hand_override`` (3,) m gives the hand instead, with the
        source left where it is (the exporter lets the robot end its cycle so).
        """
        source, sup, st = self.source, self.supervisor, self.state
        period = 1.0 / source.rate_hz
        if hand_override is not None:
            hand, target = np.asarray(hand_override, float), None
        else:
            if source.finished(self.source_time):
                if self.state.mode in ("replay", CAMERA):
                    self._reset()  # the replay (or the camera's recording) starts again
                else:  # scripted reaches are over: the virtual hand stays where they ended
                    hand = self.supervisor.view().hand
                    if hand is not None:
                        self.virtual_hand.set(hand)
                    self._use_source(self.virtual_hand)
                source, sup = self.source, self.supervisor
            resume = getattr(source, "resume", None)
            if not self._reading and resume is not None:  # after a pause, a step or another
                resume()  # source: the time in between is no frames dropped
            hand = source.read(self.source_time)
            target = source.target
            missed = getattr(source, "missed", 0)  # a live camera's frames dropped before it
            sup.tick_missed(period, missed, getattr(source, "unmade", 0))
            self.source_time += period * (1 + missed)
        sup.tick(hand, period)
        self._reading = self.state.playing and hand_override is None
        view = sup.view()
        with self.lock:
            if view.motion_active:
                if not self._was_active:  # a new motion: its trail and plot start afresh
                    st.trail, st.probabilities = [], []
                key = "unknown"
                if view.p is not None:
                    predicted = int(np.argmax(view.p))
                    if target is None:
                        key = ("slot", predicted)
                    else:
                        key = "right" if predicted == target else "wrong"
                    st.probabilities.append(view.p.copy())
                st.trail.append((None if hand is None else np.asarray(hand, float), key))
            self._was_active = view.motion_active
            if sup.plan_version != self._plan_version:
                self._plan_version = sup.plan_version
                st.path = sup.remaining_path()
            st.view, st.target = view, target
            st.reach, st.source_time = getattr(source, "current", None), self.source_time
            for event in sup.events[self._events_seen :]:
                text = explain(event, sup.human_slot, sup.p)
                if text is not None:
                    st.decision = text
            self._events_seen = len(sup.events)
        if self.on_tick is not None:
            self.on_tick(self)

    @property
    def display_model(self):
        """The arm model the browser draws: a Franka's own (the FR3), else the simulated Panda's."""
        if self.robot is not None and hasattr(self.robot, "display_model"):
            if self._display is None:
                self._display = self.robot.display_model()
            return self._display
        if self.panda is None:
            from hrc_viz.robot import Panda

            self.panda = Panda.from_config(self.cfg)
        return self.panda

    def adapted_reaches(self) -> int:
        """Reaches of this worker the intention model has adapted on (0 when not adapting)."""
        counts = [
            m.adapter.reaches
            for m in self.supervisor.intent.models()
            if getattr(m, "adapter", None)
        ]
        return max(counts, default=0)

    def robot_resting(self) -> bool:
        """Whether the robot has ended its cycle (picking or waiting at the loading area)."""
        return self.supervisor.phase in RESTING

    def _halt(self, exc: Exception) -> None:
        """Stop playing after an error in a tick and say why in ``state.message``.

        A :class:`RobotError` has already stopped the robot and names why.  Any
        other error (a bug, a model that fails) leaves the supervisor in an
        unknown state, so the loop fails towards stopping: a robot of the
        caller's (a Franka) is closed, its tracker stopped; the traceback goes
        to stderr, so that nothing is silently lost.  A camera that fails
        (:class:`PerceptionError`, which names why) stops the robot the same
        way, without the traceback.
        """
        message = str(exc)
        if not isinstance(exc, RobotError):
            if isinstance(exc, PerceptionError):
                message = f"the loop stopped: the camera failed: {exc}"
            else:
                traceback.print_exception(exc, file=sys.stderr)
                message = f"the loop stopped on an error: {type(exc).__name__}: {exc}"
            if self.robot is not None:
                try:
                    self.robot.close()
                    message += "; the robot is stopped"
                except Exception as closing:
                    message += (
                        f"; stopping the robot failed too: {type(closing).__name__}: {closing}"
                    )
        with self.lock:
            self.state.playing = False
            self.state.message = message
        if self.on_tick is not None:
            self.on_tick(self)

    def _run(self) -> None:
        next_time = time.perf_counter()
        while not self._stop.is_set():
            self.apply_commands()
            period = 1.0 / self.source.rate_hz
            if self.state.playing:
                try:
                    self.tick()
                except Exception as exc:  # a robot fault or any other error: the loop stops
                    self._halt(exc)
                if getattr(self.source, "live", False):  # the camera's next frame sets the pace
                    next_time = time.perf_counter()
                    continue
                next_time += period / max(self.state.speed, 1e-3)
            else:
                next_time = time.perf_counter() + period
            delay = next_time - time.perf_counter()
            if delay > 0:
                self._stop.wait(delay)
            else:
                next_time = time.perf_counter()  # fell behind: do not try to catch up in a burst
