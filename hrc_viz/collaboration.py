"""Collaboration benchmark: the worker and the robot fill casting models together; safety and fluency per cell.

A *cell* is one simulated run of ``duration`` s: a conflict model, a worker
model, an intention model, a slot policy and a seed.  The worker replays the
test trajectories of a split (``WorkerReplay``); which slot it reaches for
next is the worker model's:

* ``avoiding``: a random free slot (seeded) that the robot is not filling
  right then (placing, or its TCP within 10 cm of the slot);
* ``own-order``: the next free slot in the worker's own order of slots (a
  seeded permutation, over and over), whatever the robot is doing: the harder
  case for the robot.

With no slot to go to the worker waits in the start area.  The robot's
intention model: ``none`` (no intention recognition: the fixed plan, lowest
free slot, with the collision slow-down only; its slot policy does not
matter and is shown as ``fixed``), the shipped ``lstm``, ``transformer``,
``pf`` (``models/*.pt``, trained on split 1), ``lstm-people`` (today's default
config trained on six people of the diverse population), or the ``oracle``
(the worker's true slot from onset, the upper bound), or a baseline of
``hrc_viz.intent.baselines`` (``end-point``, ``minimum-jerk``, ...) fit on a
training file (``--train``, split 1's by default) and streamed one sample at
a time (``BaselineStream``): does the network pay off over a simple rule in
the cell, not only in an accuracy table?  A rule is always sure (p = 1 for the
slot it names); with ``+p`` after its name (``end-point+p``) it gives
probabilities instead, the softmax of its scores at the scale fit on the same
file, so the confidence threshold and the worker's habits weigh it as they
weigh a network.  The slot policy is one of
``hrc_viz.policy``'s.

**What a conflict costs.**  Under both models the robot meets a hand in its
way as the cell would: speed scaling stops it within d_u and it goes on when
the hand has left; a part that finds its slot taken goes back with its agent
(the robot carries it back or on to another slot; the worker's next reach
carries it, so the wasted reach counts); nothing is placed twice.  The
``costly`` model adds what the ``free`` (earlier) accounting left out: a
worker whose slot has the robot at it (placing or hovering there, or its TCP
within 10 cm of it) stops mid-reach and waits until the robot has left, or
for at most ``supervisor.worker.patience`` (5 s) in one reach and then reaches
on (a robot that crawls towards the hand at the speed scaling's k_tau may
never leave), and that wait counts as the worker's idle time.  The ``free`` model lets the
worker's replay run on regardless, so a conflict costs the worker nothing.

Figures per cell, from a per-sample trace of the run:

* **parts per minute**: robot, worker, total;
* **slot conflicts** (also per minute): reaches at whose completion the robot
  aims at the same slot (its goal while moving or placing), plus robot
  arrivals at the slot the worker is reaching for; of these, the arrivals
  **before onset**: the worker's hand had not yet left the start area, so no
  intention model (the oracle included) had anything to go on; and **blocked parts**:
  parts that could not go where their agent took them (the slot was taken);
* **safety**: minimum hand-TCP distance, time with the hand within d_u, and
  the fastest the TCP moved meanwhile (the paper's guarantee: ~0);
* **robot time per part**, by phase (picking, to the slot at full speed,
  slowed, stopped, hovering or waiting, placing, returning), DMP switches
  and retreats per part: the diagnosis of where fluency goes;
* **fluency** (Hoffman 2019, "Evaluating fluency in human-robot
  collaboration"), as shares of the task time: human idle (H-IDLE, the worker
  waits for a slot or for the robot), robot idle (R-IDLE: waiting, hovering
  or stopped), concurrent activity (C-ACT, both active), functional delay
  (F-DEL).  Hoffman defines F-DEL as the time between one agent's action
  ending and the other's starting; in this concurrent task we count the time
  in which an agent is idle *because of the other*: the worker waiting on a
  slot or on the robot, the robot waiting for a slot the worker is about to
  fill, or the robot stopped (k_tau < 1e-3) by the worker's hand.

Over seeds, each figure is given as its mean and a 95 % confidence interval
(Student's t).  ``python -m hrc_viz.supervisor benchmark`` runs the cells in
parallel processes, resumably, and writes the tables, the JSON and a plot.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from multiprocessing import get_context
from pathlib import Path

import numpy as np
from tqdm import tqdm

from hrc_viz.cli import run_command
from hrc_viz.config import Config, load_config
from hrc_viz.data import Dataset, DatasetError, load
from hrc_viz.intent.baselines import BASELINES, SCALE_FIT
from hrc_viz.intent.shipped import ALL, MODELS_DIR, model_file
from hrc_viz.onset import Phase
from hrc_viz.policy import POLICIES, make_policy
from hrc_viz.robot.taught import TaughtMotions, taught_motions
from hrc_viz.sources import HandSource, WorkerReplay
from hrc_viz.supervisor import EventKind, IntentModel, OracleIntent, RobotPhase, Supervisor
from hrc_viz.supervisor.intent import rate_problem
from hrc_viz.supervisor.loop import STAND_STILL
from hrc_viz.sweep import LOCAL, ray_address
from hrc_viz.workcell import slot_names_note, slot_order_problem

PROBABILITIES = "+p"  # after a rule's name: streamed with probabilities, not always sure
RULES = (*BASELINES, *(f"{kind}{PROBABILITIES}" for kind in BASELINES))
MODELS = ("none", *ALL, *RULES, "oracle")
WORKERS = ("avoiding", "own-order")
CONFLICT_MODELS = ("costly", "free")
FIXED = "fixed"  # the slot policy shown for the model "none" (the fixed plan)
RESULT_FORMAT = 2  # of a cell's JSON; 2: conflicts before onset
NEAR_SLOT = 0.10  # m: a worker does not reach into a slot whose robot TCP is this close
IDLE = (RobotPhase.WAITING, RobotPhase.HOVERING)
# t_{0.975, n-1} for a 95 % interval of a mean over n seeds
_T95 = {2: 12.706, 3: 4.303, 4: 3.182, 5: 2.776, 6: 2.571, 7: 2.447, 8: 2.365, 9: 2.306, 10: 2.262}


@dataclass(frozen=True)
class Cell:
    """One run: conflict model, worker model, intention model, slot policy, seed."""

    conflicts: str
    worker: str
    model: str
    policy: str
    seed: int

    def __post_init__(self) -> None:
        for name, value, allowed in (
            ("conflict model", self.conflicts, CONFLICT_MODELS),
            ("worker", self.worker, WORKERS),
            ("model", self.model, MODELS),
        ):
            if value not in allowed:
                raise ValueError(f"unknown {name} {value!r}; choose from {', '.join(allowed)}")
        allowed_policies = (FIXED,) if self.model == "none" else tuple(POLICIES)
        if self.policy not in allowed_policies:
            raise ValueError(
                f"slot policy {self.policy!r} with model {self.model!r}: "
                f"choose from {', '.join(allowed_policies)}"
            )

    @property
    def name(self) -> str:
        return f"{self.conflicts}_{self.worker}_{self.model}_{self.policy}_seed{self.seed}"

    @property
    def group(self) -> tuple[str, str, str, str]:
        return (self.conflicts, self.worker, self.model, self.policy)


@dataclass
class CellResult:
    cell: Cell
    duration_s: float
    wall_s: float
    robot_parts: int
    worker_parts: int
    casting_models: int
    slot_conflicts: int
    conflicts_before_onset: int  # of slot_conflicts: arrivals before the worker's onset was seen
    blocked_parts: int
    min_distance_m: float
    time_below_d_u_s: float
    max_speed_within_d_u_m_s: float
    switches: int
    retreats: int
    worker_wait_s: float  # stood still mid-reach for the robot (costly model)
    h_idle: float
    r_idle: float
    c_act: float
    f_del: float
    robot_time_s: dict[str, float] = field(default_factory=dict)  # per phase, see PHASE_BUCKETS

    @property
    def minutes(self) -> float:
        return self.duration_s / 60.0

    def figures(self) -> dict[str, float]:
        """The figures that are averaged over seeds."""
        parts = max(self.robot_parts, 1)
        out = {
            "robot_ppm": self.robot_parts / self.minutes,
            "worker_ppm": self.worker_parts / self.minutes,
            "total_ppm": (self.robot_parts + self.worker_parts) / self.minutes,
            "conflicts_pm": self.slot_conflicts / self.minutes,
            "conflicts_before_onset_pm": self.conflicts_before_onset / self.minutes,
            "blocked_pm": self.blocked_parts / self.minutes,
            "min_distance_m": self.min_distance_m,
            "time_below_d_u_s": self.time_below_d_u_s,
            "max_speed_within_d_u_m_s": self.max_speed_within_d_u_m_s,
            "switches_per_part": self.switches / parts,
            "retreats_per_part": self.retreats / parts,
            "worker_wait_s": self.worker_wait_s,
            "h_idle": self.h_idle,
            "r_idle": self.r_idle,
            "c_act": self.c_act,
            "f_del": self.f_del,
        }
        out.update({f"part_{k}_s": v / parts for k, v in self.robot_time_s.items()})
        return out

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> CellResult:
        return cls(**{**d, "cell": Cell(**d["cell"])})


PHASE_BUCKETS = (
    "picking",
    "to_slot",
    "slowed",
    "stopped",
    "hovering",
    "waiting",
    "placing",
    "returning",
)


def _bucket(phase: RobotPhase, k_tau: float) -> str:
    """Where one sample of the robot's time goes (moving phases split by k_tau)."""
    if phase in (RobotPhase.WAITING, RobotPhase.HOVERING):
        return phase.value
    if k_tau < STAND_STILL:
        return "stopped"
    if phase is RobotPhase.TO_SLOT:
        return "to_slot" if k_tau >= 1.0 else "slowed"
    if phase is RobotPhase.RETURNING:
        return "returning" if k_tau >= 1.0 else "slowed"
    return phase.value  # picking, placing (their dwell runs at k_tau's pace)


