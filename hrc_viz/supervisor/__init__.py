"""The headless supervisor: hand sample -> onset -> intention -> slot policy -> DMP switch -> k_tau -> robot at 1 kHz.

The loop itself is :class:`~hrc_viz.supervisor.loop.Supervisor` (the seed
paper's Figure 2); its parts, each a module of this package: ``tracking``
(lost-tracking fail-safe), ``intent`` (the model protocol, the oracle,
hysteresis), ``placements`` (occupancy and conflicts), ``robot_cycle`` (pick,
reach, place, return; switches and retreats), ``metrics`` and ``events``
(typed, JSON lines).  ``replay`` runs a recorded worker through it and
reports each reach.  ``python -m hrc_viz.supervisor benchmark`` is the
collaboration benchmark (``hrc_viz.collaboration``).
"""

from hrc_viz.supervisor.events import Event, EventKind, EventLog, event_lines
from hrc_viz.supervisor.intent import IntentModel, OracleIntent, PredictionFilter
from hrc_viz.supervisor.loop import Supervisor, SupervisorView, finish, run, summary
from hrc_viz.supervisor.metrics import Metrics
from hrc_viz.supervisor.robot_cycle import RobotPhase

__all__ = [
    "Event",
    "EventKind",
    "EventLog",
    "IntentModel",
    "Metrics",
    "OracleIntent",
    "PredictionFilter",
    "RobotPhase",
    "Supervisor",
    "SupervisorView",
    "event_lines",
    "finish",
    "run",
    "summary",
]
