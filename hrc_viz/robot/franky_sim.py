"""franky-sim as its own process on a loopback address: what ``make sim``, the tests and the bench start.

franky-sim (MuJoCo) serves the libfranka protocol on ports 1337 and 1338 of
a loopback address.  The ports are fixed (libfranka connects to 1337), so
two simulators differ by address: :func:`free_loopback_host` finds a
127.x.y.z where port 1337 is free.  The simulator must be its own process
(inside the client's process the client's Python work slows it and breaks
the connection), and it ignores SIGINT: :meth:`SimProcess.stop` sends
SIGTERM, then SIGKILL.
"""

from __future__ import annotations

import os
import random
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hrc_viz.robot.franky import FCI_PORT, RobotError


def free_loopback_host(rng: random.Random | None = None) -> str:
    """A 127.x.y.z address (not 127.0.0.1) where nothing listens on the FCI port."""
    rng = rng or random.Random()
    for _ in range(100):
        host = f"127.{rng.randrange(1, 255)}.{rng.randrange(0, 256)}.{rng.randrange(1, 255)}"
        with socket.socket() as s:
            try:
                s.bind((host, FCI_PORT))
            except OSError:
                continue
        return host
    raise RobotError("no free loopback address for franky-sim")


def franky_sim_command() -> list[str]:
    """The franky-sim entry point of this Python's environment, MuJoCo backend."""
    exe = Path(sys.executable).parent / "franky-sim"
    if not exe.is_file():
        found = shutil.which("franky-sim")
        if found is None:
            raise RobotError(
                "franky-sim is not installed: pip install -e '.[franky]' (make test installs it)"
            )
        exe = Path(found)
    return [str(exe), "-s", "mujoco"]


SIM_NICE = -10  # franky-sim's niceness where the user may raise it (root, or a nice limit)


def _raise_priority(pid: int) -> None:
    """Give the simulator a larger share of the CPU than ordinary processes, where allowed.

    The simulator stands in for a robot's own real-time controller: starved by
    a busy process beside it, its arm lags its targets (a replay's measured TCP
    12 mm from the DMP with one CPU-bound process on this 2-core machine,
    against 5-6 mm alone).  Set at once after the start, before it starts its
    threads, which inherit it.  Where lowering the niceness is not allowed it
    runs as it is.
    """
    try:
        os.setpriority(os.PRIO_PROCESS, pid, SIM_NICE)
    except OSError:  # PermissionError among them
        pass


class SimProcess:
    """A running franky-sim at ``host``; a context manager that always stops it."""

    READY = "Connect to the server using"  # what franky-sim prints once it serves

    def __init__(self, host: str | None = None, log: Path | None = None, timeout: float = 60.0):
        self.host = host or free_loopback_host()
        if log is None:
            handle, name = tempfile.mkstemp(prefix="franky-sim-", suffix=".log")
            os.close(handle)
            log = Path(name)
        self.log_path = Path(log)
        with open(self.log_path, "w") as out:
            self.process = subprocess.Popen(
                [*franky_sim_command(), "--hostname", self.host],
                stdout=out,
                stderr=subprocess.STDOUT,
                start_new_session=True,  # a Ctrl+C in the terminal is the caller's to handle
            )
        _raise_priority(self.process.pid)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RobotError(
                    f"franky-sim exited with status {self.process.returncode} before serving "
                    f"{self.host}: {self.log_path.read_text()[-500:]}"
                )
            if self.READY in self.log_path.read_text():
                return
            time.sleep(0.1)
        self.stop()
        raise RobotError(f"franky-sim did not serve {self.host} within {timeout:.0f} s")

    def kill(self) -> None:
        """SIGKILL at once: a robot that vanishes mid-motion."""
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()

    def stop(self) -> None:
        if self.process.poll() is None:
            self.process.terminate()  # it ignores SIGINT
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.kill()

    def __enter__(self) -> SimProcess:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def main(argv: list[str] | None = None) -> int:
    """``python -m hrc_viz.robot.franky_sim [--host 127.0.0.1]`` (``make sim``): serve until Ctrl+C."""
    import argparse

    parser = argparse.ArgumentParser(
        prog="python -m hrc_viz.robot.franky_sim", description=main.__doc__
    )
    parser.add_argument("--host", default="127.0.0.1", help="loopback address to serve on")
    args = parser.parse_args(argv)
    try:
        sim = SimProcess(args.host)
    except RobotError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(
        f"franky-sim (MuJoCo FR3) serves {sim.host}; log: {sim.log_path}\n"
        f"in another terminal: .venv/bin/python app.py --robot franky://{sim.host}\n"
        "Ctrl+C stops it",
        flush=True,
    )
    try:
        sim.process.wait()
    except KeyboardInterrupt:
        pass
    finally:
        sim.stop()
    return 0 if sim.process.returncode in (0, -15) else 1


if __name__ == "__main__":
    raise SystemExit(main())