# ---------------------------------------------------------------------- workers


class _Worker:
    """Recordings per slot, drawn from seeded permutations in turn; ``next_reach`` is WorkerReplay's callback."""

    def __init__(self, test: Dataset, rng: np.random.Generator, supervisor: Supervisor) -> None:
        self.rng = rng
        self.supervisor = supervisor
        self.pools = {
            c: list(rng.permutation(np.flatnonzero(test.labels == c)))
            for c in range(test.n_classes)
        }
        self.cursor = dict.fromkeys(self.pools, 0)

    def _recording(self, slot: int) -> int:
        pool = self.pools[slot]
        j = pool[self.cursor[slot] % len(pool)]
        self.cursor[slot] += 1
        return int(j)

    def robot_at(self, slot: int) -> bool:
        """Whether the robot is at ``slot``: placing or hovering there, or its TCP within 10 cm on its way."""
        sup = self.supervisor
        if sup.goal != slot:
            return False
        if sup.phase in (RobotPhase.PLACING, RobotPhase.HOVERING):
            return True
        return bool(np.linalg.norm(sup.tcp - sup.cell.slot_positions[slot]) < NEAR_SLOT)


class FreeSlotWorker(_Worker):
    """The ``avoiding`` worker: a random free slot that the robot is not filling right now."""

    def next_reach(self) -> int | None:
        sup = self.supervisor
        choices = [
            s for s in sup.occupancy.free_slots() if not self.robot_at(s) and self.pools.get(s)
        ]
        if not choices:
            return None
        return self._recording(int(self.rng.choice(choices)))


