"""The supervisor's event log: typed events (a kind and its payload), written as JSON lines.

Every event has a time ``t`` (s, the supervisor's clock, rounded to 0.1 ms)
and a :class:`EventKind`; the payload fields that a kind uses are set, the
others stay ``None`` and are left out of the JSON line::

    {"t": 1.2333, "event": "switch", "from": 0, "to": 3, "x": 0.6121}

| kind | payload |
|---|---|
| onset, cessation, abort | - |
| prediction | ``slot`` the worker is heading for, its ``p`` |
| switch | ``from_slot`` -> ``to_slot`` (JSON ``from``, ``to``), phase ``x`` |
| retreat | ``slot`` given up (no free slot left but the worker's) |
| slow_down, full_speed | ``k_tau``, hand-TCP ``distance`` m |
| tracking_slow, tracking_stop | ``missing_for`` s |
| tracking_back | ``after`` s without the hand |
| robot_phase | ``phase``; ``goal`` when it starts for a slot, ``slot`` when placing |
| robot_place, human_place | ``slot`` |
| human_place_unknown | - (the hand left the casting model unseen) |
| conflict | ``slot``, ``by`` whose part could not go there, ``holder`` already there |
| new_casting_model | ``completed`` models so far |
| motions_refitted | - |
| model_unfit | ``model_hz``, ``hand_hz``: the model learnt at another rate and is not used |
| robot_held | ``holds`` so far: the robot held a late loop's target at rest; k_tau is 0 until it rests there |
| robot_resumed | ``after`` s at k_tau 0 since robot_held: the arm rests at its target |
| | (k_tau's cap then rises over ``resume_after_hold``) |
| frames_dropped, frames_kept | ``share`` of a camera's frames at ``hand_hz`` dropped in 2 s (10 %; under 5 %) |
| | ``unmade_share`` (frames_dropped): those of them the camera did not make (below its rate) |
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from enum import StrEnum


class EventKind(StrEnum):
    ONSET = "onset"
    CESSATION = "cessation"
    ABORT = "abort"
    PREDICTION = "prediction"
    SWITCH = "switch"
    RETREAT = "retreat"
    SLOW_DOWN = "slow_down"
    FULL_SPEED = "full_speed"
    TRACKING_SLOW = "tracking_slow"
    TRACKING_STOP = "tracking_stop"
    TRACKING_BACK = "tracking_back"
    ROBOT_PHASE = "robot_phase"
    ROBOT_PLACE = "robot_place"
    HUMAN_PLACE = "human_place"
    HUMAN_PLACE_UNKNOWN = "human_place_unknown"
    CONFLICT = "conflict"
    NEW_CASTING_MODEL = "new_casting_model"
    MOTIONS_REFITTED = "motions_refitted"
    MODEL_UNFIT = "model_unfit"
    FRAMES_DROPPED = "frames_dropped"
    FRAMES_KEPT = "frames_kept"
    ROBOT_HELD = "robot_held"
    ROBOT_RESUMED = "robot_resumed"


# payload field -> its JSON key, in the order the JSON line writes them
_JSON_KEYS = {
    "phase": "phase",
    "goal": "goal",
    "slot": "slot",
    "by": "by",
    "holder": "holder",
    "p": "p",
    "from_slot": "from",
    "to_slot": "to",
    "x": "x",
    "k_tau": "k_tau",
    "distance": "distance",
    "missing_for": "missing_for",
    "after": "after",
    "completed": "completed",
    "model_hz": "model_hz",
    "hand_hz": "hand_hz",
    "share": "share",
    "unmade_share": "unmade_share",
    "holds": "holds",
}


@dataclass(frozen=True, slots=True)
class Event:
    """One entry of the log; see the module docstring for which fields each kind sets."""

    t: float
    kind: EventKind
    phase: str | None = None  # a RobotPhase value
    goal: int | None = None
    slot: int | None = None
    by: str | None = None  # "human" | "robot"
    holder: str | None = None
    p: float | None = None
    from_slot: int | None = None
    to_slot: int | None = None
    x: float | None = None
    k_tau: float | None = None
    distance: float | None = None
    missing_for: float | None = None
    after: float | None = None
    completed: int | None = None
    model_hz: float | None = None
    hand_hz: float | None = None
    share: float | None = None
    unmade_share: float | None = None
    holds: int | None = None

    def to_dict(self) -> dict:
        """The JSON object: ``t``, ``event`` (the kind's name), then the fields this kind sets."""
        out: dict = {"t": self.t, "event": self.kind.value}
        for name, key in _JSON_KEYS.items():
            value = getattr(self, name)
            if value is not None:
                out[key] = value
        return out


class EventLog:
    """The events of one run, stamped with the supervisor's clock ``now`` (s); ``on_event`` sees each as it comes."""

    def __init__(self, on_event: Callable[[Event], None] | None = None) -> None:
        self.events: list[Event] = []
        self.now = 0.0
        self.on_event = on_event

    def add(self, kind: EventKind, **payload) -> Event:
        event = Event(round(self.now, 4), kind, **payload)
        self.events.append(event)
        if self.on_event is not None:
            self.on_event(event)
        return event


def event_lines(events: Iterable[Event]) -> str:
    """The event log as JSON lines."""
    return "\n".join(json.dumps(e.to_dict()) for e in events)
