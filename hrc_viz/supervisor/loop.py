"""The supervisor's loop (the seed paper's Figure 2): hand -> onset -> intention -> policy -> switch -> k_tau -> robot.

:meth:`Supervisor.tick` takes one hand sample (or ``None``: not seen) and
then runs the robot's control for one sample period at ``control.rate_hz``
on a simulated clock; :func:`run` drives it from a
:class:`~hrc_viz.sources.HandSource`.  The app calls ``tick`` at the wall
clock's pace; tests and the benchmark as fast as they go.  Per hand sample,
in order (each step is one part of this package):

1. **Tracking** (:class:`~hrc_viz.supervisor.tracking.TrackingGuard`): the
   last seen hand, and the lost-tracking cap on k_tau.
2. **Onset / cessation** (``hrc_viz.onset``).  At onset the intention model
   is reset and catches up on the pre-onset samples: those since ``pre_samples``
   before the hand moved from where it last rested (``onset.rest_lookback``).
3. **Placing** (:class:`~hrc_viz.supervisor.placements.Placements`): when the
   hand leaves the casting model, the worker's part is in the slot nearest
   where it last was.
4. **Intention** (:class:`~hrc_viz.supervisor.intent.PredictionFilter`):
   while the hand moves, the model's p(slot), and the worker's slot the robot
   reacts to, with hysteresis.
5. **Policy** (:class:`~hrc_viz.supervisor.robot_cycle.RobotCycle`): the
   robot's goal re-chosen; a smooth switch (eqs. 10-12) or a retreat.
6. **Speed**: k_tau = min(safety factor from the hand-TCP distance
   (``hrc_viz.safety``), the tracking cap, the cap after a hold).  Once the
   robot held a late loop's target at rest on its own
   (``RobotInterface.holds``, franky's watchdog), the cap is 0 until the arm
   has come to rest at that target (within ``arrive_tolerance``, slower than
   ``arrive_speed``), then rises linearly to 1 over ``resume_after_hold``.
   Stopped from full speed, the arm swings about the target for a while;
   new targets at full speed into that swing, on franky-sim, threw it off
   its motion, faster than its joints may go (README, Driving a Franka).
   Whatever its cause, k_tau rises by at most ``period / speed_up_time`` a
   sample (from 0 to 1 over at least ``speed_up_time``; it falls at once):
   the DMP's velocity changes as fast as k_tau does, so a hand that leaves
   at once (a dragged one) would step the TCP from rest to full speed in one
   control step.
7. **Robot**: the DMP advanced at k_tau over the control steps of the
   sample; the cycle's next phase; the safety figures over every step.

Events (:mod:`~hrc_viz.supervisor.events`) are typed and written as JSON
lines by :func:`event_lines`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hrc_viz.config import Config, SafetyConfig
from hrc_viz.dmp import DMPState
from hrc_viz.onset import OnsetDetector, Phase
from hrc_viz.policy import Occupant, SlotOccupancy, SlotPolicy, make_policy
from hrc_viz.robot.interface import RobotInterface
from hrc_viz.robot.taught import TaughtMotions, taught_motions
from hrc_viz.safety import speed_factor
from hrc_viz.sources import HandSource
from hrc_viz.supervisor.events import Event, EventKind, EventLog
from hrc_viz.supervisor.intent import IntentModel, PredictionFilter
from hrc_viz.supervisor.metrics import Metrics
from hrc_viz.supervisor.placements import Placements
from hrc_viz.supervisor.robot_cycle import RobotCycle, RobotPhase
from hrc_viz.supervisor.tracking import FrameDrops, TrackingGuard
from hrc_viz.workcell import Workcell

NAN3 = np.full(3, np.nan)
# where a robot's cycle can stand still for good once the worker stops
RESTING = (RobotPhase.PICKING, RobotPhase.WAITING, RobotPhase.HOVERING)
STAND_STILL = 1e-3  # k_tau below this counts as stopped


@dataclass(frozen=True)
class SupervisorView:
    """A copy of what a UI shows: times s, positions m, ``p`` per slot, ``k_tau`` in [0, 1]."""

    t: float
    hand: np.ndarray | None
    tcp: np.ndarray
    tcp_orientation: np.ndarray
    joints: np.ndarray | None
    goal: int | None
    phase: RobotPhase
    occupancy: tuple[Occupant, ...]
    p: np.ndarray | None
    human_slot: int | None
    onset_phase: str
    motion_active: bool
    k_tau: float
    distance: float
    hand_missing_for: float  # s the hand has gone unseen at the last sample: 0 if it saw the hand
    dropped_share: float = 0.0  # share of a live camera's frames dropped in the last 2 s
    unmade_share: float = 0.0  # of the last 2 s, the share the camera did not make (below its rate)


class Supervisor:
    """The loop of Figure 2 for one workcell; not thread-safe (the UI goes through ``ui/``'s boundary)."""

    def __init__(
        self,
        cfg: Config,
        predictor: IntentModel | None = None,
        robot: RobotInterface | None = None,
        motions: TaughtMotions | None = None,
        on_event: Callable[[Event], None] | None = None,
        policy: SlotPolicy | None = None,
    ) -> None:
        self.cfg = cfg
        self.cell = Workcell.from_config(cfg.workcell)
        self.robot = robot
        self.safety: SafetyConfig = cfg.safety
        self.dt = 1.0 / cfg.control.rate_hz
        self.log = EventLog(on_event)
        self.metrics = Metrics()
        self.detector = OnsetDetector.from_config(self.cell, cfg.onset, cfg.camera.rate_hz)
        sup = cfg.supervisor
        self.tracking = TrackingGuard(sup.lost_tracking, self.log)
        self.drops = FrameDrops(self.log)
        self.intent = PredictionFilter(
            predictor, sup.prediction_confidence, sup.prediction_hold_samples, self.log
        )
        self.placements = Placements(self.cell, self.log, self.metrics)
        motions = motions or taught_motions(cfg, self.cell)
        policy = policy or make_policy(sup.policy, sup.slot_separation)
        self.cycle = RobotCycle(
            motions, sup, self.placements, self.log, self.metrics, robot, policy
        )
        self.t = 0.0
        self._sample_t = 0.0  # the last hand sample's time (t is then one period further)
        self.k_tau = 1.0
        self.held_cap = 1.0  # k_tau's cap after the robot held a late loop's target at rest
        self._settling: float | None = None  # s since a hold while the arm comes to rest
        self._tcp_before = self.cycle.tcp[0].copy()  # the TCP a sample ago, for its speed
        self.distance = math.inf
        self._slowed = False
        self.adapting = False
        self.set_adaptation(cfg.intent.adapt.enabled)

    # ------------------------------------------------------------------ the loop

    def tick(
        self, hand: np.ndarray | None, period: float, dropped: bool = False, unmade: bool = False
    ) -> None:
        """Process one hand sample (``None`` or NaN: not seen), then run the robot for ``period`` s.

        ``dropped``: the sample is a frame a live camera gave while the tracker was busy
        (``hand`` is then ``None``); it is a sample not seen, and counted (``drops``).  The
        clock, the lost-tracking fail-safe, onset and the model go on by it, but the robot
        does not run: it moves on the samples the loop got, as before, so a slow tracker
        slows it rather than making up the lost time at once (a Franka's commands are paced
        by its own clock, so running it here would make the loop fall further behind).
        ``unmade``: a dropped sample the camera itself did not make (it ran below its rate),
        counted apart so that the status can say whose the drops are.
        """
        if not period > 0.0:
            raise ValueError(f"period must be > 0 s, got {period}")
        if dropped and hand is not None:
            raise ValueError("a dropped frame has no hand: give None")
        self.drops.update(dropped, period, unmade)
        self.metrics.frames_dropped = self.drops.total
        self.metrics.frames_unmade = self.drops.unmade
        seen = hand is not None and bool(np.all(np.isfinite(hand)))
        c = np.asarray(hand, float) if seen else NAN3
        self.tracking.update(c if seen else None, self.t, period)
        self.detector.rate_hz = 1.0 / period  # a replay may come at its recordings' own rate
        self.intent.hand_hz = 1.0 / period  # a model of another rate is not used (PredictionFilter)
        self._sample_t = self.t
        self.metrics.tracking_stops = self.tracking.stops
        self._motion(c, seen)
        if dropped:
            self.t += period
            self.log.now = self.metrics.time = self.t
            return
        self.cycle.decide(self.intent.human_slot, self.intent.p)
        self._after_hold(period)
        self.k_tau = self._speed(period)
        if self.robot is not None:  # (its queued targets slow with it)
            self.robot.set_speed_scale(self.k_tau)
        self._run_robot(period)
        self.t += period
        self.log.now = self.metrics.time = self.t

    def tick_missed(self, period: float, missed: int, unmade: int = 0) -> None:
        """The ``missed`` samples a live camera did not give before its latest frame, ticked
        unseen (``dropped``); the first ``unmade`` of them the camera did not make."""
        for k in range(missed):
            self.tick(None, period, dropped=True, unmade=k < unmade)

    def _motion(self, c: np.ndarray, seen: bool) -> None:
        """Onset / cessation / abort, the worker's placing, and the intention while the hand moves."""
        for event in self.detector.update(c):
            if event.kind == "onset":
                self.log.add(EventKind.ONSET)
                self.intent.start_motion(event.positions[:-1])
            elif event.kind == "cessation":
                self.log.add(EventKind.CESSATION)
                self.placements.worker_arrived()
            elif event.kind == "abort":
                self.log.add(EventKind.ABORT)
                self.intent.clear()
        if seen and self.placements.follow_hand(c):
            if self.placements.last_reached is not None:  # a labelled reach of this worker
                self.intent.learn(self.placements.last_reached)
            self.intent.clear()
        if self.detector.phase is Phase.ACTIVE:
            self.intent.update(c)

    def _after_hold(self, period: float) -> None:
        """The cap after a hold: 0 from the sample after the robot held a late loop's target at
        rest until the arm rests there, then rising by ``period / resume_after_hold`` a sample."""
        tcp = self.cycle.tcp[0].copy()
        speed = float(np.linalg.norm(tcp - self._tcp_before)) / period
        self._tcp_before = tcp
        if self.cycle.robot_held():
            self.held_cap, self._settling = 0.0, 0.0
            self.log.add(EventKind.ROBOT_HELD, holds=self.robot.holds)
            return
        if self._settling is not None:
            sup = self.cfg.supervisor
            off = self.robot.state().position_error
            if off > sup.arrive_tolerance or speed > sup.arrive_speed:
                self._settling += period
                return
            self.log.add(EventKind.ROBOT_RESUMED, after=round(self._settling, 4))
            self._settling = None
        ramp = self.cfg.supervisor.resume_after_hold
        self.held_cap = min(1.0, self.held_cap + (period / ramp if ramp > 0 else math.inf))

    def _speed(self, period: float) -> float:
        """k_tau: the safety factor from the hand-TCP distance, capped by the tracking fail-safe
        and by the cap after a hold, rising by at most ``period / speed_up_time`` a sample."""
        hand = self.tracking.hand
        if hand is not None:
            self.distance = float(np.linalg.norm(hand - self.cycle.tcp[0]))
            if self.robot is not None and self.robot.lead > 0.0:  # the arm gets there still
                ahead = float(np.linalg.norm(hand - self.cycle.commanded))
                self.distance = min(self.distance, ahead)
        speed = self.cycle.tcp_speed(self.k_tau)
        k_safe = speed_factor(self.distance, speed, self.safety) if hand is not None else 1.0
        k = min(k_safe, self.tracking.cap, self.held_cap)
        up = self.cfg.supervisor.speed_up_time
        if up > 0.0:  # falls at once, rises no faster than this
            k = min(k, self.k_tau + period / up)
        if (k < 1.0) != self._slowed:
            self._slowed = k < 1.0
            kind = EventKind.SLOW_DOWN if self._slowed else EventKind.FULL_SPEED
            self.log.add(kind, k_tau=round(k, 6), distance=round(self.distance, 4))
        return k

    def _run_robot(self, period: float) -> None:
        m, k, cycle = self.metrics, self.k_tau, self.cycle
        if k < 1.0:
            m.slowed_time += period
        if k < STAND_STILL:
            m.stopped_time += period
        if cycle.phase in (RobotPhase.WAITING, RobotPhase.HOVERING):
            m.waiting_time += period
        path = cycle.advance(period, self.dt, k)
        if self.tracking.hand is not None:
            n_steps = max(1, int(round(period / self.dt)))
            m.measure_distance(
                self.tracking.hand, path, cycle.tcp[0], n_steps, self.dt, self.safety.d_u
            )
        cycle.progress(self.intent.human_slot, self.intent.p)

    # ------------------------------------------------------------------ what others read

    @property
    def waiting_after_hold(self) -> float | None:
        """Seconds the robot has stood since it held a late loop's target, while the arm comes
        to rest there (k_tau 0); ``None`` when it is not waiting."""
        return self._settling

    @property
    def events(self) -> list[Event]:
        return self.log.events

    @property
    def phase(self) -> RobotPhase:
        return self.cycle.phase

    @property
    def goal(self) -> int | None:
        return self.cycle.goal

    @property
    def occupancy(self) -> SlotOccupancy:
        return self.placements.occupancy

    @property
    def human_slot(self) -> int | None:
        """The worker's slot the robot reacts to (after hysteresis), or ``None``."""
        return self.intent.human_slot

    @property
    def p(self) -> np.ndarray | None:
        """The intention model's p(slot) at the last sample of the current motion, or ``None``."""
        return self.intent.p

    @property
    def tcp(self) -> np.ndarray:
        """The TCP position (3,) m: the DMP's (ideal tracking) or the robot's measured one."""
        return self.cycle.tcp[0]

    @property
    def dmp_state(self) -> DMPState | None:
        """The robot's DMP state, ``None`` before its first reach."""
        return self.cycle.state

    @property
    def plan_version(self) -> int:
        """A number that changes whenever the robot's planned motion does (a new DMP or phase)."""
        return self.cycle.plan_version

    def remaining_path(self, sample_dt: float = 0.01) -> np.ndarray | None:
        """The rest of the robot's current DMP (n, 3) m at full speed; ``None`` while it is not moving."""
        return self.cycle.remaining_path(sample_dt)

    def view(self) -> SupervisorView:
        joints = self.robot.state().q if self.robot is not None else None
        hand = self.tracking.hand
        tcp, tcp_orientation = self.cycle.tcp
        return SupervisorView(
            t=self.t,
            hand=None if hand is None else hand.copy(),
            tcp=tcp.copy(),
            tcp_orientation=tcp_orientation.copy(),
            joints=joints,
            goal=self.goal,
            phase=self.phase,
            occupancy=tuple(self.occupancy.slots),
            p=None if self.p is None else self.p.copy(),
            human_slot=self.human_slot,
            onset_phase=self.detector.phase.value,
            motion_active=self.detector.active,
            k_tau=self.k_tau,
            distance=self.distance,
            hand_missing_for=self.tracking.missing_for(self._sample_t),
            dropped_share=self.drops.share,
            unmade_share=self.drops.unmade_share,
        )

    # ------------------------------------------------------------------ what others change

    def set_motions(self, motions: TaughtMotions) -> None:
        """Use re-fitted taught motions (UI: alpha_x, K_p) from the robot's next reach on."""
        self.cycle.replace_motions(motions)

    def set_predictor(self, predictor: IntentModel | None) -> None:
        """Use another intention model (or ``None``) from the next motion onset on."""
        self.intent.replace_model(predictor)
        self.set_adaptation(self.adapting)

    def set_adaptation(self, on: bool) -> bool:
        """Adapt the intention model to this worker from each finished reach (``intent.adapt``), or stop
        and return to the trained model.  True if the model in use can adapt (a streaming LSTM or a
        fitted rule)."""
        self.adapting = bool(on)
        able = False
        for model in self.intent.models():
            if not hasattr(model, "enable_adaptation"):
                continue
            if self.adapting:
                able = model.enable_adaptation(self.cfg.intent.adapt) or able
            else:
                model.disable_adaptation()
        return able

    def set_prediction_confidence(self, confidence: float) -> None:
        """The p(slot) a new predicted slot needs (``supervisor.prediction_confidence``), from the next
        hand sample on (UI: Prediction threshold)."""
        if not 0.0 <= confidence <= 1.0:
            raise ValueError(f"a prediction threshold is a probability, 0 to 1; got {confidence}")
        self.intent.confidence = float(confidence)

    def set_policy(self, policy: SlotPolicy) -> None:
        """Decide the robot's slots by ``policy`` from the next hand sample on."""
        self.cycle.policy = policy

    @property
    def policy(self) -> SlotPolicy:
        return self.cycle.policy

    def set_safety(self, safety: SafetyConfig) -> None:
        """Replace the speed-scaling parameters (UI sliders); d_u < d_s is checked."""
        if not safety.d_u < safety.d_s:
            raise ValueError(f"d_u = {safety.d_u} m must be smaller than d_s = {safety.d_s} m")
        self.safety = safety

    def set_speed_up_time(self, seconds: float) -> None:
        """The least time k_tau takes to rise from 0 to 1 (``supervisor.speed_up_time``; 0: at
        once, the paper's), from the next hand sample on (UI: Speed-up time)."""
        if not 0.0 <= seconds <= 10.0:  # NaN too
            raise ValueError(f"a speed-up time is 0 to 10 s; got {seconds}")
        sup = dataclasses.replace(self.cfg.supervisor, speed_up_time=float(seconds))
        self.cfg = dataclasses.replace(self.cfg, supervisor=sup)


def run(supervisor: Supervisor, source: HandSource, duration: float) -> Supervisor:
    """Feed ``source`` to ``supervisor`` sample by sample for ``duration`` s (or until the source finishes).

    The frames a live camera dropped before a sample (``source.missed``) go first, as
    samples not seen, so that the supervisor's clock keeps the camera's (those it did not
    make, ``source.unmade``, counted as such).
    """
    period = 1.0 / source.rate_hz
    samples, i = int(round(duration * source.rate_hz)), 0
    while i < samples:
        t = i * period
        if source.finished(t):
            break
        hand = source.read(t)
        missed = getattr(source, "missed", 0)
        supervisor.tick_missed(period, missed, getattr(source, "unmade", 0))
        supervisor.tick(hand, period)
        i += 1 + missed
    return supervisor


def finish(
    supervisor: Supervisor, hand: np.ndarray, period: float, max_time: float = 20.0
) -> Supervisor:
    """After a source ends: the hand rests at ``hand`` until the robot has ended its cycle (or ``max_time``)."""
    for _ in range(int(round(max_time / period))):
        if supervisor.phase in RESTING:
            break
        supervisor.tick(hand, period)
    return supervisor


def _drops(m) -> str:
    """The summary's word on a live camera's missed samples ("" where none were)."""
    if not m.frames_dropped:
        return ""
    if not m.frames_unmade:
        return f"; {m.frames_dropped} camera frames dropped (samples not seen)"
    read = m.frames_dropped - m.frames_unmade
    return (
        f"; {m.frames_dropped} camera samples not seen ({read} dropped while the tracker was "
        f"busy, {m.frames_unmade} not made: the camera ran below its rate)"
    )


def summary(supervisor: Supervisor) -> str:
    m = supervisor.metrics
    return (
        f"{m.time:.1f} s: robot placed {m.robot_parts}, worker {m.human_parts}, "
        f"conflicts {m.conflicts}, casting models {m.casting_models}, switches {m.switches}; "
        f"minimum hand-TCP distance {m.min_distance:.3f} m, {m.time_below_d_u:.2f} s within d_u; "
        f"slowed {m.slowed_time:.1f} s, stopped {m.stopped_time:.1f} s, "
        f"waiting {m.waiting_time:.1f} s" + _drops(m)
    )