class OwnOrderWorker(_Worker):
    """The ``own-order`` worker: the next free slot in its own order of slots, whatever the robot does."""

    def __init__(self, test: Dataset, rng: np.random.Generator, supervisor: Supervisor) -> None:
        super().__init__(test, rng, supervisor)
        self.order = [int(s) for s in rng.permutation(test.n_classes)]
        self.k = 0

    def next_reach(self) -> int | None:
        free = set(self.supervisor.occupancy.free_slots())
        n = len(self.order)
        for step in range(n):
            slot = self.order[(self.k + step) % n]
            if slot in free and self.pools.get(slot):
                self.k = (self.k + step + 1) % n
                return self._recording(slot)
        return None


WORKER_MODELS = {"avoiding": FreeSlotWorker, "own-order": OwnOrderWorker}


def intent_model(
    model: str,
    source: HandSource,
    n_slots: int,
    models_dir: Path = MODELS_DIR,
    fitted: dict | None = None,
) -> IntentModel | None:
    """The intention model called ``model``: none, a shipped network from ``models_dir``, a
    baseline from ``fitted`` (kind -> :class:`~hrc_viz.intent.baselines.Baseline`, as
    :func:`fit_baselines` gives), or the oracle."""
    if model not in MODELS:
        raise ValueError(f"unknown model {model!r}; choose from {', '.join(MODELS)}")
    if model == "none":
        return None
    if model == "oracle":
        return OracleIntent(source, n_slots)
    from hrc_viz.intent.streaming import BaselineStream, StreamingPredictor

    if kind := rule_kind(model):
        if not fitted or kind not in fitted:
            raise ValueError(f"the {kind} baseline is fit on a training file (--train): none given")
        if len(fitted[kind].class_names) != n_slots:
            raise ValueError(
                f"the {kind} baseline names {len(fitted[kind].class_names)} classes but the "
                f"workcell has {n_slots} slots"
            )
        return BaselineStream(fitted[kind], probabilities=model.endswith(PROBABILITIES))

    return StreamingPredictor.from_checkpoint(model_file(model, models_dir), n_slots)


def rule_kind(model: str) -> str | None:
    """The baseline the model ``model`` streams (``end-point`` for ``end-point+p`` too); None
    where it is not a rule."""
    return model.removesuffix(PROBABILITIES) if model in RULES else None


def fit_baselines(models: list[str], train: Dataset | None) -> dict:
    """The baselines among ``models``, fit on ``train`` (kind -> Baseline; {} where none is
    named); a rule named with and without ``+p`` is fit once."""
    from hrc_viz.intent import baselines

    kinds = [k for k in dict.fromkeys(rule_kind(m) for m in models) if k]
    if kinds and train is None:
        raise ValueError(f"the {kinds[0]} baseline is fit on a training file (--train): none given")
    return {kind: baselines.fit(kind, train) for kind in kinds}


# ---------------------------------------------------------------------- one cell


def run_cell(
    cfg: Config,
    test: Dataset,
    cell: Cell,
    duration: float,
    models_dir: Path = MODELS_DIR,
    motions: TaughtMotions | None = None,
    fitted: dict | None = None,
) -> CellResult:
    """One cell for ``duration`` simulated seconds (``fitted``: the baselines, as
    :func:`fit_baselines` gives them, where the cell's model is one)."""
    separation = cfg.supervisor.slot_separation
    policy = make_policy("paper" if cell.policy == FIXED else cell.policy, separation)
    sup = Supervisor(cfg, motions=motions, policy=policy)
    worker = WORKER_MODELS[cell.worker](test, np.random.default_rng(cell.seed), sup)
    source = WorkerReplay(test, worker.next_reach, cfg)
    if cell.conflicts == "costly":
        source.hold = worker.robot_at
    # the model takes over at the worker's first onset, before which no model is asked
    sup.set_predictor(intent_model(cell.model, source, sup.cell.n_slots, models_dir, fitted))
    period = 1.0 / source.rate_hz
    n = int(round(duration * source.rate_hz))
    goal, target, worker_idle, robot_idle, blocked_by_worker, moving = (
        np.zeros(n, int) for _ in range(6)
    )
    robot_time = dict.fromkeys(PHASE_BUCKETS, 0.0)
    wall = time.perf_counter()
    for i in range(n):
        hand = source.read(i * period)
        worker_target = source.target
        sup.tick(hand, period)
        phase, k_tau = sup.phase, sup.k_tau
        robot_time[_bucket(phase, k_tau)] += period
        goal[i] = -1 if sup.goal is None else sup.goal
        target[i] = -1 if worker_target is None else worker_target
        worker_idle[i] = not source.busy
        stopped = k_tau < STAND_STILL and phase not in IDLE
        robot_idle[i] = phase in IDLE or stopped
        blocked_by_worker[i] = phase in IDLE or (stopped and sup.distance < cfg.safety.d_s)
        # the onset of the reach under way was seen (and no new reach has begun since)
        moving[i] = sup.detector.phase in (Phase.ACTIVE, Phase.ENDING)
    wall = time.perf_counter() - wall

    conflicts, before_onset = count_conflicts(
        source.reaches, sup.events, goal, target, moving, source.rate_hz
    )
    m = sup.metrics
    return CellResult(
        cell=cell,
        duration_s=n * period,
        wall_s=wall,
        robot_parts=m.robot_parts,
        worker_parts=m.human_parts,
        casting_models=m.casting_models,
        slot_conflicts=conflicts,
        conflicts_before_onset=before_onset,
        blocked_parts=m.conflicts,
        min_distance_m=m.min_distance,
        time_below_d_u_s=m.time_below_d_u,
        max_speed_within_d_u_m_s=m.max_speed_below_d_u,
        switches=m.switches,
        retreats=sum(e.kind is EventKind.RETREAT for e in sup.events),
        worker_wait_s=source.held_time,
        h_idle=float(worker_idle.mean()),
        r_idle=float(robot_idle.mean()),
        c_act=float(((1 - worker_idle) * (1 - robot_idle)).mean()),
        f_del=float(np.maximum(worker_idle, blocked_by_worker).mean()),
        robot_time_s=robot_time,
    )


