"""CLI: ``python -m hrc_viz.bench [--json OUT.json] [--only NAME ...]``."""

from __future__ import annotations

import argparse
import json
import os
import sys

import torch

from hrc_viz.bench import BENCHES, Row
from hrc_viz.bench import dmp as _dmp  # noqa: F401  (registers its rows)
from hrc_viz.bench import franky as _franky  # noqa: F401
from hrc_viz.bench import intent as _intent  # noqa: F401
from hrc_viz.bench import robot as _robot  # noqa: F401
from hrc_viz.bench import supervisor as _supervisor  # noqa: F401
from hrc_viz.cli import run_command


def _pin_one_core() -> str:
    if hasattr(os, "sched_setaffinity"):
        cpu = min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpu})
        # torch sized its thread pool from the affinity at import (before the pinning); two threads on
        # one core spin against each other in every parallel region (measured: the supervisor with the
        # LSTM ran 10x slower), so one thread, as a process started pinned (taskset) would have.
        torch.set_num_threads(1)
        return f"pinned to CPU {cpu}, 1 torch thread"
    return "not pinned (no sched_setaffinity)"


def _table(rows: list[Row]) -> str:
    lines = ["| name | value | unit | target | baseline | ratio |", "|---|---|---|---|---|---|"]
    for r in rows:
        base = "" if r.baseline is None else f"{r.baseline:.4g}"
        ratio = "" if r.ratio is None else f"{r.ratio:.2f}x"
        lines.append(
            f"| {r.name} | {r.value:.4g} | {r.unit} | {r.target or ''} | {base} | {ratio} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hrc_viz.bench", description=__doc__)
    parser.add_argument("--json", metavar="OUT", help="write the rows as a JSON list")
    parser.add_argument(
        "--only",
        metavar="NAME",
        action="append",
        choices=sorted(BENCHES),
        help="run only this group",
    )
    args = parser.parse_args(argv)
    print(f"hrc_viz.bench: {_pin_one_core()}; median of repeated runs", file=sys.stderr)
    rows: list[Row] = []
    for name in args.only or list(BENCHES):
        print(f"  running {name} ...", file=sys.stderr)
        rows.extend(BENCHES[name]())
    print(_table(rows))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump([r.as_dict() for r in rows], fh, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(run_command(main))  # `bench | head` ends quietly
