"""The robot's latest decision in words, for the web app's status: what it did and why."""

from __future__ import annotations

import numpy as np

from hrc_viz.supervisor import Event, EventKind


def explain(event: Event, human_slot: int | None, p: np.ndarray | None) -> str | None:
    """A sentence for a decision ``event`` (switch, retreat, hovering, start, a model not used for
    its rate), given the worker's slot and p.

    Slots are named 1..n as on the page.  ``None`` for events that are not
    the robot's decisions.
    """
    why = ""
    if human_slot is not None:
        why = f" because the worker is heading for slot {human_slot + 1}"
        if p is not None:
            why += f", p = {float(p[human_slot]):.2f}"
    if event.kind is EventKind.SWITCH:
        return f"switched from slot {event.from_slot + 1} to slot {event.to_slot + 1}{why}"
    if event.kind is EventKind.RETREAT:
        return f"gave up slot {event.slot + 1} and turns back to pick{why}: no other slot is free"
    if event.kind is EventKind.ROBOT_PHASE and event.phase == "hovering":
        return f"waits above slot {event.slot + 1} until a slot is free and safe{why}"
    if event.kind is EventKind.MODEL_UNFIT:
        return (
            f"keeps to its plan without the model: it learnt from samples at {event.model_hz:g} Hz "
            f"and the hand comes at {event.hand_hz:g} Hz"
        )
    if event.kind is EventKind.ROBOT_PHASE and event.phase == "to_slot":
        return f"heads for slot {event.goal + 1}" + (why.replace("because", "while") if why else "")
    return None