def count_conflicts(
    reaches, events, goal: np.ndarray, target: np.ndarray, moving: np.ndarray, rate_hz: float
) -> tuple[int, int]:
    """Slot conflicts of a run, and how many of them came before the worker's onset was seen.

    Per sample ``i``: ``goal`` the robot's goal slot (-1: none), ``target`` the
    slot the worker is reaching for (-1: none), ``moving`` whether the onset
    detector had seen the reach under way.  A conflict is a reach (``(t0, t1,
    recording, label)``) at whose completion the robot aims at its slot, or the
    robot starting to place in the slot the worker is reaching for; the latter
    with ``moving`` false came before onset.
    """
    n = len(goal)
    conflicts = before_onset = 0
    for _, t1, _, label in reaches:
        i1 = int(round(t1 * rate_hz))
        conflicts += bool(i1 < n and goal[i1] == label)
    for e in events:
        if e.kind is EventKind.ROBOT_PHASE and e.phase == RobotPhase.PLACING.value:
            i = min(int(round(e.t * rate_hz)), n - 1)
            if target[i] == e.slot:
                conflicts += 1
                before_onset += not moving[i]
    return conflicts, before_onset


# ---------------------------------------------------------------------- many cells


def cells_for(
    conflicts: list[str], workers: list[str], models: list[str], policies: list[str], seeds: int
) -> list[Cell]:
    """Every combination; the model ``none`` once per conflict model, worker and seed (policy ``fixed``)."""
    cells = []
    for c in conflicts:
        for w in workers:
            for m in models:
                for p in [FIXED] if m == "none" else policies:
                    cells += [Cell(c, w, m, p, seed) for seed in range(seeds)]
    return cells


_WORKER_STATE: dict = {}


def _init_worker(config: str | None, test: str, models_dir: str, train: str | None = None) -> None:
    import torch

    torch.set_num_threads(1)  # one process per core
    cfg = load_config(config)
    _WORKER_STATE.update(
        cfg=cfg,
        test=load(test),
        motions=taught_motions(cfg),
        models_dir=Path(models_dir),
        train=train,
        fitted={},  # the baselines, each fit on the training file when a cell first needs it
    )


def _run_in_worker(cell: Cell, duration: float) -> dict:
    st = _WORKER_STATE
    fitted = st["fitted"]
    if (kind := rule_kind(cell.model)) and kind not in fitted:
        if st["train"] is not None and "train_set" not in st:
            st["train_set"] = load(st["train"])  # once a process, for all its baselines
        fitted.update(fit_baselines([kind], st.get("train_set")))
    return run_cell(
        st["cfg"], st["test"], cell, duration, st["models_dir"], st["motions"], fitted
    ).to_dict()


def _ray_cell(
    config: str | None,
    test: str,
    models_dir: str,
    cell: Cell,
    duration: float,
    train: str | None = None,
) -> dict:
    """One cell as a Ray task; a worker process loads the configuration, data and motions once."""
    if _WORKER_STATE.get("key") != (config, test, models_dir, train):
        _init_worker(config, test, models_dir, train)
        _WORKER_STATE["key"] = (config, test, models_dir, train)
    return _run_in_worker(cell, duration)


