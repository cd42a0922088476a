"""RGB-D recordings (colour, depth, camera, timestamps) and the camera hand sources.

A recording is an ``.npz`` (``allow_pickle=False``):

=============  ========  =============  ============================================
key            dtype     shape          meaning
=============  ========  =============  ============================================
color          uint8     (n, H, W, 3)   BGR frames
depth          uint16    (n, H, W)      depth aligned to the colour frames; 0 = none
depth_scale    float64   ()             metres per depth unit (RealSense: 0.001)
A              float64   (3, 3)         intrinsics (see ``camera.py``)
R, t           float64   (3, 3), (3,)   world -> camera
timestamps     float64   (n,)           s, strictly increasing
=============  ========  =============  ============================================

:class:`RecordingSource` replays one as a hand source (each frame through
the :class:`~hrc_viz.perception.hand.HandTracker`); :class:`RealSenseSource`
reads a live Intel RealSense camera (the ``realsense`` extra) behind the same
interface.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hrc_viz.data.csv_import import resample
from hrc_viz.data.format import Dataset, from_trajectories, save_npz
from hrc_viz.onset import OnsetDetector, labelled_reaches
from hrc_viz.perception.camera import Camera
from hrc_viz.perception.hand import HandTracker, PerceptionError
from hrc_viz.sources import HandSource
from hrc_viz.workcell import Workcell


class RecordingError(ValueError):
    """An RGB-D recording that does not follow the format, named."""


@dataclass(frozen=True)
class Recording:
    color: np.ndarray
    depth: np.ndarray
    depth_scale: float
    camera: Camera
    timestamps: np.ndarray

    def __len__(self) -> int:
        return len(self.timestamps)

    def depth_m(self, i: int) -> np.ndarray:
        """Frame ``i``'s depth in metres (NaN where the camera gave none)."""
        d = self.depth[i].astype(float) * self.depth_scale
        d[self.depth[i] == 0] = np.nan
        return d

    @property
    def rate_hz(self) -> float:
        return float(1.0 / np.median(np.diff(self.timestamps))) if len(self) > 1 else 30.0

    def save(self, path: str | Path) -> None:
        save_npz(
            path,
            {
                "color": self.color,
                "depth": self.depth,
                "depth_scale": np.float64(self.depth_scale),
                "A": self.camera.A,
                "R": self.camera.R,
                "t": self.camera.t,
                "timestamps": self.timestamps,
            },
            level=1,  # camera frames: about 4x faster than the default level, at the same size
        )


def load_recording(path: str | Path) -> Recording:
    path = Path(path)
    if not path.is_file():
        raise RecordingError(f"recording not found: {path}")
    with np.load(path, allow_pickle=False) as f:
        missing = {"color", "depth", "depth_scale", "A", "R", "t", "timestamps"} - set(f.files)
        if missing:
            raise RecordingError(
                f"{path}: missing {', '.join(sorted(missing))} (see hrc_viz/perception/recording.py)"
            )
        color, depth, ts = f["color"], f["depth"], f["timestamps"].astype(float)
        if color.dtype != np.uint8 or color.ndim != 4 or color.shape[3] != 3:
            raise RecordingError(
                f"{path}: color must be uint8 (n, H, W, 3) BGR, got {color.dtype} {color.shape}"
            )
        if depth.shape != color.shape[:3]:
            raise RecordingError(
                f"{path}: depth shape {depth.shape} does not match the colour frames {color.shape[:3]}"
            )
        if ts.shape != (len(color),) or not np.all(np.diff(ts) > 0):
            raise RecordingError(
                f"{path}: timestamps must be ({len(color)},) and strictly increasing"
            )
        scale = float(f["depth_scale"])
        if not scale > 0:
            raise RecordingError(f"{path}: depth_scale must be > 0 m per unit, got {scale}")
        try:
            camera = Camera(f["A"], f["R"], f["t"])
        except ValueError as exc:
            raise RecordingError(f"{path}: {exc}") from None
        return Recording(color, depth, scale, camera, ts)


def track_recording(recording: Recording, tracker: HandTracker) -> np.ndarray:
    """World fingertip positions (n, 3), NaN where the hand or its depth was not found."""
    out = np.full((len(recording), 3), np.nan)
    for i in range(len(recording)):
        point = tracker.track(recording.color[i], recording.depth_m(i))
        if point is not None:
            out[i] = point
    return out


