"""A scripted episode of the motion core: robot DMP, slot switch and speed scaling against a scripted hand.

This is the headless loop ``app.py`` runs until the supervisor lands.  With a
trained model the worker's slot is the streaming intention model's running
prediction; without one it is *announced* ``reveal_after`` seconds after
onset, a stand-in that the event log names ``"source": "scripted"``.
Everything else is the real code: onset detection, the slot policy, DMP
switching (eqs. 10-12), k_tau.
A missing hand sample (NaN) gives k_tau = epsilon for that sample: the robot
stops rather than guesses (the supervisor will add the lost-tracking timeouts).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from hrc_viz import quaternion as quat
from hrc_viz.config import Config
from hrc_viz.dmp import DMPState
from hrc_viz.dmp.demos import reach_demo
from hrc_viz.onset import OnsetDetector
from hrc_viz.policy import SlotOccupancy, choose_robot_goal
from hrc_viz.robot.interface import Pose, RobotInterface
from hrc_viz.robot.taught import taught_motions
from hrc_viz.safety import speed_factor
from hrc_viz.workcell import Workcell

def hand_path(cell: Workcell, slot: int, rate_hz: float, duration: float = 1.6) -> np.ndarray:
    """A scripted worker reach (n, 3) from the start area to ``slot``, with rest samples at both ends."""
    start = cell.start_area.center.copy()
    goal = cell.slot_positions[slot] + np.array([0.0, 0.0, 0.02])
    _, y, _ = reach_demo(start, goal, quat.IDENTITY, quat.IDENTITY, duration, rate_hz=rate_hz, lift=0.15)
    rest = int(0.3 * rate_hz)
    return np.concatenate([np.repeat(y[:1], rest, 0), y, np.repeat(y[-1:], rest, 0)])


@dataclass
class EpisodeResult:
    """What happened: the event log and the robot's TCP path."""

    events: list[dict] = field(default_factory=list)
    tcp: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    joints: np.ndarray = field(default_factory=lambda: np.zeros((0, 7)))
    hand: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    min_distance: float = float("inf")

    def summary(self) -> str:
        kinds = [e["event"] for e in self.events]
        return (
            f"{len(self.events)} events ({', '.join(sorted(set(kinds)))}); "
            f"switches: {kinds.count('switch')}; minimum hand-TCP distance {self.min_distance:.3f} m"
        )


def run_episode(
    cfg: Config,
    human_slot: int = 0,
    reveal_after: float = 0.4,
    hand: np.ndarray | None = None,
    max_time: float = 8.0,
    predictor=None,
    robot: RobotInterface | None = None,
) -> EpisodeResult:
    """Simulate one concurrent reach of worker and robot on a simulated clock.

    ``hand`` (n, 3), sampled at the camera rate, replaces the scripted reach to
    ``human_slot``.  With a ``predictor`` (a :class:`~hrc_viz.intent.streaming.StreamingPredictor`)
    the worker's slot is the model's running prediction from onset to the end
    of the motion; without one it is announced ``reveal_after`` s after onset.
    A ``robot`` (starting at the taught pick pose) is commanded the DMP's pose
    at every control step; its joints are kept once per hand sample.
    The episode runs until the robot has arrived (phase below 0.01 and within
    5 mm of its goal) after the hand's samples end, or ``max_time``.
    """
    cell = Workcell.from_config(cfg.workcell)
    if not 0 <= human_slot < cell.n_slots:
        raise ValueError(f"human_slot {human_slot} out of range 0..{cell.n_slots - 1}")
    dmps = taught_motions(cfg, cell).to_slot
    occupancy = SlotOccupancy(cell.n_slots)
    detector = OnsetDetector.from_config(cell, cfg.onset)
    hand = hand_path(cell, human_slot, cfg.camera.rate_hz) if hand is None else np.asarray(hand, float)
    n_samples = max(len(hand), int(max_time * cfg.camera.rate_hz))

    dt = 1.0 / cfg.control.rate_hz
    steps_per_sample = max(1, int(round(cfg.control.rate_hz / cfg.camera.rate_hz)))
    goal = choose_robot_goal(None, None, occupancy, cell)
    dmp = dmps[goal]
    state: DMPState = dmp.initial_state()
    result = EpisodeResult()
    result.events.append({"t": 0.0, "event": "robot_goal", "slot": goal})
    onset_t: float | None = None
    predicted: int | None = None
    tcp, joints, seen, slowed = [], [], [], False
    for i in range(n_samples):
        c = hand[min(i, len(hand) - 1)]
        t = i / cfg.camera.rate_hz
        if i >= len(hand) and state.x < 0.01 and np.linalg.norm(state.y - dmp.g_) < 5e-3:
            break
        seen.append(c)
        new_prediction = None
        for event in detector.update(c):
            result.events.append({"t": t, "event": event.kind, "index": event.index})
            if event.kind == "onset":
                onset_t = t
                if predictor is not None:
                    predictor.reset()
                    for sample in event.positions[:-1]:
                        predictor.update(sample)
        if predictor is not None and detector.active and i < len(hand):
            p = predictor.update(c)
            if int(np.argmax(p)) != predicted:
                new_prediction = int(np.argmax(p))
                result.events.append({"t": t, "event": "prediction", "slot": new_prediction, "p": round(float(p.max()), 3),
                                      "source": "model"})
        elif predictor is None and onset_t is not None and predicted is None and t - onset_t >= reveal_after:
            new_prediction = human_slot
            result.events.append({"t": t, "event": "prediction", "slot": new_prediction, "source": "scripted"})
        if new_prediction is not None:
            predicted = new_prediction
            new_goal = choose_robot_goal(goal, predicted, occupancy, cell)
            if new_goal is not None and new_goal != goal:
                state = dmp.switch_state(state, dmps[new_goal])
                result.events.append({"t": t, "event": "switch", "from": goal, "to": new_goal, "x": state.x})
                goal, dmp = new_goal, dmps[new_goal]
        distance = float(np.linalg.norm(state.y - c))
        robot_speed = float(np.linalg.norm(state.v)) / dmp.tau_
        k = speed_factor(distance, robot_speed, cfg.safety)
        if (k < 1.0) != slowed:
            slowed = k < 1.0
            kind = "slow_down" if slowed else "full_speed"
            result.events.append({"t": t, "event": kind, "k_tau": k, "distance": distance})
        result.min_distance = min(result.min_distance, distance)
        for _ in range(steps_per_sample):
            state = dmp.step(state, dt, tau_scale=k)
            if robot is not None:
                robot.command(Pose(state.y, state.q))
        tcp.append(state.y)
        if robot is not None:
            joints.append(robot.state().q)
    result.events.append({"t": len(seen) / cfg.camera.rate_hz, "event": "robot_at", "slot": goal,
                          "error_m": float(np.linalg.norm(state.y - dmp.g_))})
    result.tcp = np.array(tcp)
    result.joints = np.array(joints).reshape(-1, 7)
    result.hand = np.array(seen)
    return result


def event_lines(result: EpisodeResult) -> str:
    """The event log as JSON lines."""
    return "\n".join(json.dumps(e) for e in result.events)