def benchmark(
    config: str | None,
    test_path: str,
    cells: list[Cell],
    duration: float,
    out_dir: Path,
    models_dir: Path = MODELS_DIR,
    jobs: int = 1,
    ray: str | None = None,
    train: str | None = None,
) -> list[CellResult]:
    """Run ``cells`` (those not done yet under ``out_dir/cells``); all their results.

    The cells run in ``jobs`` local processes, or as Ray tasks of one CPU each
    with ``ray`` (``"local"`` or a cluster's address, :mod:`hrc_viz.sweep`).
    A baseline's cells fit it on the file ``train``.
    """
    cell_dir = out_dir / "cells"
    cell_dir.mkdir(parents=True, exist_ok=True)
    # a cell is done only if it ran with this duration, test file and configuration
    settings = {
        "duration_s": duration,
        "test": test_path,
        "config": config_fingerprint(config),
        "format": RESULT_FORMAT,  # cells of an older format lack figures: run them again
    }

    def settings_of(cell: Cell) -> dict:  # a baseline's cell is done only if fit on this file
        if not rule_kind(cell.model):
            return settings
        # and a rule's p only if its scale was fit as it is now
        scale = {"scale_fit": SCALE_FIT} if cell.model.endswith(PROBABILITIES) else {}
        return {**settings, "train": train, **scale}

    results: dict[str, CellResult] = {}
    todo = []
    for cell in cells:
        path = cell_dir / f"{cell.name}.json"
        if path.is_file():
            done = json.loads(path.read_text())
            if all(done.get(k) == v for k, v in settings_of(cell).items()):
                results[cell.name] = CellResult.from_dict(done["result"])
                continue
        todo.append(cell)
    # on Ray the sweep shows its own bar of tasks done and running
    bar = tqdm(
        total=len(cells), initial=len(results), desc="cells", unit="cell", disable=ray is not None
    )

    def keep(result: CellResult) -> None:
        results[result.cell.name] = result
        payload = {**settings_of(result.cell), "result": result.to_dict()}
        (cell_dir / f"{result.cell.name}.json").write_text(json.dumps(payload, indent=1) + "\n")
        bar.update(1)

    if todo and ray is not None:
        from hrc_viz.sweep import Task, TaskFailure, run_tasks

        args = (config, test_path, str(models_dir))
        tasks = [Task(cell.name, _ray_cell, (*args, cell, duration, train)) for cell in todo]
        failures = []
        for outcome in run_tasks(tasks, ray, num_cpus=1, desc="cells on Ray").values():
            if isinstance(outcome, TaskFailure):
                failures.append(str(outcome))
            else:
                keep(CellResult.from_dict(outcome))
        if failures:
            raise ValueError(f"{len(failures)} cells failed: {'; '.join(failures)}")
    elif min(jobs, len(todo)) > 1:  # one cell left runs here: a process would only start
        with ProcessPoolExecutor(
            max_workers=min(jobs, len(todo)),
            mp_context=get_context("spawn"),
            initializer=_init_worker,
            initargs=(config, test_path, str(models_dir), train),
        ) as pool:
            futures = [pool.submit(_run_in_worker, cell, duration) for cell in todo]
            for future in as_completed(futures):
                keep(CellResult.from_dict(future.result()))
    elif todo:
        _init_worker(config, test_path, str(models_dir), train)
        for cell in todo:
            keep(CellResult.from_dict(_run_in_worker(cell, duration)))
    bar.close()
    return [results[cell.name] for cell in cells]


def config_fingerprint(config: str | None) -> str:
    """A short hash of the configuration as loaded (the shipped config.yaml with ``config`` laid over it)."""
    import dataclasses
    import hashlib

    text = json.dumps(dataclasses.asdict(load_config(config)), sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def mean_interval(values: list[float]) -> tuple[float, float]:
    """Mean and the half-width of its 95 % confidence interval (Student's t; 0 for one value)."""
    x = np.asarray(values, float)
    if len(x) < 2:
        return float(x.mean()), 0.0
    t = _T95.get(len(x), 1.96 if len(x) > 30 else 2.04)
    return float(x.mean()), float(t * x.std(ddof=1) / math.sqrt(len(x)))


def aggregate(results: list[CellResult]) -> list[dict]:
    """Per (conflict model, worker, model, policy): each figure's mean and 95 % half-width over seeds."""
    groups: dict[tuple, list[CellResult]] = defaultdict(list)
    for r in results:
        groups[r.cell.group].append(r)
    rows = []
    for (conflicts, worker, model, policy), members in groups.items():
        figures = [r.figures() for r in members]
        stats = {k: mean_interval([f[k] for f in figures]) for k in figures[0]}
        rows.append(
            {
                "conflicts": conflicts,
                "worker": worker,
                "model": model,
                "policy": policy,
                "seeds": len(members),
                "duration_s": members[0].duration_s,
                "mean": {k: v[0] for k, v in stats.items()},
                "ci95": {k: v[1] for k, v in stats.items()},
                "sim_per_wall": float(np.mean([r.duration_s / r.wall_s for r in members])),
            }
        )
    return rows


ROWS = (
    ("parts per minute, total", "total_ppm", "{:.2f}"),
    ("parts per minute, robot", "robot_ppm", "{:.2f}"),
    ("parts per minute, worker", "worker_ppm", "{:.2f}"),
    ("slot conflicts per minute", "conflicts_pm", "{:.2f}"),
    ("  of which before onset", "conflicts_before_onset_pm", "{:.2f}"),
    ("blocked parts per minute", "blocked_pm", "{:.2f}"),
    ("time within d_u (s)", "time_below_d_u_s", "{:.1f}"),
    ("min hand-TCP distance (m)", "min_distance_m", "{:.3f}"),
    ("TCP speed within d_u (m/s, max)", "max_speed_within_d_u_m_s", "{:.1e}"),
    ("worker waited for the robot (s)", "worker_wait_s", "{:.1f}"),
    ("DMP switches per robot part", "switches_per_part", "{:.2f}"),
    ("retreats per robot part", "retreats_per_part", "{:.2f}"),
    *((f"robot s/part: {b}", f"part_{b}_s", "{:.2f}") for b in PHASE_BUCKETS),
    ("H-IDLE", "h_idle", "{:.3f}"),
    ("R-IDLE", "r_idle", "{:.3f}"),
    ("C-ACT", "c_act", "{:.3f}"),
    ("F-DEL", "f_del", "{:.3f}"),
)


def _label(row: dict) -> str:
    return row["model"] if row["model"] == "none" else f"{row['model']} / {row['policy']}"


def table(rows: list[dict], test_name: str) -> str:
    """Markdown: one table per conflict model and worker, mean +- 95 % half-width over seeds."""
    out = []
    panels = sorted({(r["conflicts"], r["worker"]) for r in rows}, key=_panel_order)
    for conflicts, worker in panels:
        cols = [r for r in rows if (r["conflicts"], r["worker"]) == (conflicts, worker)]
        out.append(f"**{worker} worker, {conflicts} conflicts** ({cols[0]['seeds']} seeds)\n")
        out.append("| | " + " | ".join(_label(r) for r in cols) + " |")
        out.append("|---|" + "---|" * len(cols))
        for name, key, fmt in ROWS:
            cells = [f"{fmt.format(r['mean'][key])} ± {fmt.format(r['ci95'][key])}" for r in cols]
            out.append(f"| {name} | " + " | ".join(cells) + " |")
        speed = " | ".join(f"{r['sim_per_wall']:.0f}x" for r in cols)
        out.append(f"| simulated / wall time | {speed} |\n")
    duration = rows[0]["duration_s"] if rows else 0.0
    out.append(
        f"{duration:.0f} simulated seconds per cell against the worker replaying {test_name}."
    )
    goal = goal_table(rows)
    if goal:
        out += ["", goal]
    return "\n".join(out)


def _panel_order(panel: tuple[str, str]) -> tuple[int, int]:
    return CONFLICT_MODELS.index(panel[0]), WORKERS.index(panel[1])


def goal_table(rows: list[dict]) -> str:
    """Per model and policy and panel: is each of the issue's criteria met against the fixed plan (``none``)?"""
    by = {(r["conflicts"], r["worker"], r["model"], r["policy"]): r for r in rows}
    lines = []
    for (conflicts, worker, model, policy), r in sorted(by.items()):
        base = by.get((conflicts, worker, "none", FIXED))
        if base is None or model == "none":
            continue
        m, ci, b = r["mean"], r["ci95"], base["mean"]
        checks = {
            "total ppm >= none (interval)": m["total_ppm"] + ci["total_ppm"] >= b["total_ppm"],
            "robot ppm >= none": m["robot_ppm"] >= b["robot_ppm"],
            "conflicts <= none / 4": m["conflicts_pm"] <= b["conflicts_pm"] / 4,
            "within d_u <= none": m["time_below_d_u_s"] <= b["time_below_d_u_s"],
            "TCP still within d_u": m["max_speed_within_d_u_m_s"] <= 1e-6,
        }
        if not lines:
            lines = ["| model / policy | worker | conflicts | " + " | ".join(checks) + " | all |"]
            lines.append("|---|---|---|" + "---|" * (len(checks) + 1))
        marks = ["yes" if ok else "no" for ok in checks.values()]
        verdict = "**yes**" if all(checks.values()) else "no"
        lines.append(
            f"| {model} / {policy} | {worker} | {conflicts} | "
            + " | ".join(marks)
            + f" | {verdict} |"
        )
    return "\n".join(lines)


def _write(image: np.ndarray, text: str, xy: tuple[int, int], scale: float) -> None:
    import cv2

    cv2.putText(image, text, xy, cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), 1, cv2.LINE_AA)


