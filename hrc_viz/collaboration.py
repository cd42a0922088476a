"""Collaboration benchmark: the worker and the robot fill casting models together; safety and fluency per policy.

The worker replays the test trajectories of a split (``WorkerReplay``): for
each part it picks, uniformly at random (seeded), one of the slots that are
free and not being filled by the robot right then (placing, or its TCP
within 10 cm of the slot), and replays a recording
that goes there; with no such slot it waits.  Meanwhile the supervisor runs
the robot with one intention policy:

* ``none``: no intention recognition, the robot's fixed plan (lowest free
  slot) with the collision slow-down only;
* ``lstm``, ``transformer``, ``pf``: the shipped models (``models/*.pt``);
* ``oracle``: the worker's true slot, known from onset.

Figures per policy, from a per-sample trace of the run:

* **slot conflicts**: reaches at whose completion the robot aims at the same
  slot (its goal while moving or placing), plus robot arrivals at the slot
  the worker is reaching for; and **blocked parts**: parts that could not go
  where their agent took them (the slot was taken);
* **safety**: minimum hand-TCP distance, time with the hand within d_u, and
  the fastest the TCP moved meanwhile (the paper's guarantee: ~0);
* **robot**: DMP switches per robot part, idle time (no free slot, or
  stopped), slowed time (k_tau < 1), cycle time (time per robot part);
* **fluency** (Hoffman 2019, "Evaluating fluency in human-robot
  collaboration"), as shares of the task time: human idle (H-IDLE, the worker
  waits for a slot), robot idle (R-IDLE), concurrent activity (C-ACT, both
  active), functional delay (F-DEL).  Hoffman defines F-DEL as the time
  between one agent's action ending and the other's starting; in this
  concurrent task we count the time in which an agent is idle *because of the
  other*: the worker waiting on a slot the robot fills, the robot waiting for
  a slot the worker is about to fill, or the robot stopped (k_tau < 1e-3) by
  the worker's hand.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from hrc_viz.cli import run_command
from hrc_viz.config import Config, load_config
from hrc_viz.data import Dataset, DatasetError, load
from hrc_viz.intent.shipped import MODELS_DIR, SHIPPED, model_file
from hrc_viz.robot.taught import TaughtMotions, taught_motions
from hrc_viz.sources import HandSource, WorkerReplay
from hrc_viz.supervisor import EventKind, IntentModel, OracleIntent, RobotPhase, Supervisor
from hrc_viz.supervisor.loop import STAND_STILL

POLICIES = ("none", *SHIPPED, "oracle")
NEAR_SLOT = 0.10  # m: a worker does not reach into a slot whose robot TCP is this close


@dataclass
class PolicyResult:
    policy: str
    duration_s: float
    wall_s: float
    robot_parts: int
    worker_parts: int
    casting_models: int
    slot_conflicts: int
    blocked_parts: int
    min_distance_m: float
    time_below_d_u_s: float
    max_speed_within_d_u_m_s: float
    switches_per_robot_part: float
    robot_idle_share: float
    robot_slowed_share: float
    robot_cycle_time_s: float
    h_idle: float
    r_idle: float
    c_act: float
    f_del: float


class FreeSlotWorker:
    """The benchmark's worker: a random free slot that the robot is not filling right now, then a recording to it.

    ``next_reach`` is :class:`~hrc_viz.sources.WorkerReplay`'s callback; it
    looks at ``supervisor``'s occupancy and robot.  The slots' recordings
    are drawn from seeded permutations, in turn.
    """

    def __init__(self, test: Dataset, rng: np.random.Generator, supervisor: Supervisor) -> None:
        self.rng = rng
        self.supervisor = supervisor
        self.pools = {
            c: list(rng.permutation(np.flatnonzero(test.labels == c)))
            for c in range(test.n_classes)
        }
        self.cursor = dict.fromkeys(self.pools, 0)

    def next_reach(self) -> int | None:
        sup = self.supervisor
        near = (
            sup.goal is not None
            and np.linalg.norm(sup.tcp - sup.cell.slot_positions[sup.goal]) < NEAR_SLOT
        )
        busy_slot = sup.goal if sup.phase is RobotPhase.PLACING or near else None
        choices = [s for s in sup.occupancy.free_slots() if s != busy_slot and self.pools.get(s)]
        if not choices:
            return None
        slot = int(self.rng.choice(choices))
        pool = self.pools[slot]
        j = pool[self.cursor[slot] % len(pool)]
        self.cursor[slot] += 1
        return int(j)


def policy_model(
    policy: str, source: HandSource, n_slots: int, models_dir: Path
) -> IntentModel | None:
    """The intention model of ``policy``: none, a shipped network from ``models_dir``, or the oracle."""
    if policy not in POLICIES:
        raise ValueError(f"unknown policy {policy!r}; choose from {', '.join(POLICIES)}")
    if policy == "none":
        return None
    if policy == "oracle":
        return OracleIntent(source, n_slots)
    from hrc_viz.intent.streaming import StreamingPredictor

    return StreamingPredictor.from_checkpoint(model_file(policy, models_dir), n_slots)


def run_policy(
    cfg: Config,
    test: Dataset,
    policy: str,
    duration: float,
    seed: int,
    models_dir: Path = MODELS_DIR,
    motions: TaughtMotions | None = None,
) -> PolicyResult:
    """One policy for ``duration`` simulated seconds against the seeded worker."""
    if policy not in POLICIES:
        raise ValueError(f"unknown policy {policy!r}; choose from {', '.join(POLICIES)}")
    sup = Supervisor(cfg, motions=motions)
    worker = FreeSlotWorker(test, np.random.default_rng(seed), sup)
    source = WorkerReplay(test, worker.next_reach, cfg)
    # the model takes over at the worker's first onset, before which no model is asked
    sup.set_predictor(policy_model(policy, source, sup.cell.n_slots, models_dir))
    period = 1.0 / source.rate_hz
    n = int(round(duration * source.rate_hz))
    goal, target, kind_wait, robot_idle, blocked_by_worker, stopped = (
        np.zeros(n, int) for _ in range(6)
    )
    wall = time.perf_counter()
    for i in range(n):
        hand = source.read(i * period)
        worker_target = source.target
        sup.tick(hand, period)
        goal[i] = -1 if sup.goal is None else sup.goal
        target[i] = -1 if worker_target is None else worker_target
        kind_wait[i] = not source.busy
        stopped[i] = sup.k_tau < STAND_STILL and sup.phase is not RobotPhase.WAITING
        robot_idle[i] = sup.phase is RobotPhase.WAITING or stopped[i]
        blocked_by_worker[i] = sup.phase is RobotPhase.WAITING or (
            stopped[i] and sup.distance < cfg.safety.d_s
        )
    wall = time.perf_counter() - wall

    # slot conflicts: at each reach's completion the robot aims at that slot; or the robot arrives at the worker's slot
    conflicts = 0
    for _, t1, _, label in source.reaches:
        i1 = min(int(round(t1 * source.rate_hz)), n - 1)
        if t1 * source.rate_hz < n and goal[i1] == label:
            conflicts += 1
    placing = RobotPhase.PLACING.value
    for e in sup.events:
        if e.kind is EventKind.ROBOT_PHASE and e.phase == placing:
            i = min(int(round(e.t * source.rate_hz)), n - 1)
            conflicts += bool(target[i] == e.slot)
    m = sup.metrics
    h_idle = float(kind_wait.mean())
    r_idle = float(robot_idle.mean())
    return PolicyResult(
        policy=policy,
        duration_s=n * period,
        wall_s=wall,
        robot_parts=m.robot_parts,
        worker_parts=m.human_parts,
        casting_models=m.casting_models,
        slot_conflicts=conflicts,
        blocked_parts=m.conflicts,
        min_distance_m=m.min_distance,
        time_below_d_u_s=m.time_below_d_u,
        max_speed_within_d_u_m_s=m.max_speed_below_d_u,
        switches_per_robot_part=m.switches / max(m.robot_parts, 1),
        robot_idle_share=r_idle,
        robot_slowed_share=m.slowed_time / m.time,
        robot_cycle_time_s=m.time / m.robot_parts if m.robot_parts else float("inf"),
        h_idle=h_idle,
        r_idle=r_idle,
        c_act=float(((1 - kind_wait) * (1 - robot_idle)).mean()),
        f_del=float(np.maximum(kind_wait, blocked_by_worker).mean()),
    )


def benchmark(
    cfg: Config, test: Dataset, policies, duration: float, seed: int, models_dir: Path
) -> list[PolicyResult]:
    motions = taught_motions(cfg)
    results = []
    for policy in tqdm(policies, desc="policies", unit="policy"):
        results.append(run_policy(cfg, test, policy, duration, seed, models_dir, motions))
    return results


def table(results: list[PolicyResult], test_name: str, seed: int) -> str:
    rows = [
        ("slot conflicts", lambda r: f"{r.slot_conflicts}"),
        ("blocked parts", lambda r: f"{r.blocked_parts}"),
        ("parts robot / worker", lambda r: f"{r.robot_parts} / {r.worker_parts}"),
        ("casting models", lambda r: f"{r.casting_models}"),
        ("min hand-TCP distance (m)", lambda r: f"{r.min_distance_m:.3f}"),
        ("time within d_u (s)", lambda r: f"{r.time_below_d_u_s:.2f}"),
        ("TCP speed while within d_u (m/s, max)", lambda r: f"{r.max_speed_within_d_u_m_s:.1e}"),
        ("DMP switches per robot part", lambda r: f"{r.switches_per_robot_part:.2f}"),
        ("robot slowed (share)", lambda r: f"{r.robot_slowed_share:.2f}"),
        ("robot cycle time (s)", lambda r: f"{r.robot_cycle_time_s:.2f}"),
        ("H-IDLE", lambda r: f"{r.h_idle:.3f}"),
        ("R-IDLE", lambda r: f"{r.r_idle:.3f}"),
        ("C-ACT", lambda r: f"{r.c_act:.3f}"),
        ("F-DEL", lambda r: f"{r.f_del:.3f}"),
        ("simulated / wall time", lambda r: f"{r.duration_s / r.wall_s:.0f}x"),
    ]
    lines = ["| | " + " | ".join(r.policy for r in results) + " |", "|---|" + "---|" * len(results)]
    lines += [f"| {name} | " + " | ".join(fmt(r) for r in results) + " |" for name, fmt in rows]
    duration = results[0].duration_s if results else 0.0
    lines.append(
        f"\n{duration:.0f} simulated seconds per policy against the worker replaying {test_name} (seed {seed})."
    )
    return "\n".join(lines)


def write(results: list[PolicyResult], out_dir: Path, test_name: str, seed: int) -> str:
    out_dir.mkdir(parents=True, exist_ok=True)
    text = table(results, test_name, seed)
    (out_dir / "collaboration.md").write_text(text + "\n")
    payload = {"test": test_name, "seed": seed, "results": [asdict(r) for r in results]}
    (out_dir / "collaboration.json").write_text(json.dumps(payload, indent=1) + "\n")
    return text


def main(argv: list[str] | None = None) -> int:
    """``python -m hrc_viz.supervisor benchmark [--test FILE] [--duration S] [--policies ...] [--out DIR]``."""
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
        "--models", default=str(MODELS_DIR), metavar="DIR", help="where the shipped NAME.pt are"
    )
    bm.add_argument("--seed", type=int, default=0)
    bm.add_argument("--out", default="runs/collaboration", metavar="DIR")
    args = parser.parse_args(argv)
    if not args.duration > 0:
        parser.error(f"--duration must be > 0 s, got {args.duration}")

    def command() -> None:
        cfg = load_config(args.config)
        try:
            test = load(args.test)
        except DatasetError as exc:
            if "not found" in str(exc):
                hint = "make it with: python -m hrc_viz.data generate --out data --seed 0"
                raise DatasetError(f"{exc}; {hint}") from exc
            raise
        results = benchmark(cfg, test, args.policies, args.duration, args.seed, Path(args.models))
        print(write(results, Path(args.out), args.test, args.seed))
        print(f"wrote {args.out}/collaboration.md and collaboration.json")

    return run_command(command, ValueError)  # ConfigError, DatasetError, a refused model file
