"""A recorded worker through the supervisor, once (``python app.py --headless``), one line per reach.

A camera's worker has no recorded reaches: :func:`seen_reach_report` gives one
line per reach the supervisor saw instead.
"""

from __future__ import annotations

from collections.abc import Iterable

from hrc_viz.config import Config
from hrc_viz.data import Dataset
from hrc_viz.robot.interface import RobotInterface
from hrc_viz.sources import WorkerReplay
from hrc_viz.supervisor.events import EventKind
from hrc_viz.supervisor.intent import IntentModel, OracleIntent
from hrc_viz.supervisor.loop import Supervisor


def replay_session(
    cfg: Config,
    replay: Dataset,
    indices: Iterable[int],
    predictor: IntentModel | None = None,
    oracle: bool = False,
    robot: RobotInterface | None = None,
) -> tuple[Supervisor, WorkerReplay]:
    """The worker replaying ``indices`` of ``replay`` once, and a supervisor (the oracle's with ``oracle``)."""
    source = WorkerReplay.from_order(replay, indices, cfg)
    model = OracleIntent(source, replay.n_classes) if oracle else predictor
    return Supervisor(cfg, predictor=model, robot=robot), source


def reach_report(supervisor: Supervisor, source: WorkerReplay, replay: Dataset) -> list[str]:
    """One line per replayed reach: the worker's slot, the last prediction during it, where each agent placed."""
    names = replay.class_names
    lines = []
    for k, (t0, t1, j, label) in enumerate(source.reaches):
        t_next = source.reaches[k + 1][0] if k + 1 < len(source.reaches) else float("inf")
        window = [e for e in supervisor.events if t0 <= e.t < t_next]
        lines.append(f"trajectory {j} ({names[label]}): " + _outcome(window, t1, names))
    return lines


def seen_reach_report(supervisor: Supervisor, names: list[str]) -> list[str]:
    """One line per reach the supervisor saw (a camera's worker: no recorded slot), onset to onset."""
    events = supervisor.events
    onsets = [e.t for e in events if e.kind is EventKind.ONSET]
    lines = []
    for k, t0 in enumerate(onsets):
        t_next = onsets[k + 1] if k + 1 < len(onsets) else float("inf")
        window = [e for e in events if t0 <= e.t < t_next]
        ends = [e.t for e in window if e.kind in (EventKind.CESSATION, EventKind.ABORT)]
        if any(e.kind is EventKind.ABORT for e in window):
            head = f"reach {k + 1} at {t0:.1f} s (turned back)"
        elif ends:
            head = f"reach {k + 1} at {t0:.1f}-{ends[0]:.1f} s"
        else:
            head = f"reach {k + 1} at {t0:.1f} s (not ended)"
        lines.append(f"{head}: " + _outcome(window, ends[0] if ends else t_next, names))
    return lines


def _outcome(window: list, t_end: float, names: list[str]) -> str:
    """What the events of one reach say: the last prediction up to ``t_end``, where each agent placed."""
    predicted = [e.slot for e in window if e.kind is EventKind.PREDICTION and e.t <= t_end]
    worker = [
        e
        for e in window
        if e.kind is EventKind.HUMAN_PLACE or (e.kind is EventKind.CONFLICT and e.by == "human")
    ]
    robot = [names[e.slot] for e in window if e.kind is EventKind.ROBOT_PLACE]
    if not worker:
        worker_did = "did not place"
    elif worker[0].kind is EventKind.HUMAN_PLACE:
        worker_did = f"placed in {names[worker[0].slot]}"
    else:
        worker_did = "found its slot taken"
    return (
        f"predicted {names[predicted[-1]] if predicted else 'nothing'}; "
        f"worker {worker_did}; robot placed in {', '.join(robot) or 'nothing'}"
    )