def tracked_dataset(
    timestamps: np.ndarray,
    positions: np.ndarray,
    label: int | None,
    class_names: list[str],
    rate_hz: float,
    subject: int | None = None,
    segment: tuple[OnsetDetector, Workcell] | None = None,
) -> Dataset:
    """Tracked ``positions`` (one per frame, at ``timestamps`` s) as a dataset at ``rate_hz``.

    A camera's frames do not come at one rate (a dropped frame leaves a gap
    in the timestamps), and the dataset format has one per file, so the
    positions are resampled linearly at the frames' timestamps onto a
    uniform grid, as ``import-csv`` does; a grid point beside a frame where
    the hand was not found stays missing.  ``subject`` names who made it.

    Without ``segment`` the whole recording is one reach to slot ``label``.
    With ``segment`` (the supervisor's onset detector and workcell) it is cut
    into the reaches the supervisor would see, from onset (less the pre
    samples) to cessation (and the post samples), each labelled with the slot
    it went to (:func:`~hrc_viz.onset.labelled_reaches`); ``label`` is not used.
    """
    t = np.asarray(timestamps, dtype=float)
    stream = resample(t, np.asarray(positions, dtype=float), rate_hz)
    if segment is None:
        pieces = [(0, len(stream), label)]
    else:
        pieces = labelled_reaches(stream, *segment)
        if not pieces:
            raise PerceptionError(
                "no reach found: the hand never went from the start area to the goal area and "
                "back out of it (workcell.start_area, workcell.goal_area); without segmenting, "
                "the whole recording is one reach to the slot given"
            )
    return from_trajectories(
        [stream[start:end] for start, end, _ in pieces],
        [slot for _, _, slot in pieces],
        class_names,
        rate_hz,
        subject=None if subject is None else [subject] * len(pieces),
    )


def _read_for(seconds: float, read, keep, desc: str) -> None:
    """``keep(now, read(now))`` until ``seconds`` have passed (``now``: s since the start, when read
    returned); a progress bar counts the seconds, and Ctrl-C ends it early."""
    from tqdm import tqdm

    start = time.monotonic()
    bar = tqdm(total=round(seconds), unit="s", desc=desc)
    try:
        while True:
            got = read(time.monotonic() - start)
            now = time.monotonic() - start
            if now > seconds:
                break
            keep(now, got)
            bar.update(int(now) - bar.n)
    except KeyboardInterrupt:
        pass
    finally:
        bar.close()