GREY = (60, 60, 60)
MARKERS = {
    "none": "circle",
    "lstm": "circle",
    "oracle": "square",
    "transformer": "triangle",
    "pf": "diamond",
    "lstm-people": "down",
    # the baselines: open shapes, and a cross and a plus
    "nearest-neighbour": "open-circle",
    "class-mean": "open-square",
    "end-point": "open-triangle",
    "end-point-start": "open-down",
    "heading": "open-diamond",
    "minimum-jerk": "cross",
    "minimum-jerk-start": "plus",
}
# +p: the rule's marker with a dot in it (a ring round the cross and the plus)
MARKERS.update({f"{k}{PROBABILITIES}": f"{MARKERS[k]}-dot" for k in BASELINES})


def _marker(image: np.ndarray, at: tuple[int, int], shape: str, colour) -> None:
    """A filled marker of about 12 px at ``at``: circle, square, triangle, down (a triangle
    pointing down) or diamond; ``open-`` before one of them draws its outline only; cross
    (an x) or plus; ``-dot`` after any of them adds a dot in its middle (a ring round a
    cross or a plus, where a dot would vanish in the arms)."""
    import cv2

    x, y = at
    if shape.endswith("-dot"):
        shape = shape.removesuffix("-dot")
        _marker(image, at, shape, colour)
        if shape in ("cross", "plus"):
            cv2.circle(image, (x, y), 9, colour, 1, cv2.LINE_AA)
        else:
            cv2.circle(image, (x, y), 2, colour, -1, cv2.LINE_AA)
        return
    if shape in ("cross", "plus"):
        arms = {
            "cross": [((-6, -6), (6, 6)), ((-6, 6), (6, -6))],
            "plus": [((-7, 0), (7, 0)), ((0, -7), (0, 7))],
        }[shape]
        for (ax, ay), (bx, by) in arms:
            cv2.line(image, (x + ax, y + ay), (x + bx, y + by), colour, 2, cv2.LINE_AA)
        return
    filled = not shape.startswith("open-")
    shape = shape.removeprefix("open-")
    if shape == "circle":
        cv2.circle(image, (x, y), 6, colour, -1 if filled else 2, cv2.LINE_AA)
        return
    corners = {
        "square": [(-5, -5), (5, -5), (5, 5), (-5, 5)],
        "triangle": [(0, -7), (7, 5), (-7, 5)],
        "down": [(0, 7), (7, -5), (-7, -5)],
        "diamond": [(0, -7), (7, 0), (0, 7), (-7, 0)],
    }[shape]
    points = np.array([(x + dx, y + dy) for dx, dy in corners], np.int32)
    if filled:
        cv2.fillPoly(image, [points], colour, cv2.LINE_AA)
    else:
        cv2.polylines(image, [points], True, colour, 2, cv2.LINE_AA)


