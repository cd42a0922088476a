"""Shared test fixtures: a small data protocol config (fast), built on the shipped config.yaml,
a spy on what training feeds its steps and its validation, and a command line run in this
process (``run_cli``).

Two plugins of the suite's own are loaded here: ``ci_rules`` (a skip fails under CI)
and ``watchdog`` (a test that hangs ends the run with every thread's stack, instead of
holding CI until its own limit).
"""

from __future__ import annotations

import contextlib
import functools
import importlib
import importlib.util
import io
import random
import subprocess
import sys
import traceback
from pathlib import Path

import numpy as np
import pytest
import yaml

from hrc_viz.config import DEFAULT_PATH, from_dict, merge

pytest_plugins = ["ci_rules", "watchdog"]

SMALL = {
    "synthetic": {"n_recordings": 40},
    "splits": {"n_splits": 3, "val_recordings": 8, "test_recordings": 8},
    "augment": {"train": 60, "val": 20, "test": 20},
}


ROOT = Path(__file__).resolve().parent.parent


@functools.cache
def _script(name: str):
    """The repository's script ``name`` (``app.py``) as a module, its ``__main__`` block not run."""
    spec = importlib.util.spec_from_file_location(Path(name).stem, ROOT / name)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def run_cli(command: str, *args: str) -> subprocess.CompletedProcess:
    """What ``python -m COMMAND ARGS`` (or ``python COMMAND ARGS`` for a script, ``app.py``), run
    in the repository's root, prints and exits with, run in this process: the command's own
    ``main(args)``, its standard output and error captured, its status what ``main`` returns or
    exits with, and for any other exception its traceback on standard error and status 1, as the
    interpreter gives.

    A process of its own would spend 2-3 s importing torch again for each command, most of a
    test's time where it checks what a command says and does.  The tests that run a command as a
    user does, in a process of its own, use ``subprocess`` themselves.  What a command sets for
    the whole process (torch's threads, the random generators of torch, numpy and Python) is put
    back afterwards, so that no later test sees it.
    """
    import torch

    if command.endswith(".py"):
        main, argv0, line = _script(command).main, command, [command]
    else:
        main = importlib.import_module(f"{command}.__main__").main
        argv0, line = str(ROOT / command.replace(".", "/") / "__main__.py"), ["-m", command]
    out, err = io.StringIO(), io.StringIO()
    threads = torch.get_num_threads()
    rngs = torch.random.get_rng_state(), np.random.get_state(), random.getstate()
    argv, sys.argv = sys.argv, [argv0, *args]
    captured = contextlib.redirect_stdout(out), contextlib.redirect_stderr(err)
    try:
        with contextlib.chdir(ROOT), captured[0], captured[1]:
            try:
                status = main(list(args))
            except SystemExit as exc:  # argparse's errors, a command's own exit
                status = exc.code
            except Exception:
                traceback.print_exc()
                status = 1
    finally:
        sys.argv = argv
        torch.set_num_threads(threads)
        torch.random.set_rng_state(rngs[0])
        np.random.set_state(rngs[1])
        random.setstate(rngs[2])
    if status is None:
        status = 0
    elif not isinstance(status, int):  # SystemExit("text"): the text on stderr, status 1
        print(status, file=err)
        status = 1
    return subprocess.CompletedProcess(
        [sys.executable, *line, *args], status, out.getvalue(), err.getvalue()
    )


START_NOTE = "reaches begin with the hand already moving"  # data.trim.start_note


def notes_besides_start(stdout: str) -> list[str]:
    """The notes a command printed, less the one that says a file's reaches begin in mid-motion:
    the tests' toy reaches at a constant speed do, and get it."""
    return [line for line in stdout.splitlines() if "note:" in line and START_NOTE not in line]


@pytest.fixture(scope="session")
def small_cfg():
    """The shipped config with a small recording set and small splits."""
    return from_dict(merge(yaml.safe_load(DEFAULT_PATH.read_text()), SMALL))


@pytest.fixture
def training_spy(monkeypatch):
    """``(seen, checked)``: per training step and per validation, the input tensors (cloned) that
    ``hrc_viz.intent.training`` passed to ``batch_loss`` and ``validate``; both still run."""
    from hrc_viz.intent import training

    seen, checked = [], []
    real_loss, real_validate = training.batch_loss, training.validate

    def loss(model, cfg, xs, *rest):
        seen.append([x.clone() for x in xs])
        return real_loss(model, cfg, xs, *rest)

    def validate(model, cfg, xs, *rest):
        checked.append([x.clone() for x in xs])
        return real_validate(model, cfg, xs, *rest)

    monkeypatch.setattr(training, "batch_loss", loss)
    monkeypatch.setattr(training, "validate", validate)
    return seen, checked


@pytest.fixture
def streamed_against_batch():
    """``(gap, stream, ref)`` for ``(model, ckpt, traj)``: the largest difference between what
    streaming ``traj`` (its first sample missing) gives after each later sample and the batch
    outputs ``ref`` of the same prefixes; the stream."""
    import numpy as np
    import torch

    from hrc_viz.intent.prefixes import prefix_logits
    from hrc_viz.intent.streaming import StreamingPredictor

    def run(model, ckpt, traj):
        x = torch.from_numpy(ckpt["normalizer"].prepare(traj)[0])
        stream = StreamingPredictor(model, ckpt["model_config"], ckpt["normalizer"])
        stream.update(traj[0])
        with torch.no_grad():
            ref = torch.softmax(
                prefix_logits(model, [x], [(0, n) for n in range(1, len(x) + 1)]), 1
            ).numpy()
        got = np.array([stream.update(c) for c in traj[1:]])
        return float(np.abs(got - ref).max()), stream, ref

    return run