def capture(source: HandSource, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    """Read a live ``source`` for ``seconds``: frame times (n,) s from the first, positions (n, 3).

    A frame without a hand is a missing sample (NaN).  Each frame is timed
    when ``source.read`` returns it (a live camera's read waits for its next
    frame).  Ctrl-C ends the capture early and keeps what it has; a progress
    bar counts the seconds.
    """
    times: list[float] = []
    points: list[np.ndarray] = []

    def keep(now: float, point) -> None:
        times.append(now)
        points.append(np.full(3, np.nan) if point is None else np.asarray(point, float))

    _read_for(seconds, source.read, keep, "capture")
    if not times:
        return np.zeros(0), np.zeros((0, 3))
    return np.asarray(times) - times[0], np.stack(points)


class RecordingSource(HandSource):
    """Replays a recording at its timestamps: ``read(t)`` tracks the frame nearest ``t``, where
    one lies within half a period of it, and gives a missing sample where none does.

    It is sampled at ``rate_hz`` (default: the recording's own median frame
    rate); give the supervisor's ``camera.rate_hz`` so that the model and the
    onset detector get the rate they were made for, whatever rate the camera
    ran at.  Frames are timed as they arrived, a few ms off their period: the
    latest frame at or before ``t``, read before, was the one before wherever a
    frame came a hair late, so that frame was given twice and the next one
    skipped.  A frame the recording dropped is a missing sample, as the live
    camera's are (:class:`FramePace`), not the frame before given again.
    """

    def __init__(
        self, recording: Recording, tracker: HandTracker, rate_hz: float | None = None
    ) -> None:
        self.recording = recording
        self.tracker = tracker
        self.rate_hz = float(rate_hz) if rate_hz is not None else recording.rate_hz
        if not self.rate_hz > 0:
            raise ValueError(f"sampling rate {self.rate_hz} Hz: must be > 0")
        self._t0 = float(recording.timestamps[0])
        self._cache: tuple[int, np.ndarray | None] | None = None

    def read(self, t: float) -> np.ndarray | None:
        times = self.recording.timestamps - self._t0
        right = int(np.clip(np.searchsorted(times, t), 1, len(times) - 1)) if len(times) > 1 else 0
        i = right - 1 if right > 0 and t - times[right - 1] <= times[right] - t else right
        if abs(times[i] - t) > 0.5 / self.rate_hz + 1e-9:
            return None  # no frame within half a period: one the recording dropped
        if self._cache is None or self._cache[0] != i:
            self._cache = (
                i,
                self.tracker.track(self.recording.color[i], self.recording.depth_m(i)),
            )
        return None if self._cache[1] is None else self._cache[1].copy()

    def finished(self, t: float) -> bool:
        return t > self.recording.timestamps[-1] - self._t0

    def duration(self) -> float:
        """Seconds from the first frame to the last."""
        return float(self.recording.timestamps[-1] - self._t0)

    def close(self) -> None:
        close = getattr(self.tracker, "close", None)
        if close is not None:
            close()


class FramePace:
    """How many of a live camera's samples went by unread before each frame the loop got.

    The camera streams at ``rate_hz`` and keeps only its latest frame; a tracker slower
    than that (MediaPipe on a busy CPU) gets every second or third frame, and the others
    are dropped.  Counting a frame as one sample would slow the supervisor's clock (the
    lost-tracking fail-safe and the onset detector) to the tracker's pace and show the
    model a hand that moves faster than it does.  So the samples due since the
    first frame, at ``rate_hz``, are counted on the frames' arrival times, and those not
    given are ``missed``: at most ``most`` at a time (a longer wait is the camera's
    frame timeout, an error of its own).

    A camera can also run below its rate by itself (a RealSense lengthens its frames for a
    long exposure in dim light, where auto-exposure has priority): those samples are just
    as missing, but no tracker could have read them.  Where the frames carry the camera's
    own frame numbers, the missed samples beyond the frames it made and nobody read (its
    numbers skipped) are ``unmade``: the camera's, not the tracker's.
    """

    def __init__(self, rate_hz: float, most: int) -> None:
        self.rate_hz, self.most = float(rate_hz), int(most)
        self._first: float | None = None
        self._given = 0  # samples accounted for since the first frame: read, or missed
        self._number: int | None = None  # the camera's number of the last frame
        self.unmade = 0  # of the samples missed before the last frame, those never made

    def arrived(self, now: float, number: int | None = None) -> int:
        """A frame arrived at ``now`` s (any clock that does not go back): the samples missed
        just before it.  ``number`` is the camera's own number of the frame, where it has one:
        then ``unmade`` says how many of the missed ones the camera did not make."""
        skipped = None if number is None or self._number is None else number - self._number - 1
        self._number = number
        if self._first is None:
            self._first, self._given, self.unmade = now, 1, 0
            return 0
        due = int(math.floor((now - self._first) * self.rate_hz + 0.5)) + 1  # with this one
        gap = max(0, due - self._given - 1)
        missed = min(gap, self.most)
        self._given = due if gap > self.most else self._given + missed + 1  # a stall: start anew
        # frames made and not read are dropped; a number that went back (the camera started
        # again) says nothing, and without numbers every missed sample counts as dropped
        self.unmade = missed - min(missed, skipped) if skipped is not None and skipped >= 0 else 0
        return missed


class RealSenseSource(HandSource):
    """A live Intel RealSense colour + aligned depth stream.

    ``read`` waits for the next frame (so a loop that reads it runs at the
    camera's pace: ``live``) and ignores ``t``; ``missed`` then says how many of the
    camera's samples went by while the tracker was busy (:class:`FramePace`).  A camera that gives no frame for
    ``frame_timeout`` s (unplugged, or its stream stopped) is a
    :class:`PerceptionError` naming it, never a silent wait: the first frame
    may take ``first_frame_timeout`` s, while the camera starts.  ``frame``
    gives the raw aligned frames instead (``python -m hrc_viz.perception
    record``); opened with ``track=False`` it needs no MediaPipe, and ``read``
    is refused.  Needs the ``realsense`` extra: ``pip install -e '.[realsense]'``.

    With ``constant_rate`` (the default) the camera's sensors keep their auto-exposure but
    lose its priority over the frame rate (``auto_exposure_priority`` 0), as RealSense's
    makers advise for a constant rate: in dim light a frame is then darker instead of longer,
    so the camera keeps the rate the models learnt at, and a hand too dark to track is a
    sample not seen (the lost-tracking fail-safe's) rather than a camera at half its rate.
    """

    live = True

    def __init__(
        self,
        camera: Camera,
        width: int = 640,
        height: int = 480,
        fps: int = 30,
        depth_window: int = 2,
        frame_timeout: float = 1.0,
        first_frame_timeout: float = 5.0,
        track: bool = True,
        constant_rate: bool = True,
    ) -> None:
        self.camera = camera
        try:
            import pyrealsense2 as rs
        except ImportError:
            raise PerceptionError(
                "pyrealsense2 is not installed: pip install -e '.[realsense]'"
            ) from None
        if not rs.context().query_devices():
            raise PerceptionError(
                "no Intel RealSense camera is attached (pyrealsense2 finds no device)"
            )
        self._rs = rs
        self.rate_hz = float(fps)
        self.pipeline = rs.pipeline()
        config = rs.config()
        config.enable_stream(rs.stream.color, width, height, rs.format.bgr8, fps)
        config.enable_stream(rs.stream.depth, width, height, rs.format.z16, fps)
        profile = self.pipeline.start(config)
        self.depth_scale = profile.get_device().first_depth_sensor().get_depth_scale()
        if constant_rate:  # auto-exposure may not lengthen a frame past its period
            for sensor in profile.get_device().query_sensors():
                if sensor.supports(rs.option.auto_exposure_priority):
                    sensor.set_option(rs.option.auto_exposure_priority, 0.0)
        self.align = rs.align(rs.stream.color)
        self.tracker = HandTracker(camera, depth_window) if track else None
        self.frame_timeout, self._timeout = frame_timeout, first_frame_timeout
        self.pace = FramePace(self.rate_hz, math.ceil(frame_timeout * self.rate_hz))
        self.clock = time.monotonic

    def frame(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The next colour frame (H, W, 3) uint8 BGR and its aligned depth (H, W) uint16 (0: none),
        copied out of the camera's buffers; ``None`` for a frame set without one of them."""
        try:  # pyrealsense2 raises RuntimeError for a frame that did not come in time
            frames = self.pipeline.wait_for_frames(int(self._timeout * 1000))
        except RuntimeError as exc:
            raise PerceptionError(
                f"the RealSense gave no frame for {self._timeout:g} s ({exc}): is it still "
                "plugged in?"
            ) from None
        self._timeout = self.frame_timeout
        self.missed = self.pace.arrived(self.clock(), _frame_number(frames))
        self.unmade = self.pace.unmade
        frames = self.align.process(frames)
        color, depth = frames.get_color_frame(), frames.get_depth_frame()
        if not color or not depth:
            return None
        return np.array(color.get_data(), np.uint8), np.array(depth.get_data(), np.uint16)

    def resume(self) -> None:
        self.pace = FramePace(self.rate_hz, self.pace.most)

    def read(self, t: float) -> np.ndarray | None:
        if self.tracker is None:
            raise PerceptionError("this RealSense was opened without a hand tracker (track=False)")
        got = self.frame()
        if got is None:
            return None
        color, depth = got
        depth_m = depth.astype(float) * self.depth_scale
        depth_m[depth == 0] = np.nan
        return self.tracker.track(color, depth_m)

    def close(self) -> None:
        self.pipeline.stop()
        if self.tracker is not None:
            self.tracker.close()


def _frame_number(frames) -> int | None:
    """The camera's own number of a frame set (``None`` where it gives none)."""
    number = getattr(frames, "get_frame_number", None)
    return None if number is None else int(number())


def record(source: RealSenseSource, seconds: float) -> Recording:
    """The live camera's frames for ``seconds``, as a recording: each frame timed when it arrives.

    A frame set without colour or depth is left out.  Ctrl-C ends the
    recording early and keeps what it has; a progress bar counts the seconds.
    No frame at all is a :class:`PerceptionError`.
    """
    colors: list[np.ndarray] = []
    depths: list[np.ndarray] = []
    times: list[float] = []

    def keep(now: float, got) -> None:
        if got is not None and (not times or now > times[-1]):  # timestamps strictly increase
            colors.append(got[0])
            depths.append(got[1])
            times.append(now)

    _read_for(seconds, lambda t: source.frame(), keep, "record")
    if not times:
        raise PerceptionError("the RealSense gave no complete frame (colour and depth) to record")
    t = np.asarray(times)
    return Recording(
        np.stack(colors), np.stack(depths), source.depth_scale, source.camera, t - t[0]
    )


def open_realsense(camera_file: str | Path, fps: int, track: bool = True) -> RealSenseSource:
    """The RealSense seen through the calibrated camera of ``camera_file``, streaming at ``fps``
    (``track``: with MediaPipe's hand tracker, for ``read``).

    A camera file that cannot be read is a ``CalibrationError``; a missing
    package, no camera, or a stream the camera cannot give is a
    :class:`PerceptionError` that says which.
    """
    from hrc_viz.perception.calibration import load_camera

    camera = load_camera(camera_file)
    try:  # pyrealsense2 raises RuntimeError for a stream it cannot give
        return RealSenseSource(camera, fps=fps, track=track)
    except RuntimeError as exc:
        if isinstance(exc, PerceptionError):
            raise
        raise PerceptionError(
            f"the RealSense did not start {fps} Hz colour and depth: {exc}"
        ) from None