def plot(rows: list[dict], path: Path) -> None:
    """Parts per minute against slot conflicts per minute, one panel per conflict model and worker."""
    import cv2

    panels = sorted({(r["conflicts"], r["worker"]) for r in rows}, key=_panel_order)
    from hrc_viz.data.plot import class_colour

    # colour: the slot policy, in the project's plot colours (BGR for OpenCV); shape: the model; the
    # fixed plan a dark grey circle
    policies = [p for p in POLICIES if any(r["policy"] == p for r in rows)]
    colour = {p: tuple(class_colour(i)[::-1]) for i, p in enumerate(policies)}
    colour[FIXED] = GREY
    models = [m for m in MODELS if m != "none" and any(r["model"] == m for r in rows)]
    legend = [(f"policy: {p}", colour[p], "circle") for p in policies]
    legend += [(f"model: {m}", GREY, MARKERS[m]) for m in models]
    if any(r["model"] == "none" for r in rows):
        legend.append(("none (the fixed plan)", GREY, "circle"))
    w, h, margin = 520, 380, 60
    cols = 2
    n_rows = max(1, math.ceil(len(panels) / cols))
    legend_h = 24 * math.ceil(len(legend) / 3) + 16
    image = np.full((legend_h + n_rows * h, cols * w, 3), 255, np.uint8)
    x_max = max((r["mean"]["conflicts_pm"] + r["ci95"]["conflicts_pm"] for r in rows), default=1.0)
    y_vals = [r["mean"]["total_ppm"] for r in rows]
    y_lo = min(v - r["ci95"]["total_ppm"] for v, r in zip(y_vals, rows)) if rows else 0.0
    y_hi = max(v + r["ci95"]["total_ppm"] for v, r in zip(y_vals, rows)) if rows else 1.0
    y_lo, y_hi = math.floor(y_lo * 2) / 2 - 0.5, math.ceil(y_hi * 2) / 2 + 0.5
    x_max = max(0.5, math.ceil(x_max * 2) / 2)
    for k, (conflicts, worker) in enumerate(panels):
        ox, oy = (k % cols) * w, legend_h + (k // cols) * h
        x0, y0, x1, y1 = ox + margin, oy + h - margin + 10, ox + w - 20, oy + 30

        def px(x: float, y: float, x0=x0, y0=y0, x1=x1, y1=y1) -> tuple[int, int]:
            u = x0 + (x1 - x0) * x / x_max
            v = y0 - (y0 - y1) * (y - y_lo) / (y_hi - y_lo)
            return int(round(u)), int(round(v))

        cv2.rectangle(image, (x0, y1), (x1, y0), (0, 0, 0), 1)
        for i in range(5):
            xv, yv = x_max * i / 4, y_lo + (y_hi - y_lo) * i / 4
            _write(image, f"{xv:.1f}", (px(xv, y_lo)[0] - 12, y0 + 18), 0.4)
            _write(image, f"{yv:.1f}", (x0 - 42, px(0, yv)[1] + 4), 0.4)
        _write(image, f"{worker} worker, {conflicts} conflicts", (x0 + 40, oy + 20), 0.5)
        _write(image, "slot conflicts per minute", (x0 + 120, y0 + 38), 0.45)
        _write(image, "parts/min", (ox + 4, y1 - 8), 0.45)
        for r in rows:
            if (r["conflicts"], r["worker"]) != (conflicts, worker):
                continue
            c = colour[r["policy"]] if r["model"] != "none" else GREY
            mx, my = r["mean"]["conflicts_pm"], r["mean"]["total_ppm"]
            ex, ey = r["ci95"]["conflicts_pm"], r["ci95"]["total_ppm"]
            cv2.line(image, px(max(0.0, mx - ex), my), px(mx + ex, my), c, 1, cv2.LINE_AA)
            cv2.line(image, px(mx, my - ey), px(mx, my + ey), c, 1, cv2.LINE_AA)
            _marker(image, px(mx, my), MARKERS.get(r["model"], "circle"), c)
    for i, (label, c, shape) in enumerate(legend):
        x, y = 20 + (i % 3) * 340, 20 + 24 * (i // 3)
        _marker(image, (x, y - 4), shape, c)
        _write(image, label, (x + 12, y), 0.5)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), image)


def write(results: list[CellResult], out_dir: Path, test_name: str) -> str:
    """``collaboration.md`` (tables and the goal check), ``.json`` (cells and aggregates), ``.png``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = aggregate(results)
    text = table(rows, test_name)
    (out_dir / "collaboration.md").write_text(text + "\n")
    payload = {"test": test_name, "groups": rows, "cells": [r.to_dict() for r in results]}
    (out_dir / "collaboration.json").write_text(json.dumps(payload, indent=1) + "\n")
    plot(rows, out_dir / "collaboration.png")
    return text


def _training_file(path: str, test: Dataset, slots: list[str]) -> Dataset:
    """The recordings at ``path`` that the benchmark's baselines are fit on, or a clear error:
    they must have the test file's rate (the rules look ``HORIZON`` s ahead in samples) and
    the workcell's slots in its order."""
    try:
        train = load(path)
    except DatasetError as exc:
        if "not found" in str(exc):
            hint = "make it with: python -m hrc_viz.data generate --out data --seed 0"
            raise DatasetError(f"{exc} (--train, for the baselines); {hint}") from exc
        raise
    if problem := rate_problem(train.rate_hz, test.rate_hz, path):
        raise ValueError(f"{problem}; the baselines are fit on --train {path}")
    if problem := slot_order_problem(train.class_names, slots, path, True):
        raise ValueError(problem)
    return train


