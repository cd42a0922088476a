"""Hand sources behind one interface: ``read(t)`` gives the hand's world position at time ``t``, or ``None`` if missing.

* :class:`WorkerReplay` replays recorded reaches at their own rate as a
  worker's day: reach (a recording) -> rest at the slot -> back to the start
  area -> the next recording.  Which recording comes next is asked from a
  callback, so the benchmark's worker can pick a free slot; a NaN sample of a
  recording (a lost detection) is read as missing.
* :class:`VirtualHand` is set from outside (the UI's gizmo, a thread) or
  follows a scripted path; ``hide()`` makes it missing.
* The camera (``hrc_viz.perception``) implements the same interface.

A source also tells what only a simulation knows, for the oracle policy and
the benchmark's bookkeeping: ``target`` (the slot the worker is reaching for
or placing in, else ``None``) and ``busy`` (``False`` while the worker waits
for a free slot).
"""

from __future__ import annotations

import threading
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from hrc_viz.config import Config, WorkerConfig
from hrc_viz.data import Dataset
from hrc_viz.safety import minimum_jerk


class HandSource(ABC):
    """Timestamped hand positions in the world frame (m), sampled at ``rate_hz``."""

    rate_hz: float
    target: int | None = None
    busy: bool = True
    live: bool = False  # True: read waits for the world (a camera's next frame), t is not used
    # Samples a live camera dropped just before the one ``read`` last gave (frames that came
    # while the tracker was busy): the loops tick them first, as samples not seen.
    missed: int = 0
    # Of those, the ones the camera itself did not make (it ran below its rate: a long
    # exposure), where its frame numbers say so; the others were made and not read.
    unmade: int = 0

    @abstractmethod
    def read(self, t: float) -> np.ndarray | None:
        """The hand position (3,) m at time ``t`` s (non-decreasing between calls), or ``None`` if not seen."""

    def finished(self, t: float) -> bool:
        """Whether the source has nothing more to give after ``t`` (a live source never finishes)."""
        return False

    def resume(self) -> None:
        """The loop reads again after not reading (paused, stepped, another source): a live
        source forgets the time in between, which is not frames dropped (``missed``)."""
        return None  # a replay or a virtual hand keeps no time of its own


@dataclass(frozen=True)
class _Piece:
    """A stretch of the worker's timeline: samples (n, 3) (NaN = missing), what the worker is doing."""

    positions: np.ndarray
    kind: str  # reach | place | return | approach | wait
    target: int | None
    reach: int | None = None  # its entry in WorkerReplay.reaches


