"""A recorded worker through the supervisor, once (``python app.py --headless``), and one line per reach."""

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
        predicted = [e.slot for e in window if e.kind is EventKind.PREDICTION and e.t <= t1]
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
        lines.append(
            f"trajectory {j} ({names[label]}): "
            f"predicted {names[predicted[-1]] if predicted else 'nothing'}; "
            f"worker {worker_did}; robot placed in {', '.join(robot) or 'nothing'}"
        )
    return lines
