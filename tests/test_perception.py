"""Perception: the camera model against OpenCV, Zhang calibration on rendered boards, depth lookup, tracking."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from camera_session import TableTracker, session, table_recording

from hrc_viz.perception.calibration import (
    CalibrationError,
    board_points,
    calibrate,
    load_camera,
    render_board,
)
from hrc_viz.perception.camera import Camera, intrinsic_matrix
from hrc_viz.perception.hand import depth_at

ROOT = Path(__file__).resolve().parent.parent
HAND_PHOTO = ROOT / "tests" / "data" / "hand.jpg"
RNG = np.random.default_rng(0)


def rotation(rvec) -> np.ndarray:
    return cv2.Rodrigues(np.asarray(rvec, float))[0]


def test_deprojection_inverts_cv2_projectpoints_with_skew():
    A = intrinsic_matrix(612.0, 618.0, 322.0, 238.0, gamma=4.5)
    cam = Camera(A, rotation([2.6, 0.3, -0.4]), np.array([0.05, -0.1, 0.9]))
    world = RNG.uniform([-0.3, -0.3, 0.0], [0.3, 0.3, 0.3], size=(200, 3))
    c_c = world @ cam.R.T + cam.t
    # OpenCV has no skew: fold it into a shear of the camera-frame points (x + gamma/alpha y), which is exact
    shear = np.array([[1.0, A[0, 1] / A[0, 0], 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    A0 = A.copy()
    A0[0, 1] = 0.0
    uv, _ = cv2.projectPoints(c_c @ shear.T, np.zeros(3), np.zeros(3), A0, None)
    uv = uv.reshape(-1, 2)
    back = cam.pixel_to_world(uv[:, 0], uv[:, 1], c_c[:, 2])
    assert np.abs(back - world).max() < 1e-9
    # the skew term matters: dropping it is off by millimetres, far beyond the tolerance
    no_skew = Camera(A0, cam.R, cam.t).pixel_to_world(uv[:, 0], uv[:, 1], c_c[:, 2])
    assert np.abs(no_skew - world).max() > 1e-3
    np.testing.assert_allclose(cam.project(world)[0], uv, atol=1e-9)


def test_deproject_is_vectorised_and_bad_cameras_are_refused():
    cam = Camera.identity_pose(intrinsic_matrix(600, 600, 320, 240))
    grid = cam.deproject(np.full((4, 5), 320.0), np.full((4, 5), 240.0), np.full((4, 5), 0.7))
    assert grid.shape == (4, 5, 3) and np.allclose(grid, [0, 0, 0.7])
    with pytest.raises(ValueError, match="rotation"):
        Camera(np.eye(3), np.diag([1.0, 1.0, -1.0]), np.zeros(3))
    with pytest.raises(ValueError, match="scale factors"):
        intrinsic_matrix(0.0, 600, 320, 240)


def scene(n_images: int = 11):
    """A camera 0.7 m above the origin, looking down; n_images - 1 boards in random poses, the last on the world."""
    A = intrinsic_matrix(612.0, 618.0, 322.0, 238.0)
    board, square = (9, 6), 0.025
    centre = np.array([4 * square, 2.5 * square, 0.0])
    R = rotation([np.pi, 0.0, 0.0])
    cam = Camera(A, R, -R @ (centre + [0.0, 0.0, 0.7]))
    rng = np.random.default_rng(1)
    images = []
    for i in range(n_images):
        if i < n_images - 1:
            Rb = rotation(rng.normal(0.0, [0.3, 0.3, 0.5]))
            pose = (Rb, centre - Rb @ centre + rng.normal(0.0, 0.05, 3))
        else:
            pose = None
        images.append(render_board(cam, board, square, (640, 480), pose))
    return cam, images, board, square


def test_calibration_recovers_intrinsics_within_1_percent_and_the_world_origin_within_5_mm():
    cam, images, board, square = scene()
    result = calibrate(images, board, square)
    A, true = result.camera.A, cam.A
    for i, j in ((0, 0), (1, 1), (0, 2), (1, 2)):
        assert abs(A[i, j] - true[i, j]) / true[i, j] < 0.01, (i, j, A[i, j], true[i, j])
    assert np.linalg.norm(result.camera.t - cam.t) < 0.005  # the world origin in the camera frame
    assert (
        np.degrees(np.arccos(np.clip((np.trace(result.camera.R.T @ cam.R) - 1) / 2, -1, 1))) < 1.0
    )
    assert result.rms < 0.5 and result.n_images == len(images)
    # corners re-projected through the calibrated world pose land on the rendered corners
    uv, _ = result.camera.project(board_points(board, square).astype(float))
    uv_true, _ = cam.project(board_points(board, square).astype(float))
    assert np.abs(uv - uv_true).max() < 1.0


def test_calibration_errors_name_the_problem():
    _, images, board, square = scene(4)
    with pytest.raises(CalibrationError, match="at least 3"):
        calibrate(images[:2], board, square)
    blank = np.full_like(images[0], 128)
    with pytest.raises(CalibrationError, match="last image defines the world frame"):
        calibrate(images[:3] + [blank], board, square, names=["a", "b", "c", "blank.png"])


def test_calibrate_cli_writes_camera_yaml_and_prints_the_error(tmp_path):
    cam, images, board, square = scene(8)
    names = []
    for i, image in enumerate(images):
        names.append(str(tmp_path / f"board_{i:02d}.png"))
        cv2.imwrite(names[-1], image)
    out = tmp_path / "camera.yaml"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "hrc_viz.perception",
            "calibrate",
            *names,
            "--board",
            "9x6",
            "--square",
            "0.025",
            "--out",
            str(out),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert "reprojection error" in proc.stdout
    loaded = load_camera(out)
    assert abs(loaded.A[0, 0] - cam.A[0, 0]) / cam.A[0, 0] < 0.01
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "hrc_viz.perception",
            "calibrate",
            names[0],
            "--board",
            "nine",
            "--out",
            str(out),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2 and "COLSxROWS" in proc.stderr


def test_depth_lookup_takes_the_median_of_valid_pixels_and_never_invents_a_zero():
    depth = np.full((48, 64), 0.8)
    depth[20, 30] = 5.0  # a flying pixel
    depth[21, 31] = np.nan  # a hole
    depth[19, 29] = 0.0  # no return
    assert depth_at(depth, 30.2, 20.4, 2) == pytest.approx(0.8)
    holes = np.full((48, 64), np.nan)
    holes[0, 0] = 0.0
    assert depth_at(holes, 30, 20, 2) is None and depth_at(holes, 0, 0, 1) is None
    assert depth_at(depth, -5, 10, 2) is None  # outside the image
    with pytest.raises(ValueError, match="depth image"):
        depth_at(np.zeros((2, 2, 2)), 0, 0, 1)


needs_mediapipe = pytest.mark.skipif(
    importlib.util.find_spec("mediapipe") is None,
    reason="MediaPipe is not installed (the camera extra: make camera)",
)
needs_photo = pytest.mark.skipif(
    not HAND_PHOTO.is_file(),
    reason=f"{HAND_PHOTO} is absent (tests/data/ holds it in a full clone)",
)


class _NoHandTracker:
    """A stand-in that finds no hand in any frame (to check the missing-sample policy without MediaPipe)."""

    def track(self, color, depth):
        return None


def test_a_recording_without_hands_gives_missing_samples_not_zeros(tmp_path):
    from hrc_viz.perception.recording import (
        Recording,
        RecordingSource,
        load_recording,
        track_recording,
    )

    cam = Camera.identity_pose(intrinsic_matrix(600, 600, 32, 24))
    rec = Recording(
        np.zeros((5, 48, 64, 3), np.uint8),
        np.full((5, 48, 64), 800, np.uint16),
        0.001,
        cam,
        np.arange(5) / 30.0,
    )
    rec.save(tmp_path / "rec.npz")
    loaded = load_recording(tmp_path / "rec.npz")
    assert loaded.rate_hz == pytest.approx(30.0)
    positions = track_recording(loaded, _NoHandTracker())
    assert np.isnan(positions).all()
    source = RecordingSource(loaded, _NoHandTracker())
    assert source.read(0.0) is None and not source.finished(0.1) and source.finished(0.2)


def test_a_tracked_reach_is_resampled_at_its_frames_timestamps_to_the_datasets_rate():
    """A camera drops frames and runs near, not at, its rate: the dataset gets one uniform rate."""
    from hrc_viz.perception.recording import tracked_dataset

    # 29.5 Hz with the frame at 4/29.5 s dropped, and one frame where no hand was found
    t = np.delete(np.arange(9) / 29.5, 4)
    n = len(t)
    positions = np.stack([t, 2 * t, np.zeros(n)], axis=1)  # x = t: linear, so exact when resampled
    positions[6] = np.nan
    ds = tracked_dataset(t, positions, 2, ["a", "b", "c"], 30.0, subject=7)
    assert ds.rate_hz == 30.0 and ds.labels.tolist() == [2] and ds.subject.tolist() == [7]
    grid = np.arange(len(ds.positions)) / 30.0
    assert grid[-1] <= t[-1] < grid[-1] + 1 / 30.0  # up to the last frame
    out = ds.trajectory(0)
    gap = (grid > t[5]) & (grid < t[7])  # beside the frame without a hand
    assert gap.any() and np.isnan(out[gap]).all()
    np.testing.assert_allclose(out[~gap], np.stack([grid, 2 * grid, 0 * grid], 1)[~gap], atol=1e-6)
    assert tracked_dataset(t, positions, 0, ["a"], 30.0).subject is None


def test_a_tracked_session_is_cut_into_its_reaches_each_labelled_with_its_slot():
    """One recording, two reaches: the dataset holds what the supervisor would have seen of each."""
    from hrc_viz.config import load_config
    from hrc_viz.onset import OnsetDetector, labelled_reaches
    from hrc_viz.perception.hand import PerceptionError
    from hrc_viz.perception.recording import tracked_dataset
    from hrc_viz.workcell import Workcell

    cfg = load_config()
    cell = Workcell.from_config(cfg.workcell)
    names = [s.name for s in cfg.workcell.slots]
    start = np.asarray(cfg.workcell.start_area.center, float)
    positions = session(cfg)
    t = np.arange(len(positions)) / 30.0  # frames on the 30 Hz grid: resampling changes nothing
    n = len(t)
    segment = (OnsetDetector.from_config(cell, cfg.onset), cell)
    ds = tracked_dataset(t, positions, None, names, 30.0, subject=5, segment=segment)
    expected = labelled_reaches(positions, *segment)
    assert ds.labels.tolist() == [3, 1] == [k for _, _, k in expected]
    assert ds.subject.tolist() == [5, 5]
    for j, (a, b, _) in enumerate(expected):
        np.testing.assert_allclose(ds.trajectory(j), positions[a:b], atol=1e-6)
    assert len(ds.positions) < len(positions)  # the rests between reaches are left out
    still = np.tile(start, (n, 1))
    with pytest.raises(PerceptionError, match="no reach found"):
        tracked_dataset(t, still, None, names, 30.0, segment=segment)


@needs_mediapipe
@needs_photo
def test_mediapipe_finds_the_index_fingertip_in_the_real_photo_and_lifts_it_to_the_world():
    from hrc_viz.perception.hand import HandTracker

    image = cv2.imread(str(HAND_PHOTO))
    A = intrinsic_matrix(500.0, 505.0, 223.0, 224.0, gamma=2.0)
    cam = Camera(A, rotation([np.pi, 0.0, 0.3]), np.array([0.1, -0.05, 0.9]))
    depth = np.full(image.shape[:2], 0.62)
    tracker = HandTracker(cam, static_image_mode=True)
    u, v = tracker.fingertip_pixel(image)
    assert abs(u - 303) < 4 and abs(v - 98) < 4  # the README beside the photo: about (303, 98)
    world = tracker.track(image, depth)
    expected = cam.pixel_to_world(303.0, 98.0, 0.62)
    assert np.linalg.norm(world - expected) < 0.006  # 4 px at 0.62 m and f = 500 px
    holes = np.zeros(image.shape[:2])
    assert tracker.track(image, holes) is None  # no valid depth: missing, never a zero depth point
    tracker.close()


@needs_mediapipe
@needs_photo
def test_track_cli_turns_a_recording_into_a_trajectory_with_missing_samples(tmp_path):
    from hrc_viz.data import load
    from hrc_viz.perception.recording import Recording

    photo = cv2.imread(str(HAND_PHOTO))
    frames = np.stack([photo, np.full_like(photo, 255), photo])  # the middle frame has no hand
    depth = np.full(frames.shape[:3], 620, np.uint16)
    cam = Camera(
        intrinsic_matrix(500.0, 505.0, 223.0, 224.0),
        rotation([np.pi, 0.0, 0.0]),
        np.array([0.0, 0.0, 0.9]),
    )
    Recording(frames, depth, 0.001, cam, np.array([0.0, 1 / 30, 2 / 30])).save(tmp_path / "rec.npz")
    out = tmp_path / "traj.npz"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "hrc_viz.perception",
            "track",
            str(tmp_path / "rec.npz"),
            "--out",
            str(out),
            "--label",
            "2",
            "--subject",
            "4",
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    ds = load(out)
    positions = ds.trajectory(0)
    assert ds.labels.tolist() == [2] and ds.rate_hz == pytest.approx(30.0)
    assert ds.subject.tolist() == [4]
    assert np.isnan(positions[1]).all() and np.isfinite(positions[[0, 2]]).all()
    np.testing.assert_allclose(positions[0], cam.pixel_to_world(303.0, 98.0, 0.62), atol=0.006)
    assert "found in 2 of 3 frames" in proc.stdout and "resampled to 30 Hz" in proc.stdout
    assert "1 trajectory, 3 samples" in proc.stdout


def test_track_segment_cli_writes_each_reach_of_a_session_and_refuses_a_label_beside_it(
    tmp_path, monkeypatch, capsys
):
    """As a user runs it, with a stand-in for MediaPipe that reads each frame's hand from a table."""
    import hrc_viz.perception.hand as hand
    from hrc_viz.config import load_config
    from hrc_viz.data import load
    from hrc_viz.perception.__main__ import main

    positions = session(load_config())
    monkeypatch.setattr(hand, "HandTracker", lambda camera, *args: TableTracker(positions))
    rec = table_recording(positions, tmp_path / "session.npz")
    out = tmp_path / "reaches.npz"
    assert main(["track", str(rec), "--segment", "--subject", "5", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert (
        "2 reaches, from onset to cessation as the supervisor sees them: slot_1 0, slot_2 1, "
        in (printed)
    )
    ds = load(out)
    assert ds.labels.tolist() == [3, 1] and ds.subject.tolist() == [5, 5]
    assert main(["track", str(rec), "--segment", "--label", "1", "--out", str(out)]) == 2
    assert "--segment labels each reach with the slot it went to" in capsys.readouterr().err
    assert "note: the hand rests" not in printed  # each reach cut at onset and cessation


def test_track_says_when_the_one_reach_it_writes_rests_at_its_ends(tmp_path, monkeypatch, capsys):
    """Without --segment the whole recording is one reach: the session's first reach to slot_4,
    with the 16 samples of rest before it and 6 after, is noted; the reach alone is not."""
    import hrc_viz.perception.hand as hand
    from hrc_viz.config import load_config
    from hrc_viz.perception.__main__ import main

    positions = session(load_config())
    for first, last, noted in ((0, 37, True), (14, 33, False)):
        part = positions[first:last]
        monkeypatch.setattr(
            hand, "HandTracker", lambda camera, *args, part=part: TableTracker(part)
        )
        rec = table_recording(part, tmp_path / "reach.npz")
        out = tmp_path / "one.npz"
        assert main(["track", str(rec), "--label", "3", "--out", str(out)]) == 0
        printed = capsys.readouterr().out
        assert ("note: the hand rests still for a median 0.50 s" in printed) == noted, printed
        assert (f"track {rec} again with --segment" in printed) == noted


class _LiveSession:
    """A stand-in for a live camera: the session's hand, one frame per read, on a clock it advances."""

    def __init__(self, positions, lost=(), stop_at=None):
        self.positions, self.lost, self.stop_at = positions, set(lost), stop_at
        self.i, self.now, self.closed = 0, 0.0, False
        self.rate_hz = 30.0

    def monotonic(self):
        return self.now

    def read(self, t):
        if self.i == self.stop_at:
            raise KeyboardInterrupt  # the user's Ctrl-C
        self.now += 1 / 30 + (0.004 if self.i % 3 == 0 else -0.002)  # frames come unevenly
        i = min(self.i, len(self.positions) - 1)
        self.i += 1
        return None if i in self.lost else self.positions[i].copy()

    def close(self):
        self.closed = True


def test_capture_times_each_live_frame_and_keeps_what_it_has_on_ctrl_c(monkeypatch):
    from types import SimpleNamespace

    import hrc_viz.perception.recording as recording
    from hrc_viz.config import load_config

    positions = session(load_config())
    live = _LiveSession(positions, lost=(10, 11))
    monkeypatch.setattr(recording, "time", SimpleNamespace(monotonic=live.monotonic))
    t, p = recording.capture(live, seconds=2.0)
    assert t[0] == 0.0 and np.all(np.diff(t) > 0) and t[-1] <= 2.0 + 1e-9
    assert 55 <= len(t) <= 62  # frames 31-37 ms apart for 2 s
    np.testing.assert_allclose(np.diff(t)[:3], [1 / 30 - 0.002, 1 / 30 - 0.002, 1 / 30 + 0.004])
    assert np.isnan(p[10:12]).all() and np.isfinite(np.delete(p, [10, 11], 0)).all()
    np.testing.assert_array_equal(p[:10], positions[:10])
    stopped = _LiveSession(positions, stop_at=25)
    monkeypatch.setattr(recording, "time", SimpleNamespace(monotonic=stopped.monotonic))
    t, p = recording.capture(stopped, seconds=60.0)
    assert len(t) == len(p) == 25  # Ctrl-C after 25 frames: the 25 are kept


def test_capture_cli_writes_the_reaches_of_a_live_session(tmp_path, monkeypatch, capsys):
    from types import SimpleNamespace

    import hrc_viz.perception.calibration as calibration
    import hrc_viz.perception.recording as recording
    from hrc_viz.config import load_config
    from hrc_viz.data import load
    from hrc_viz.perception.__main__ import main

    positions = session(load_config())
    live = _LiveSession(positions)
    monkeypatch.setattr(recording, "time", SimpleNamespace(monotonic=live.monotonic))
    monkeypatch.setattr(recording, "RealSenseSource", lambda camera, fps, track: live)
    monkeypatch.setattr(calibration, "load_camera", lambda path: None)
    out = tmp_path / "live.npz"
    seconds = str(len(positions) / 30.0)
    argv = ["capture", "--camera", "cam.yaml", "--seconds", seconds, "--segment", "--subject", "2"]
    assert main([*argv, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "capturing" in printed and "2 reaches, from onset to cessation" in printed
    ds = load(out)
    assert ds.labels.tolist() == [3, 1] and ds.subject.tolist() == [2, 2] and ds.rate_hz == 30.0
    assert live.closed  # the camera is let go
    assert main(["capture", "--camera", "cam.yaml", "--seconds", "0", "--out", str(out)]) == 2
    assert "--seconds 0.0: give 0 < seconds" in capsys.readouterr().err

    class Unplugged(_LiveSession):
        def read(self, t):
            raise RuntimeError("Frame didn't arrive within 5000")

    gone = Unplugged(positions)
    monkeypatch.setattr(recording, "RealSenseSource", lambda camera, fps, track: gone)
    assert main(["capture", "--camera", "cam.yaml", "--seconds", "1", "--out", str(out)]) == 2
    assert "the RealSense stopped giving frames: Frame didn't arrive" in capsys.readouterr().err
    assert gone.closed

    def refuses(camera, fps, track):
        raise RuntimeError("Couldn't resolve requests")

    monkeypatch.setattr(recording, "RealSenseSource", refuses)
    assert main(["capture", "--camera", "cam.yaml", "--seconds", "1", "--out", str(out)]) == 2
    assert "the RealSense did not start 30 Hz colour and depth: Couldn't" in capsys.readouterr().err


def test_capture_without_a_realsense_says_what_is_missing(tmp_path, monkeypatch, capsys):
    import hrc_viz.perception.calibration as calibration
    from hrc_viz.perception.__main__ import main

    monkeypatch.setattr(
        calibration,
        "load_camera",
        lambda path: Camera.identity_pose(intrinsic_matrix(600, 600, 32, 24)),
    )
    out = str(tmp_path / "live.npz")
    assert main(["capture", "--camera", "cam.yaml", "--seconds", "1", "--out", out]) == 2
    err = capsys.readouterr().err
    assert "pyrealsense2 is not installed: pip install -e '.[realsense]'" in err or (
        "no Intel RealSense camera is attached" in err
    )


def test_without_mediapipe_the_tracker_says_how_to_install_it(monkeypatch):
    import builtins

    from hrc_viz.perception.hand import HandTracker, PerceptionError

    real_import = builtins.__import__

    def no_mediapipe(name, *args, **kwargs):
        if name == "mediapipe":
            raise ImportError("No module named 'mediapipe'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_mediapipe)
    with pytest.raises(PerceptionError, match="make camera"):
        HandTracker(Camera.identity_pose(intrinsic_matrix(600, 600, 320, 240)))


def test_realsense_source_without_the_package_or_a_camera_is_a_clear_error():
    from hrc_viz.perception.hand import PerceptionError
    from hrc_viz.perception.recording import RealSenseSource

    with pytest.raises(
        PerceptionError, match="pyrealsense2 is not installed|no Intel RealSense camera"
    ):
        RealSenseSource(Camera.identity_pose(intrinsic_matrix(600, 600, 320, 240)))


def test_a_realsense_keeps_its_rate_by_taking_auto_exposure_priority_off(monkeypatch):
    """Opened through a scripted pyrealsense2: each sensor that has the option gets
    auto_exposure_priority 0 (the depth sensor has none here), unless constant_rate is off."""
    import types

    from hrc_viz.perception.recording import RealSenseSource

    class Sensor:
        def __init__(self, has):
            self.has, self.set = has, []

        def supports(self, option):
            return self.has and option == "auto_exposure_priority"

        def set_option(self, option, value):
            self.set.append((option, value))

        def get_depth_scale(self):
            return 0.001

    sensors = []

    class Device:
        def first_depth_sensor(self):
            return sensors[0]

        def query_sensors(self):
            return sensors

    class Pipeline:
        def start(self, config):
            return types.SimpleNamespace(get_device=Device)

    rs = types.SimpleNamespace(
        context=lambda: types.SimpleNamespace(query_devices=lambda: ["D435"]),
        pipeline=Pipeline,
        config=lambda: types.SimpleNamespace(enable_stream=lambda *a: None),
        stream=types.SimpleNamespace(color="color", depth="depth"),
        format=types.SimpleNamespace(bgr8="bgr8", z16="z16"),
        option=types.SimpleNamespace(auto_exposure_priority="auto_exposure_priority"),
        align=lambda stream: None,
    )
    monkeypatch.setitem(sys.modules, "pyrealsense2", rs)
    sensors[:] = [Sensor(False), Sensor(True)]  # depth, colour
    RealSenseSource(Camera(np.eye(3), np.eye(3), np.zeros(3)), track=False)
    assert sensors[0].set == [] and sensors[1].set == [("auto_exposure_priority", 0.0)]
    sensors[:] = [Sensor(False), Sensor(True)]
    RealSenseSource(Camera(np.eye(3), np.eye(3), np.zeros(3)), track=False, constant_rate=False)
    assert sensors[1].set == []


def test_a_realsense_that_stops_giving_frames_is_an_error_naming_it_after_its_timeout():
    """The live source's read, with a scripted pipeline in place of pyrealsense2's."""
    from hrc_viz.perception.hand import PerceptionError
    from hrc_viz.perception.recording import FramePace, RealSenseSource

    class Frames:  # a frame set without its colour frame: read gives a missing sample
        def get_color_frame(self):
            return None

        def get_depth_frame(self):
            return None

    class Pipeline:  # pyrealsense2 raises RuntimeError when no frame comes in the time given
        def __init__(self, frames):
            self.frames, self.waits = frames, []

        def wait_for_frames(self, timeout_ms):
            self.waits.append(timeout_ms)
            if self.frames:
                self.frames -= 1
                return Frames()
            raise RuntimeError(f"Frame didn't arrive within {timeout_ms}")

    class Align:
        def process(self, frames):
            return frames

    def source(frames):
        live = object.__new__(RealSenseSource)  # no camera here: only read's own logic
        live.pipeline, live.align, live.tracker = Pipeline(frames), Align(), _NoHandTracker()
        live.frame_timeout, live._timeout = 1.0, 5.0
        live.rate_hz, live.pace, live.clock = 30.0, FramePace(30.0, 30), lambda: 0.0
        return live

    never = source(0)
    with pytest.raises(PerceptionError) as lost:
        never.read(0.0)
    assert str(lost.value) == (
        "the RealSense gave no frame for 5 s (Frame didn't arrive within 5000): is it still "
        "plugged in?"
    )
    unplugged = source(1)  # the first frame may take the camera's start-up, later ones 1 s
    assert unplugged.read(0.0) is None
    with pytest.raises(PerceptionError, match="no frame for 1 s .*within 1000"):
        unplugged.read(0.04)
    assert never.pipeline.waits == [5000] and unplugged.pipeline.waits == [5000, 1000]


class _LiveFrames(_LiveSession):
    """A live camera's raw frames: frame i holds i in its first pixel (see camera_session)."""

    depth_scale = 0.001

    def __init__(self, positions, incomplete=(), stop_at=None):
        super().__init__(positions, stop_at=stop_at)
        self.incomplete = set(incomplete)
        self.camera = Camera.identity_pose(intrinsic_matrix(600, 600, 2, 2))

    def frame(self):
        if self.i == self.stop_at:
            raise KeyboardInterrupt  # the user's Ctrl-C
        self.now += 1 / 30 + (0.004 if self.i % 3 == 0 else -0.002)
        i, self.i = self.i, self.i + 1
        if i in self.incomplete:
            return None  # a frame set without its depth frame
        return np.full((4, 4, 3), i % 256, np.uint8), np.full((4, 4), 700 + i, np.uint16)


def test_record_keeps_each_complete_frame_timed_as_it_arrives_and_ctrl_c_keeps_them(monkeypatch):
    from types import SimpleNamespace

    import hrc_viz.perception.recording as recording
    from hrc_viz.config import load_config
    from hrc_viz.perception.hand import PerceptionError

    live = _LiveFrames(session(load_config()), incomplete=(5,))
    monkeypatch.setattr(recording, "time", SimpleNamespace(monotonic=live.monotonic))
    rec = recording.record(live, seconds=1.0)
    kept = [int(c[0, 0, 0]) for c in rec.color]
    assert kept == [i for i in range(len(kept) + 1) if i != 5]  # all but the incomplete one
    assert rec.timestamps[0] == 0.0 and np.all(np.diff(rec.timestamps) > 0)
    assert rec.timestamps[-1] <= 1.0 and 28 <= len(rec) <= 31
    np.testing.assert_allclose(rec.timestamps[1:3], [1 / 30 - 0.002, 2 / 30 - 0.004])
    assert rec.depth[:, 0, 0].tolist() == [700 + i for i in kept] and rec.depth.dtype == np.uint16
    assert rec.camera is live.camera and rec.depth_scale == 0.001
    stopped = _LiveFrames(session(load_config()), stop_at=12)
    monkeypatch.setattr(recording, "time", SimpleNamespace(monotonic=stopped.monotonic))
    assert len(recording.record(stopped, seconds=60.0)) == 12  # Ctrl-C: the 12 are kept
    nothing = _LiveFrames(session(load_config()), stop_at=0)
    with pytest.raises(PerceptionError, match="no complete frame"):
        recording.record(nothing, seconds=1.0)


def test_record_cli_writes_a_recording_that_track_cuts_into_its_reaches(
    tmp_path, monkeypatch, capsys
):
    """As a user records a worker with the camera, then turns the file into training data."""
    from types import SimpleNamespace

    import hrc_viz.perception.calibration as calibration
    import hrc_viz.perception.hand as hand
    import hrc_viz.perception.recording as recording
    from hrc_viz.config import load_config
    from hrc_viz.data import load
    from hrc_viz.perception.__main__ import main

    positions = session(load_config())
    live = _LiveFrames(positions)
    opened = []
    monkeypatch.setattr(recording, "time", SimpleNamespace(monotonic=live.monotonic))
    monkeypatch.setattr(
        recording, "RealSenseSource", lambda camera, fps, track: opened.append(track) or live
    )
    monkeypatch.setattr(calibration, "load_camera", lambda path: live.camera)
    out = tmp_path / "worker.npz"
    seconds = str(len(positions) / 30.0)
    assert main(["record", "--camera", "cam.yaml", "--seconds", seconds, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert opened == [False] and live.closed  # no hand tracker needed, and the camera let go
    assert f"recorded {len(positions) - 1} frames (4 x 4)" in printed
    assert "python app.py --frames " + str(out) in printed
    rec = recording.load_recording(out)
    assert len(rec) == len(positions) - 1 and 29.0 < rec.rate_hz < 33.0  # frames 31-37 ms apart
    np.testing.assert_array_equal(rec.camera.A, live.camera.A)
    # the recording, tracked (a table for MediaPipe) and cut into the reaches the supervisor sees
    monkeypatch.setattr(hand, "HandTracker", lambda camera, *args: TableTracker(positions))
    reaches = tmp_path / "reaches.npz"
    assert main(["track", str(out), "--segment", "--subject", "3", "--out", str(reaches)]) == 0
    assert load(reaches).labels.tolist() == [3, 1]
    too_long = ["record", "--camera", "cam.yaml", "--seconds", "61", "--out", str(out)]
    assert main(too_long) == 2
    assert "--seconds 61.0: give 0 < seconds <= 60 (the frames are kept in memory" in (
        capsys.readouterr().err
    )


def test_frame_pace_counts_the_samples_a_busy_tracker_missed_on_the_frames_arrival():
    """A camera at 30 Hz keeps only its latest frame: a tracker that takes 50 ms a frame reads
    20 a second, and the 10 others are samples missed, so that reads and misses add up to the
    camera's 30 samples a second.  A clock's jitter misses nothing; a stall misses at most
    ``most`` (a longer wait is the camera's frame timeout)."""
    from hrc_viz.perception.recording import FramePace

    rng = np.random.default_rng(0)
    pace = FramePace(30.0, 30)
    jittered = np.arange(90) / 30 + rng.uniform(-0.008, 0.008, 90)
    assert [pace.arrived(t) for t in jittered] == [0] * 90
    pace = FramePace(30.0, 30)
    slow = np.arange(61) * 0.05  # 3 s of a tracker at 20 Hz
    missed = [pace.arrived(t) for t in slow]
    assert len(slow) + sum(missed) == 91  # 3 s at 30 Hz, the first sample included
    assert set(missed) == {0, 1} and sum(missed) == 30
    pace = FramePace(30.0, 30)
    stalls = [pace.arrived(t) for t in (0.0, 0.0333, 0.0667, 0.5667, 0.6, 4.0, 4.033)]
    assert stalls == [0, 0, 0, 14, 0, 30, 0]  # 0.5 s: 14 samples between; 3.4 s: the most
    pace = FramePace(30.0, 30)
    burst = [pace.arrived(t) for t in (0.0, 0.1, 0.101, 0.1333, 0.2)]  # two frames at once
    assert burst == [0, 2, 0, 0, 0]  # 5 frames and 2 missed: the 7 samples of 0.2 s


def test_frame_pace_tells_the_samples_a_camera_did_not_make_from_frames_it_made_and_dropped():
    """With the camera's frame numbers: a tracker at 20 Hz skips numbers (dropped, unmade 0);
    a camera at 15 Hz by itself numbers every frame it makes (every missed sample unmade);
    both at once split.  A number that goes back (the camera restarted) says nothing."""
    from hrc_viz.perception.recording import FramePace

    pace = FramePace(30.0, 30)
    busy = [(pace.arrived(k * 0.05, int(k * 1.5 + 0.5)), pace.unmade) for k in range(61)]
    assert sum(m for m, _ in busy) == 30 and sum(u for _, u in busy) == 0
    pace = FramePace(30.0, 30)
    dim = [(pace.arrived(k / 15, 100 + k), pace.unmade) for k in range(46)]
    assert sum(m for m, _ in dim) == 45 and all(m == u for m, u in dim)
    pace = FramePace(30.0, 30)  # the camera at 15 Hz, read by a tracker at 7.5 Hz
    both = [(pace.arrived(k * 2 / 15, 2 * k), pace.unmade) for k in range(23)]
    assert sum(m for m, _ in both) == 66 and sum(u for _, u in both) == 44
    pace = FramePace(30.0, 30)
    again = [(pace.arrived(t, n), pace.unmade) for t, n in ((0, 500), (0.1, 501), (0.2, 3))]
    assert again == [(0, 0), (2, 2), (2, 0)]
    pace = FramePace(30.0, 30)  # no numbers: every missed sample counts as dropped
    assert [(pace.arrived(t), pace.unmade) for t in (0, 0.1)] == [(0, 0), (2, 0)]


def test_a_realsense_read_says_the_samples_missed_while_its_tracker_was_busy():
    from hrc_viz.perception.recording import FramePace, RealSenseSource

    class Frames:
        def get_color_frame(self):
            return None

        def get_depth_frame(self):
            return None

    class Pipeline:
        def wait_for_frames(self, timeout_ms):
            return Frames()

    class Align:
        def process(self, frames):
            return frames

    arrivals = iter([0.0, 0.034, 0.1, 0.133, 0.3])
    live = object.__new__(RealSenseSource)
    live.pipeline, live.align, live.tracker = Pipeline(), Align(), _NoHandTracker()
    live.frame_timeout, live._timeout, live.rate_hz = 1.0, 5.0, 30.0
    live.pace, live.clock = FramePace(30.0, 30), lambda: next(arrivals)
    seen = []
    for _ in range(3):
        live.read(0.0)
        seen.append(live.missed)
    live.resume()  # the loop paused: the time until the next read is no frames dropped
    for _ in range(2):
        live.read(0.0)
        seen.append(live.missed)
    assert seen == [0, 0, 1, 0, 4]

    class Numbered(Frames):  # the camera's own numbers: it made 1, 2, 4, 7 (none between)
        def __init__(self, number):
            self.number = number

        def get_frame_number(self):
            return self.number

    numbers = iter([1, 2, 4, 7])
    live.pipeline.wait_for_frames = lambda timeout_ms: Numbered(next(numbers))
    arrivals, live.pace = iter([0.0, 0.0667, 0.1333, 0.3]), FramePace(30.0, 30)
    seen = []
    for _ in range(4):
        live.read(0.0)
        seen.append((live.missed, live.unmade))
    assert seen == [(0, 0), (1, 1), (1, 0), (4, 2)]


def test_a_replayed_recording_gives_the_frame_nearest_each_sample_and_a_dropped_one_as_missing(
    tmp_path,
):
    """Frames timed as they arrived, up to 8 ms off their period, and frame slot 10 dropped: each
    sample is its own frame (none given twice, none skipped) and slot 10 is missing.  Reading the
    latest frame at or before each sample gave a late frame's predecessor twice."""
    from camera_session import TableTracker

    from hrc_viz.perception.recording import Recording, RecordingSource

    rng = np.random.default_rng(1)
    slots = np.array([k for k in range(30) if k != 10])
    jitter = rng.uniform(-0.008, 0.008, len(slots))
    jitter[0] = 0.0
    n = len(slots)
    frames = np.broadcast_to(np.arange(n, dtype=np.uint8)[:, None, None, None], (n, 4, 4, 3))
    cam = Camera.identity_pose(intrinsic_matrix(600, 600, 2, 2))
    rec = Recording(frames.copy(), np.zeros((n, 4, 4), np.uint16), 0.001, cam, slots / 30 + jitter)
    positions = np.stack([slots, np.zeros(n), np.zeros(n)], axis=1).astype(float)  # x: its slot
    source = RecordingSource(rec, TableTracker(positions), rate_hz=30.0)
    got = [source.read(k / 30) for k in range(30)]
    assert got[10] is None
    assert [int(g[0]) for k, g in enumerate(got) if k != 10] == slots.tolist()
    assert (jitter > 0).sum() >= 10  # late frames enough for the old rule to repeat some