class WorkerReplay(HandSource):
    """Recorded reaches strung into a continuous worker at the recordings' rate.

    The worker starts at the centre of ``cfg``'s start area and moves as
    ``cfg.supervisor.worker`` says.  ``next_reach()`` returns the dataset
    index of the next reach, or ``None``: the worker then waits in the start
    area (not ``busy``) and asks again at the next sample; :meth:`from_order` ends the replay instead after the last
    index.  Between reaches the worker rests ``place_time`` at the slot,
    returns to the start area's centre in ``return_time`` (minimum jerk,
    lifted 5 cm) and moves to the next recording's first sample in
    ``approach_time``, so that motion onset is re-armed before each reach.

    ``hold``, if set, is asked at every sample of a reach with the reach's
    slot: while it says True the worker stands still where the hand is (not
    ``busy``) and the rest of the timeline waits; ``held_time`` adds up those
    waits, and ``reaches`` holds each reach's real start and end.  A worker
    held for ``patience`` s in one reach stops asking and reaches on, as a
    person would: otherwise a robot that creeps towards the hand's slot at
    the speed scaling's crawl and a worker who waits for it to leave would
    both wait for good.
    """

    LIFT = 0.05  # m, of the return path at mid-way

    def __init__(
        self,
        dataset: Dataset,
        next_reach: Callable[[], int | None],
        cfg: Config,
        end_when_exhausted: bool = False,
    ) -> None:
        if len(dataset) == 0:
            raise ValueError("WorkerReplay needs a dataset with at least one trajectory")
        self.dataset = dataset
        self.rate_hz = float(dataset.rate_hz)
        self.next_reach = next_reach
        self.start_centre = np.array(cfg.workcell.start_area.center, float)
        self.worker: WorkerConfig = cfg.supervisor.worker
        self.end_when_exhausted = end_when_exhausted
        self._pieces: list[_Piece] = []
        self._piece_start = 0  # sample index of the first sample of self._pieces[0]
        self._end = 0  # sample index just after the timeline built so far
        self._position = self.start_centre.copy()  # where the timeline built so far ends
        self._ended = False
        # (t_start, t_end, dataset index, label) of each reach so far
        self.reaches: list[tuple[float, float, int, int]] = []
        self.target, self.busy = None, True
        # hold(slot) -> True: the worker stops mid-reach (e.g. the robot is at that slot) and waits
        self.hold: Callable[[int], bool] | None = None
        self.held_time = 0.0  # s the worker has stood still so
        self._held = 0  # samples the timeline is behind the clock
        self._patience = max(1, int(round(self.worker.patience * self.rate_hz)))  # samples
        self._held_in: tuple[int, int] | None = None  # (reach, samples held in it) of the last hold
        self._last_raw: int | None = None
        self._last_sample: np.ndarray | None = None
        self.current: tuple[int, int] | None = None  # (dataset index, label) of the reach under way

    @classmethod
    def from_order(cls, dataset: Dataset, order: Iterable[int], cfg: Config) -> WorkerReplay:
        """Replay the reaches ``order`` (dataset indices) once, then finish."""
        queue = iter(list(order))
        return cls(dataset, lambda: next(queue, None), cfg, end_when_exhausted=True)

    # ------------------------------------------------------------------ timeline

    def _samples(self, seconds: float) -> int:
        return max(1, int(round(seconds * self.rate_hz)))

    def _move(self, start: np.ndarray, goal: np.ndarray, seconds: float, lift: float) -> np.ndarray:
        n = self._samples(seconds)
        s = minimum_jerk(np.arange(1, n + 1) / n)
        path = start + (goal - start) * s[:, None]
        path[:, 2] += lift * np.sin(np.pi * s)
        return path

    def _extend(self, index: int) -> None:
        """Append pieces until the timeline covers sample ``index`` (or the replay ends)."""
        while self._end <= index and not self._ended:
            j = self.next_reach()
            if j is None:
                if self.end_when_exhausted:
                    self._ended = True
                    break
                self._append(_Piece(self._position[None].copy(), "wait", None))
            else:
                if not 0 <= j < len(self.dataset):
                    raise ValueError(f"next reach {j} out of range 0..{len(self.dataset) - 1}")
                reach = self.dataset.trajectory(j).astype(float)
                seen = reach[np.all(np.isfinite(reach), axis=1)]
                if len(seen) == 0:
                    raise ValueError(f"trajectory {j} has no valid sample")
                label = int(self.dataset.labels[j])
                self._append(
                    _Piece(
                        self._move(self._position, seen[0], self.worker.approach_time, 0.0),
                        "approach",
                        None,
                    )
                )
                start = self._end + self._held
                self._append(_Piece(reach, "reach", label, len(self.reaches)))
                self.reaches.append(
                    (start / self.rate_hz, (start + len(reach)) / self.rate_hz, j, label)
                )
                self._append(
                    _Piece(
                        np.repeat(seen[-1:], self._samples(self.worker.place_time), 0),
                        "place",
                        label,
                    )
                )
                self._append(
                    _Piece(
                        self._move(seen[-1], self.start_centre, self.worker.return_time, self.LIFT),
                        "return",
                        None,
                    )
                )

    def _append(self, piece: _Piece) -> None:
        self._pieces.append(piece)
        self._end += len(piece.positions)
        last = piece.positions[np.all(np.isfinite(piece.positions), axis=1)]
        if len(last):
            self._position = last[-1].copy()

    def read(self, t: float) -> np.ndarray | None:
        raw = int(round(t * self.rate_hz))
        if self._holding(raw):
            self._held += raw - self._last_raw
            self.held_time = self._held / self.rate_hz
            self._last_raw = raw
            self.busy = False  # waiting for the robot
            return None if self._last_sample is None else self._last_sample.copy()
        index = raw - self._held
        if index < self._piece_start:
            raise ValueError(
                f"read({t}) goes back in time: samples before {self._piece_start / self.rate_hz} s are gone"
            )
        self._extend(index)
        # drop pieces entirely in the past
        while self._pieces and index >= self._piece_start + len(self._pieces[0].positions):
            done = self._pieces.pop(0)
            self._piece_start += len(done.positions)
            if done.reach is not None:  # its real end, after any wait
                t0, _, j, label = self.reaches[done.reach]
                t1 = (self._piece_start + self._held) / self.rate_hz
                self.reaches[done.reach] = (t0, t1, j, label)
        self._last_raw = raw
        if not self._pieces:
            self.target, self.busy = None, False
            self._last_sample = None
            return None
        piece = self._pieces[0]
        self.target, self.busy = piece.target, piece.kind != "wait"
        if piece.reach is not None:
            _, _, j, label = self.reaches[piece.reach]
            self.current = (j, label)
        sample = piece.positions[index - self._piece_start]
        self._last_sample = sample.copy() if np.all(np.isfinite(sample)) else None
        return None if self._last_sample is None else self._last_sample.copy()

    def _holding(self, raw: int) -> bool:
        if self.hold is None or self._last_raw is None or raw <= self._last_raw or not self._pieces:
            return False
        piece = self._pieces[0]
        if piece.kind != "reach":
            return False
        held = self._held_in[1] if self._held_in and self._held_in[0] == piece.reach else 0
        if held >= self._patience or not self.hold(piece.target):
            return False
        self._held_in = (piece.reach, held + raw - self._last_raw)
        return True

    def duration(self) -> float:
        """The replay's length in s (one that ends after its last reach; ``inf`` for an endless one)."""
        if not self.end_when_exhausted:
            return float("inf")
        while not self._ended:
            self._extend(self._end)
        return self._end / self.rate_hz

    def finished(self, t: float) -> bool:
        index = int(round(t * self.rate_hz)) - self._held
        self._extend(index)
        return self._ended and index >= self._end


