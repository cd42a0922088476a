"""Sweeps of independent tasks (protocol splits, benchmark cells), in this process or as Ray tasks.

``run_tasks`` runs named tasks ``fn(*args)``.  Without Ray they run one
after the other, here; with ``ray`` set (``"local"`` for a Ray started on
this machine, or a cluster's address such as ``ray://head:10001`` or
``auto``; the ``RAY_ADDRESS`` variable is used when the option names no
address) each runs as a Ray task that declares the CPUs (and GPUs) it needs.
The results are the same either way.  A task that fails does not stop the
others: its error comes back as a :class:`TaskFailure` naming the task.
A progress bar shows tasks done and running.

Ray is an extra (``pip install -e '.[ray]'``; ``make test`` installs it).
"""

from __future__ import annotations

import os
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

LOCAL = "local"


@dataclass(frozen=True)
class Task:
    name: str  # says what it is, e.g. "split 2 / lstm"
    fn: Callable
    args: tuple


@dataclass(frozen=True)
class TaskFailure:
    name: str
    error: str  # the exception's type and message
    detail: str  # its traceback

    def __str__(self) -> str:
        return f"{self.name}: {self.error}"


def _call(fn: Callable, args: tuple):
    try:
        return fn(*args)
    except Exception as exc:  # reported with the task's name; the sweep goes on
        return TaskFailure("", f"{type(exc).__name__}: {exc}", traceback.format_exc())


def _named(result, name: str):
    if isinstance(result, TaskFailure):
        return TaskFailure(name, result.error, result.detail)
    return result


def ray_address(option: str | None) -> str | None:
    """What ``--ray`` asks for: ``None`` (no Ray), ``"local"``, or an address (``RAY_ADDRESS`` if set)."""
    if option is None:
        return None
    if option == LOCAL and os.environ.get("RAY_ADDRESS"):
        return os.environ["RAY_ADDRESS"]
    return option


def run_tasks(
    tasks: Sequence[Task],
    ray: str | None = None,
    num_cpus: float = 1,
    num_gpus: float = 0,
    desc: str = "tasks",
    local_cpus: int | None = None,
) -> dict[str, object]:
    """Run ``tasks``; their results (or :class:`TaskFailure`) by task name, in the tasks' order."""
    if not tasks:  # all done in an earlier run: no empty progress bar, no Ray started for nothing
        return {}
    if ray is None:
        results = {}
        for task in tqdm(tasks, desc=desc, unit="task"):
            results[task.name] = _named(_call(task.fn, task.args), task.name)
        return results
    if ray != LOCAL:
        _send_token_if_any()  # before Ray is imported: it reads RAY_AUTH_MODE then
    try:
        import ray as ray_api
    except ImportError as exc:
        raise ValueError("--ray needs the ray extra: pip install -e '.[ray]'") from exc
    started_here = not ray_api.is_initialized()
    if started_here:
        options = {"include_dashboard": False, "log_to_driver": False}
        if ray == LOCAL:
            # A new Ray of this process's own, on loopback: "local" keeps ray.init from
            # joining (or, where that cluster has gone, waiting minutes for) the last
            # cluster that `ray start` ran on this machine.
            ray_api.init(
                address="local", num_cpus=local_cpus, _node_ip_address="127.0.0.1", **options
            )
        else:
            _connect(ray_api, ray, options)
    try:
        remote = ray_api.remote(num_cpus=num_cpus, num_gpus=num_gpus)(_call)
        pending = {remote.remote(task.fn, task.args): task.name for task in tasks}
        results: dict[str, object] = {}
        with tqdm(total=len(tasks), desc=desc, unit="task") as bar:
            while pending:
                done, _ = ray_api.wait(list(pending), num_returns=1)
                for ref in done:
                    name = pending.pop(ref)
                    try:
                        results[name] = _named(ray_api.get(ref), name)
                    except Exception as exc:  # the worker itself died
                        results[name] = TaskFailure(name, f"{type(exc).__name__}: {exc}", "")
                    bar.update(1)
                    bar.set_postfix(
                        running=min(len(pending), int(_cluster_cpus(ray_api) / num_cpus))
                    )
        return {task.name: results[task.name] for task in tasks}
    finally:
        if started_here:
            ray_api.shutdown()


def _connect(ray_api, address: str, options: dict) -> None:
    """``ray.init`` at a cluster's address, failing fast and clearly where it cannot be reached.

    Ray itself retries an unreachable address for minutes, and since 2.59 a
    cluster started by ``ray start`` on the same machine asks for the token
    that ``ray start`` wrote to ``~/.ray/auth_token``, which a driver given an
    explicit address does not send unless ``RAY_AUTH_MODE=token``: where a
    token is at hand and no mode is set, :func:`run_tasks` sends it (a cluster
    without authentication ignores it).
    """
    hostport = _host_port(address)
    if hostport is not None:
        import socket

        try:
            socket.create_connection(hostport, timeout=3.0).close()
        except OSError as exc:
            raise ValueError(
                f"cannot reach the Ray cluster at {address} ({exc.strerror or exc}): start it there "
                "with `ray start --head` and give its address as HOST:PORT (README: Sweeps on Ray)"
            ) from None
    try:
        ray_api.init(address=address, **options)
    except (ConnectionError, RuntimeError) as exc:
        raise ValueError(
            f"cannot connect to the Ray cluster at {address}: {exc}; where the cluster uses token "
            "authentication, this machine needs its token (RAY_AUTH_TOKEN or ~/.ray/auth_token)"
        ) from None


def _send_token_if_any() -> None:
    """``RAY_AUTH_MODE=token`` where a token is at hand and no mode is set (see :func:`_connect`)."""
    token = Path(os.environ.get("RAY_AUTH_TOKEN_PATH", Path.home() / ".ray" / "auth_token"))
    if "RAY_AUTH_MODE" not in os.environ and (os.environ.get("RAY_AUTH_TOKEN") or token.is_file()):
        os.environ["RAY_AUTH_MODE"] = "token"


def _host_port(address: str) -> tuple[str, int] | None:
    """``(host, port)`` of ``HOST:PORT`` or ``ray://HOST:PORT``; ``None`` for ``auto`` and the like."""
    rest = address.removeprefix("ray://")
    host, sep, port = rest.rpartition(":")
    if not sep or not port.isdigit():
        return None
    return host.strip("[]"), int(port)


def _cluster_cpus(ray_api) -> float:
    return float(ray_api.cluster_resources().get("CPU", 1.0))
