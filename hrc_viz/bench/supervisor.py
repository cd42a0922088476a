"""Benchmark rows of the supervisor: simulated seconds per wall-clock second of the whole loop on one core."""

from __future__ import annotations

import statistics
import time
from pathlib import Path

from hrc_viz.bench import Row, bench
from hrc_viz.config import default_config
from hrc_viz.data import load
from hrc_viz.intent.shipped import model_file
from hrc_viz.robot import Pose, SimulatedPanda, taught_motions
from hrc_viz.sources import WorkerReplay
from hrc_viz.supervisor import OracleIntent, Supervisor, run

ROOT = Path(__file__).resolve().parents[2]
SIMULATED_S = 30.0


def _speed(make_predictor, robot: bool, repeat: int = 3) -> float:
    cfg = default_config()
    demo = load(ROOT / "assets" / "demo_recordings.npz")
    motions = taught_motions(cfg)
    ratios = []
    for _ in range(repeat):
        source = WorkerReplay.from_order(demo, range(len(demo)), cfg)
        arm = (
            SimulatedPanda(cfg, Pose(motions.pick_position, motions.pick_orientation))
            if robot
            else None
        )
        sup = Supervisor(cfg, predictor=make_predictor(source), robot=arm, motions=motions)
        t0 = time.perf_counter()
        run(sup, source, SIMULATED_S)
        ratios.append(sup.t / (time.perf_counter() - t0))
    return statistics.median(ratios)


@bench("supervisor")
def supervisor_rows() -> list[Row]:
    from hrc_viz.intent.streaming import StreamingPredictor

    n_slots = len(default_config().workcell.slots)

    def lstm(_source):
        return StreamingPredictor.from_checkpoint(model_file("lstm"), n_slots)

    oracle = _speed(lambda source: OracleIntent(source, n_slots), robot=False)
    with_lstm = _speed(lstm, robot=False)
    with_ik = _speed(lambda source: OracleIntent(source, n_slots), robot=True, repeat=1)
    return [
        Row(
            "supervisor loop, oracle intent, ideal tracking (simulated s per wall s)",
            oracle,
            "x",
            ">= 50x",
        ),
        Row("supervisor loop, shipped LSTM, ideal tracking", with_lstm, "x", ">= 50x"),
        Row("supervisor loop, oracle intent, simulated Panda with IK at 1 kHz", with_ik, "x"),
    ]
