"""The headless supervisor: hand sample -> onset -> intention -> slot policy -> DMP switch -> k_tau -> robot at 1 kHz.

The loop of the seed paper's Figure 2, with no UI.  :meth:`Supervisor.tick`
takes one hand sample (or ``None``: not seen) and then runs the robot's
control for one sample period at ``control.rate_hz`` on a simulated clock;
:func:`run` drives it from a :class:`~hrc_viz.sources.HandSource`.  The app
calls ``tick`` at the wall clock's pace; tests and the benchmark as fast as
they go.

Per hand sample, in order:

1. **Tracking.**  A missing sample keeps the last seen position for the
   distance; after ``lost_tracking.slow_after`` s without the hand, k_tau is
   capped at ``safe_speed``; after ``stop_after`` s the robot stops (k_tau = 0:
   the DMP is not advanced).  When the hand is back, the cap rises linearly
   to 1 over ``resume_time``, so the robot restarts smoothly; it falls at once.
   Before the hand is first seen it counts as missing since t = 0.
2. **Onset / cessation** (``hrc_viz.onset``).  At onset the intention model
   is reset and catches up on the pre-onset samples.
3. **Intention.**  While the hand moves, the model's ``p(slot)`` updates.
   The worker's slot the robot reacts to changes only when a new slot leads
   with ``p >= prediction_confidence`` for ``prediction_hold_samples`` samples
   in a row (hysteresis against flicker).  It stays set until the worker's
   part is placed.
4. **Placing.**  When the worker's motion segment ends, the part is in the
   slot nearest the last seen hand position (occupancy ``HUMAN``).
5. **Policy** (``hrc_viz.policy``).  On its way to a slot, the robot's goal
   is re-chosen; a new goal is reached through the smooth switch of
   eqs. 10-12; no goal left turns the robot back to its pick pose along the
   return DMP (with its part).
6. **Speed.**  k_tau = min(safety factor from the hand-TCP distance
   (``hrc_viz.safety``), the tracking cap).
7. **Robot.**  Its cycle: pick (``pick_time``) -> DMP to the slot -> place
   (``place_time``; occupancy ``ROBOT``) -> return DMP -> pick again.  A slot
   that is taken when the robot arrives is a conflict: the part goes back.
   When every slot is full, a new casting model arrives.  Dwell times run at
   k_tau's pace (a stopped robot does not finish a placement).

Without a ``robot`` (the benchmark), the TCP is the DMP's pose (ideal
tracking); with one (``RobotInterface``), every control step commands it and
the distance uses the pose it reports.  Events (onset, predictions,
switches, slow-downs, placements, tracking) are dicts, written as JSON lines
by :func:`event_lines`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum

import numpy as np

from hrc_viz.config import Config, SafetyConfig
from hrc_viz.dmp import CartesianDMP, DMPState
from hrc_viz.onset import OnsetDetector, Phase
from hrc_viz.policy import Occupant, SlotOccupancy, choose_robot_goal
from hrc_viz.robot.interface import Pose, RobotInterface
from hrc_viz.robot.taught import TaughtMotions, taught_motions
from hrc_viz.safety import speed_factor
from hrc_viz.sources import HandSource
from hrc_viz.workcell import Workcell

NAN3 = np.full(3, np.nan)


class RobotPhase(Enum):
    PICKING = "picking"
    TO_SLOT = "to_slot"
    PLACING = "placing"
    RETURNING = "returning"
    WAITING = "waiting"  # at the pick pose, no free slot for it


@dataclass
class Metrics:
    """Running totals of one supervisor run (seconds unless stated)."""

    time: float = 0.0
    min_distance: float = math.inf  # m, hand-TCP, over every control step with a seen hand
    time_below_d_u: float = 0.0
    max_speed_below_d_u: float = 0.0  # m/s, TCP speed while the hand was within d_u
    slowed_time: float = 0.0  # k_tau < 1
    stopped_time: float = 0.0  # k_tau = 0 or a stand-still factor (< 1e-3)
    waiting_time: float = 0.0  # robot with no free slot
    switches: int = 0
    robot_parts: int = 0
    human_parts: int = 0
    conflicts: int = 0  # a part that could not go where its agent took it
    casting_models: int = 0
    tracking_stops: int = 0


@dataclass(frozen=True)
class SupervisorView:
    """A copy of what a UI shows: times s, positions m, ``p`` per slot, ``k_tau`` in [0, 1]."""

    t: float
    hand: np.ndarray | None
    tcp: np.ndarray
    tcp_orientation: np.ndarray
    joints: np.ndarray | None
    goal: int | None
    phase: str
    occupancy: tuple[Occupant, ...]
    p: np.ndarray | None
    human_slot: int | None
    onset_phase: str
    k_tau: float
    distance: float
    hand_missing_for: float


class OracleIntent:
    """An intention 'model' that knows the worker's true slot from onset (the benchmark's upper bound)."""

    def __init__(self, source: HandSource, n_slots: int) -> None:
        self.source = source
        self.n_slots = n_slots

    def reset(self) -> None:
        pass

    def update(self, c: np.ndarray) -> np.ndarray:
        p = np.full(self.n_slots, 1.0 / self.n_slots)
        if self.source.target is not None:
            p = np.zeros(self.n_slots)
            p[self.source.target] = 1.0
        return p


class Supervisor:
    """The loop of Figure 2 for one workcell; not thread-safe (the UI goes through ``ui/``'s boundary)."""

    def __init__(
        self,
        cfg: Config,
        predictor=None,
        robot: RobotInterface | None = None,
        motions: TaughtMotions | None = None,
        on_event: Callable[[dict], None] | None = None,
    ) -> None:
        self.cfg = cfg
        self.cell = Workcell.from_config(cfg.workcell)
        self.motions = motions or taught_motions(cfg, self.cell)
        self.predictor = predictor
        self.robot = robot
        self.safety: SafetyConfig = cfg.safety
        self.on_event = on_event
        self.dt = 1.0 / cfg.control.rate_hz
        self.events: list[dict] = []
        self.metrics = Metrics()
        self.occupancy = SlotOccupancy(self.cell.n_slots)
        self.detector = OnsetDetector.from_config(self.cell, cfg.onset)
        self.t = 0.0
        self._last_seen_t: float | None = None
        self._hand: np.ndarray | None = None  # last seen position
        self._at_model = False  # the worker's hand is at the casting model (after cessation)
        self._place_point: np.ndarray | None = None  # last seen hand position in the goal area
        self._tracking = "ok"
        self._lost_since = 0.0
        self._period = 0.0
        self._cap = 1.0  # tracking cap on k_tau
        self.k_tau = 1.0
        self.distance = math.inf
        self.p: np.ndarray | None = None
        self.human_slot: int | None = None
        self._candidate: tuple[int, int] | None = None  # (slot, samples in a row)
        self._pending_motions: TaughtMotions | None = None
        self._pending_predictor: tuple | None = None
        self._slowed = False
        # robot
        self.goal: int | None = None
        self.carrying = False
        self._dmp: CartesianDMP | None = None
        self._state: DMPState | None = None
        self._timer = 0.0
        self._tcp = (self.motions.pick_position.copy(), self.motions.pick_orientation.copy())
        self.phase = RobotPhase.PICKING
        self._log("robot_phase", phase=self.phase.value)

    # ------------------------------------------------------------------ public

    def tick(self, hand: np.ndarray | None, period: float) -> None:
        """Process one hand sample (``None`` or NaN: not seen), then run the robot for ``period`` s."""
        if not period > 0.0:
            raise ValueError(f"period must be > 0 s, got {period}")
        self._period = period
        seen = hand is not None and bool(np.all(np.isfinite(hand)))
        c = np.asarray(hand, float) if seen else NAN3
        self._track(seen, c)
        self._motion(c)
        self._decide()
        self._speed()
        self._advance(period)
        self.t += period
        self.metrics.time = self.t

    def view(self, hand: np.ndarray | None = None) -> SupervisorView:
        joints = self.robot.state().q if self.robot is not None else None
        missing = self.t - self._last_seen_t if self._last_seen_t is not None else self.t
        return SupervisorView(
            t=self.t,
            hand=None if self._hand is None else self._hand.copy(),
            tcp=self._tcp[0].copy(),
            tcp_orientation=self._tcp[1].copy(),
            joints=joints,
            goal=self.goal,
            phase=self.phase.value,
            occupancy=tuple(self.occupancy.slots),
            p=None if self.p is None else self.p.copy(),
            human_slot=self.human_slot,
            onset_phase=self.detector.phase.value,
            k_tau=self.k_tau,
            distance=self.distance,
            hand_missing_for=missing,
        )

    def set_motions(self, motions: TaughtMotions) -> None:
        """Use re-fitted taught motions (UI: alpha_x, K_p) from the robot's next reach on; the current one ends as fitted."""
        self._pending_motions = motions

    def set_predictor(self, predictor) -> None:
        """Use another intention model (or ``None``) from the next motion onset on."""
        self._pending_predictor = (predictor,)

    def set_safety(self, safety: SafetyConfig) -> None:
        """Replace the speed-scaling parameters (UI sliders); d_u < d_s is checked."""
        if not safety.d_u < safety.d_s:
            raise ValueError(f"d_u = {safety.d_u} m must be smaller than d_s = {safety.d_s} m")
        self.safety = safety

    # ------------------------------------------------------------------ steps

    def _log(self, event: str, **fields) -> None:
        entry = {"t": round(self.t, 4), "event": event, **fields}
        self.events.append(entry)
        if self.on_event is not None:
            self.on_event(entry)

    def _track(self, seen: bool, c: np.ndarray) -> None:
        lost = self.cfg.supervisor.lost_tracking
        if seen:
            self._hand = c
            self._last_seen_t = self.t
            if self._tracking in ("slow", "stop"):
                self._log("tracking_back", after=round(self.t - self._lost_since, 4))
            self._tracking = "ok"
            rate = 1.0 / lost.resume_time if lost.resume_time > 0 else math.inf
            self._cap = min(1.0, self._cap + rate * self._period)
            return
        missing = self.t - self._last_seen_t if self._last_seen_t is not None else self.t
        if self._tracking == "ok":
            self._lost_since = self.t
        state = (
            "stop"
            if missing >= lost.stop_after
            else "slow"
            if missing >= lost.slow_after
            else "gap"
        )
        if state != self._tracking and state != "gap":  # a short gap keeps the last seen position
            self._log(f"tracking_{state}", missing_for=round(missing, 4))
            if state == "stop":
                self.metrics.tracking_stops += 1
        self._tracking = state
        cap = 0.0 if state == "stop" else lost.safe_speed if state == "slow" else 1.0
        self._cap = min(self._cap, cap)

    def _motion(self, c: np.ndarray) -> None:
        for event in self.detector.update(c):
            if event.kind == "onset":
                self._log("onset")
                self._candidate = None
                if self._pending_predictor is not None:
                    (self.predictor,), self._pending_predictor = self._pending_predictor, None
                if self.predictor is not None:
                    self.predictor.reset()
                    for sample in event.positions[:-1]:
                        self.predictor.update(sample)
            elif event.kind == "cessation":
                self._log("cessation")
                self._at_model, self._place_point = True, None
            elif event.kind == "abort":
                self._log("abort")
                self.human_slot = self.p = None
        if self._at_model and np.all(np.isfinite(c)):
            if self.cell.goal_area.contains(c):
                self._place_point = c
            else:  # the hand leaves the casting model: its part is where it last was
                self._human_placed()
        if self.predictor is not None and self.detector.phase is Phase.ACTIVE:
            self.p = np.asarray(self.predictor.update(c), float)
            self._hysteresis(self.p)

    def _hysteresis(self, p: np.ndarray) -> None:
        sup = self.cfg.supervisor
        best = int(np.argmax(p))
        if best == self.human_slot or p[best] < sup.prediction_confidence:
            self._candidate = None
            return
        count = self._candidate[1] + 1 if self._candidate and self._candidate[0] == best else 1
        self._candidate = (best, count)
        if count >= sup.prediction_hold_samples:
            self._candidate = None
            self._log("prediction", slot=best, p=round(float(p[best]), 3))
            self.human_slot = best

    def _human_placed(self) -> None:
        self._at_model = False
        if self._place_point is None:
            self._log("human_place_unknown")
        else:
            self._try_place(self.cell.nearest_slot(self._place_point), Occupant.HUMAN)
        self.human_slot = self.p = None

    def _try_place(self, slot: int, who: Occupant) -> bool:
        """Put ``who``'s part in ``slot`` if it is free (a full model is replaced); else log a conflict."""
        if not self.occupancy.is_free(slot):
            self.metrics.conflicts += 1
            self._log(
                "conflict",
                slot=slot,
                by=who.name.lower(),
                holder=self.occupancy.slots[slot].name.lower(),
            )
            return False
        if who is Occupant.HUMAN:
            self.metrics.human_parts += 1
        else:
            self.metrics.robot_parts += 1
        self._log(f"{who.name.lower()}_place", slot=slot)
        if self.occupancy.place(slot, who):
            self.metrics.casting_models += 1
            self._log("new_casting_model", completed=self.occupancy.models_completed)
        return True

    def _decide(self) -> None:
        if self.phase is RobotPhase.TO_SLOT:
            new_goal = choose_robot_goal(self.goal, self.human_slot, self.occupancy, self.cell)
            if new_goal is None:
                self._log("retreat", slot=self.goal)
                self._switch(self.motions.back[self.goal], RobotPhase.RETURNING)
                self.goal = None
            elif new_goal != self.goal:
                self._log(
                    "switch", **{"from": self.goal, "to": new_goal, "x": round(self._state.x, 4)}
                )
                self.metrics.switches += 1
                self._switch(self.motions.to_slot[new_goal], RobotPhase.TO_SLOT)
                self.goal = new_goal
        elif self.phase is RobotPhase.WAITING:
            self._start_reach()

    def _switch(self, dmp: CartesianDMP, phase: RobotPhase) -> None:
        self._state = self._dmp.switch_state(self._state, dmp)
        self._dmp = dmp
        self.phase = phase

    def _start_reach(self) -> None:
        if self._pending_motions is not None:
            self.motions, self._pending_motions = self._pending_motions, None
            self._log("motions_refitted")
        goal = choose_robot_goal(None, self.human_slot, self.occupancy, self.cell)
        if goal is None:
            if self.phase is not RobotPhase.WAITING:
                self._set_phase(RobotPhase.WAITING)
            return
        self.goal = goal
        self._dmp = self.motions.to_slot[goal]
        self._state = self._dmp.initial_state()
        self._set_phase(RobotPhase.TO_SLOT, goal=goal)

    def _set_phase(self, phase: RobotPhase, **fields) -> None:
        self.phase = phase
        self._log("robot_phase", phase=phase.value, **fields)

    def _speed(self) -> None:
        tcp = self._tcp[0]
        if self._hand is not None:
            self.distance = float(np.linalg.norm(self._hand - tcp))
        moving = self._state is not None and self.phase in (
            RobotPhase.TO_SLOT,
            RobotPhase.RETURNING,
        )
        speed = (
            float(np.linalg.norm(self._state.v)) * self.k_tau / self._dmp.tau_ if moving else 0.0
        )
        k_safe = speed_factor(self.distance, speed, self.safety) if self._hand is not None else 1.0
        k = min(k_safe, self._cap)
        if (k < 1.0) != self._slowed:
            self._slowed = k < 1.0
            self._log(
                "slow_down" if self._slowed else "full_speed",
                k_tau=round(k, 6),
                distance=round(self.distance, 4),
            )
        self.k_tau = k

    def _advance(self, period: float) -> None:
        n = max(1, int(round(period / self.dt)))
        m = self.metrics
        k = self.k_tau
        if k < 1.0:
            m.slowed_time += period
        if k < 1e-3:
            m.stopped_time += period
        if self.phase is RobotPhase.WAITING:
            m.waiting_time += period
        positions = None
        if self.phase in (RobotPhase.TO_SLOT, RobotPhase.RETURNING) and k > 0.0:
            self._state, positions, orientations = self._dmp.advance(
                self._state, self.dt, n, tau_scale=k
            )
            if self.robot is not None:
                for y, q in zip(positions, orientations):
                    self.robot.command(Pose(y, q))
                tcp = self.robot.state().tcp
                self._tcp = (tcp.position, tcp.orientation)
            else:
                self._tcp = (positions[-1], orientations[-1])
        elif self.phase in (RobotPhase.PICKING, RobotPhase.PLACING):
            self._timer += period * k
        self._measure(positions, n)
        self._progress()

    def _measure(self, positions: np.ndarray | None, n: int) -> None:
        if self._hand is None:
            return
        m = self.metrics
        path = positions if positions is not None else self._tcp[0][None]
        d = np.linalg.norm(path - self._hand, axis=1)
        m.min_distance = min(m.min_distance, float(d.min()))
        below = d < self.safety.d_u
        if below.any():
            steps = n if positions is None else int(below.sum())
            m.time_below_d_u += steps * self.dt
            if positions is not None and len(positions) > 1:
                speed = np.linalg.norm(np.diff(positions, axis=0), axis=1) / self.dt
                m.max_speed_below_d_u = max(
                    m.max_speed_below_d_u, float(speed[below[1:]].max(initial=0.0))
                )

    def _arrived(self) -> bool:
        sup = self.cfg.supervisor
        error = float(np.linalg.norm(self._state.y - self._dmp.g_))
        speed = float(np.linalg.norm(self._state.v)) / self._dmp.tau_
        return error < sup.arrive_tolerance and speed < sup.arrive_speed

    def _progress(self) -> None:
        sup = self.cfg.supervisor
        if self.phase is RobotPhase.PICKING and self._timer >= sup.pick_time:
            self.carrying = True
            self._start_reach()
        elif self.phase is RobotPhase.TO_SLOT and self._arrived():
            self._timer = 0.0
            self._set_phase(RobotPhase.PLACING, slot=self.goal)
        elif self.phase is RobotPhase.PLACING and self._timer >= sup.place_time:
            slot = self.goal
            if self._try_place(slot, Occupant.ROBOT):
                self.carrying = False
            self._dmp = self.motions.back[slot]
            self._state = self._dmp.initial_state()
            self.goal = None
            self._set_phase(RobotPhase.RETURNING)
        elif self.phase is RobotPhase.RETURNING and self._arrived():
            self._timer = 0.0
            if self.carrying:
                self._start_reach()  # still holding the part: straight to a slot again
            else:
                self._set_phase(RobotPhase.PICKING)


def run(supervisor: Supervisor, source: HandSource, duration: float) -> Supervisor:
    """Feed ``source`` to ``supervisor`` sample by sample for ``duration`` s (or until the source finishes)."""
    period = 1.0 / source.rate_hz
    for i in range(int(round(duration * source.rate_hz))):
        t = i * period
        if source.finished(t):
            break
        supervisor.tick(source.read(t), period)
    return supervisor


def finish(
    supervisor: Supervisor, hand: np.ndarray, period: float, max_time: float = 20.0
) -> Supervisor:
    """After a source ends: the worker's hand rests at ``hand`` until the robot has ended its cycle (or ``max_time``)."""
    for _ in range(int(round(max_time / period))):
        if supervisor.phase in (RobotPhase.PICKING, RobotPhase.WAITING):
            break
        supervisor.tick(hand, period)
    return supervisor


def event_lines(events: list[dict]) -> str:
    """The event log as JSON lines."""
    return "\n".join(json.dumps(e) for e in events)


def summary(supervisor: Supervisor) -> str:
    m = supervisor.metrics
    return (
        f"{m.time:.1f} s: robot placed {m.robot_parts}, worker {m.human_parts}, conflicts {m.conflicts}, "
        f"casting models {m.casting_models}, switches {m.switches}; minimum hand-TCP distance "
        f"{m.min_distance:.3f} m, {m.time_below_d_u:.2f} s within d_u; slowed {m.slowed_time:.1f} s, "
        f"stopped {m.stopped_time:.1f} s, waiting {m.waiting_time:.1f} s"
    )


def main(argv: list[str] | None = None) -> int:
    """CLI: ``python -m hrc_viz.supervisor benchmark [--test FILE] [--duration S] [--policies ...] [--out DIR]``."""
    import argparse
    import sys
    from pathlib import Path

    from hrc_viz.collaboration import POLICIES, benchmark, write
    from hrc_viz.config import ConfigError, load_config
    from hrc_viz.data import DatasetError, load

    parser = argparse.ArgumentParser(
        prog="python -m hrc_viz.supervisor", description="the headless supervisor"
    )
    parser.add_argument("--config", metavar="FILE", help="YAML laid over the shipped config.yaml")
    sub = parser.add_subparsers(dest="command", required=True)
    bm = sub.add_parser(
        "benchmark", help="collaboration benchmark: safety and fluency per intention policy"
    )
    bm.add_argument(
        "--test",
        default="data/split_1/test.npz",
        metavar="FILE",
        help="the worker's recordings (default: split 1's test set from python -m hrc_viz.data generate)",
    )
    bm.add_argument(
        "--duration", type=float, default=300.0, help="simulated seconds per policy (default 300)"
    )
    bm.add_argument("--policies", nargs="+", choices=POLICIES, default=list(POLICIES))
    bm.add_argument(
        "--models", default="models", metavar="DIR", help="where lstm.pt, transformer.pt, pf.pt are"
    )
    bm.add_argument("--seed", type=int, default=0)
    bm.add_argument("--out", default="runs/collaboration", metavar="DIR")
    args = parser.parse_args(argv)
    if not args.duration > 0:
        parser.error(f"--duration must be > 0 s, got {args.duration}")
    try:
        cfg = load_config(args.config)
        test = load(args.test)
    except (ConfigError, DatasetError) as exc:
        hint = (
            "; make it with: python -m hrc_viz.data generate --out data --seed 0"
            if "not found" in str(exc)
            else ""
        )
        print(f"error: {exc}{hint}", file=sys.stderr)
        return 2
    try:
        results = benchmark(cfg, test, args.policies, args.duration, args.seed, Path(args.models))
    except (FileNotFoundError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(write(results, Path(args.out), args.test, args.seed))
    print(f"wrote {args.out}/collaboration.md and collaboration.json")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