def main(argv: list[str] | None = None) -> int:
    """``python -m hrc_viz.supervisor benchmark [--models ...] [--policies ...] [--workers ...] [--seeds N] ...``."""
    parser = argparse.ArgumentParser(
        prog="python -m hrc_viz.supervisor", description="the headless supervisor"
    )
    parser.add_argument("--config", metavar="FILE", help="YAML laid over the shipped config.yaml")
    sub = parser.add_subparsers(dest="command", required=True)
    bm = sub.add_parser(
        "benchmark", help="collaboration benchmark: safety and fluency per model, policy and worker"
    )
    bm.add_argument(
        "--test",
        default="data/split_1/test.npz",
        metavar="FILE",
        help="the worker's recordings (default: split 1's test set from python -m hrc_viz.data generate)",
    )
    bm.add_argument("--duration", type=float, default=300.0, help="simulated s per cell (300)")
    bm.add_argument(
        "--models",
        nargs="+",
        choices=MODELS,
        default=["none", "lstm", "oracle"],
        help="intention models: none, the shipped networks, the baselines (fit on --train; "
        "with +p, end-point+p, with probabilities), the oracle (default: none lstm oracle)",
    )
    bm.add_argument(
        "--train",
        default="data/split_1/train.npz",
        metavar="FILE",
        help="the recordings a baseline among --models is fit on (default: split 1's training "
        "set, on which the shipped networks were trained)",
    )
    bm.add_argument("--policies", nargs="+", choices=tuple(POLICIES), default=list(POLICIES))
    bm.add_argument("--workers", nargs="+", choices=WORKERS, default=list(WORKERS))
    bm.add_argument(
        "--conflicts", nargs="+", choices=CONFLICT_MODELS, default=list(CONFLICT_MODELS)
    )
    bm.add_argument("--seeds", type=int, default=5, help="seeds per cell (default 5)")
    bm.add_argument(
        "--jobs", type=int, default=os.cpu_count() or 1, help="processes (default: cores)"
    )
    bm.add_argument(
        "--ray",
        nargs="?",
        const=LOCAL,
        metavar="ADDRESS",
        help="run the cells as Ray tasks (one CPU each): a local Ray, or the cluster at ADDRESS",
    )
    bm.add_argument(
        "--models-dir", default=str(MODELS_DIR), metavar="DIR", help="the shipped NAME.pt"
    )
    bm.add_argument("--out", default="runs/collaboration", metavar="DIR")
    args = parser.parse_args(argv)
    if not args.duration > 0:
        parser.error(f"--duration must be > 0 s, got {args.duration}")
    if args.seeds < 1 or args.jobs < 1:
        parser.error("--seeds and --jobs must be >= 1")

    def command() -> None:
        cfg = load_config(args.config)
        try:
            test = load(args.test)
        except DatasetError as exc:
            if "not found" in str(exc):
                hint = "make it with: python -m hrc_viz.data generate --out data --seed 0"
                raise DatasetError(f"{exc}; {hint}") from exc
            raise
        if test.n_classes != len(cfg.workcell.slots):
            raise ValueError(
                f"{args.test} has {test.n_classes} classes but the workcell has "
                f"{len(cfg.workcell.slots)} slots"
            )
        from hrc_viz.intent.checkpoint import read
        from hrc_viz.intent.streaming import (
            baseline_frame_problem,
            baseline_note,
            file_start_note,
            frame_problem,
        )
        from hrc_viz.workcell import Workcell

        slots = [slot.name for slot in cfg.workcell.slots]  # the worker's labels are its slots
        if problem := slot_order_problem(test.class_names, slots, args.test):
            raise ValueError(problem)
        if note := slot_names_note(test.class_names, slots, args.test):
            print(note)
        from hrc_viz.data.cell_frame import hand_frame_problem

        if problem := hand_frame_problem(test, Workcell.from_config(cfg.workcell), args.test):
            raise ValueError(problem)
        train = None
        if any(rule_kind(m) for m in args.models):
            train = _training_file(args.train, test, slots)
        fitted = fit_baselines(args.models, train)
        for kind, baseline in fitted.items():
            if problem := baseline_frame_problem(baseline, Workcell.from_config(cfg.workcell)):
                raise ValueError(f"{kind} fit on {args.train}: {problem}")
        if sure := [m for m in dict.fromkeys(args.models) if m in BASELINES]:
            print(baseline_note(*sure))
        for model in args.models:  # a missing or unfit model file is refused before any cell runs
            predictor = intent_model(model, None, test.n_classes, Path(args.models_dir), fitted)
            if model in ALL:  # a network: did it learn from reaches like those the cell gives?
                path = model_file(model, Path(args.models_dir))
                if problem := rate_problem(predictor.rate_hz, test.rate_hz, str(path)):
                    raise ValueError(f"{problem}; {args.test} is the hand here")
                if problem := frame_problem(
                    predictor.normalizer, Workcell.from_config(cfg.workcell)
                ):
                    raise ValueError(f"{path}: {problem}")
                names = read(path)["class_names"]
                if problem := slot_order_problem(names, slots, str(path), True):
                    raise ValueError(problem)
                for note in (
                    file_start_note(path, cfg.onset.rest_lookback),
                    slot_names_note(names, slots, str(path)),
                ):
                    if note:
                        print(note)
        cells = cells_for(args.conflicts, args.workers, args.models, args.policies, args.seeds)
        results = benchmark(
            args.config,
            args.test,
            cells,
            args.duration,
            Path(args.out),
            Path(args.models_dir),
            args.jobs,
            ray_address(args.ray),
            args.train if fitted else None,
        )
        print(write(results, Path(args.out), args.test))
        print(f"wrote {args.out}/collaboration.md, collaboration.json and collaboration.png")

    return run_command(command, ValueError)  # ConfigError, DatasetError, a refused model file