class VirtualHand(HandSource):
    """A hand whose position is set from outside (thread-safe) or follows a scripted path.

    ``set(position)`` moves it (the UI's gizmo), ``hide()`` makes it missing
    until the next ``set``.  ``VirtualHand.scripted(path, rate_hz)`` plays a
    path (n, 3) and then holds its last sample.
    """

    def __init__(self, position: np.ndarray, rate_hz: float) -> None:
        if not rate_hz > 0.0:
            raise ValueError(f"rate_hz must be > 0, got {rate_hz}")
        self.rate_hz = float(rate_hz)
        self._lock = threading.Lock()
        self._position: np.ndarray | None = self._checked(position)
        self._path: np.ndarray | None = None

    @staticmethod
    def _checked(position) -> np.ndarray:
        position = np.array(position, dtype=float)
        if position.shape != (3,) or not np.all(np.isfinite(position)):
            raise ValueError(f"hand position must be 3 finite numbers (m), got {position}")
        return position

    @classmethod
    def scripted(cls, path: np.ndarray, rate_hz: float) -> VirtualHand:
        path = np.asarray(path, float)
        if path.ndim != 2 or path.shape[1] != 3 or len(path) == 0:
            raise ValueError(f"a scripted path must have shape (n, 3), got {path.shape}")
        first = path[np.all(np.isfinite(path), axis=1)]
        if len(first) == 0:
            raise ValueError("a scripted path needs at least one finite sample")
        hand = cls(first[0], rate_hz)
        hand._path = path
        return hand

    def set(self, position) -> None:
        position = self._checked(position)
        with self._lock:
            self._path = None
            self._position = position

    def hide(self) -> None:
        with self._lock:
            self._path = None
            self._position = None

    def read(self, t: float) -> np.ndarray | None:
        with self._lock:
            if self._path is not None:
                sample = self._path[min(int(round(t * self.rate_hz)), len(self._path) - 1)]
                return sample.copy() if np.all(np.isfinite(sample)) else None
            return None if self._position is None else self._position.copy()
