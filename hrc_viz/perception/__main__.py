"""CLI: ``python -m hrc_viz.perception {calibrate,record,track,capture}``.

calibrate IMAGES... --board 9x6 --square 0.025 --out camera.yaml   (the last image's board is the world frame)
track RECORDING --out traj.npz [--label SLOT | --segment] [--subject S]   (an RGB-D recording -> dataset
                                   trajectories: the whole recording, or each reach in it; data merge joins files)
capture --camera camera.yaml --seconds S --out traj.npz [...]     (the same, live from a RealSense)
record --camera camera.yaml --seconds S --out REC.npz            (a RealSense's frames -> an RGB-D recording,
                                   for track and for python app.py --frames)
"""

from __future__ import annotations

import argparse
import sys

import cv2

from hrc_viz.cli import run_command


def _board(text: str) -> tuple[int, int]:
    try:
        cols, rows = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--board must be COLSxROWS inner corners, e.g. 9x6; got {text!r}"
        ) from None
    if cols < 2 or rows < 2:
        raise argparse.ArgumentTypeError(f"--board needs at least 2x2 inner corners, got {text!r}")
    return cols, rows


def cmd_calibrate(args) -> int:
    from hrc_viz.perception.calibration import calibrate

    images = []
    for name in args.images:
        image = cv2.imread(name)
        if image is None:
            print(f"error: {name}: not an image file OpenCV can read", file=sys.stderr)
            return 2
        images.append(image)
    result = calibrate(images, args.board, args.square, names=list(args.images))
    result.save(args.out)
    A = result.camera.A
    print(f"{result.n_images} boards; reprojection error {result.rms:.3f} px (RMS)")
    print(
        f"alpha {A[0, 0]:.2f} px, beta {A[1, 1]:.2f} px, u0 {A[0, 2]:.2f} px, v0 {A[1, 2]:.2f} px"
    )
    print(
        f"world origin in the camera frame: {result.camera.t.round(4).tolist()} m; wrote {args.out}"
    )
    return 0


def _reach_options(args, n_slots: int, default_rate: float) -> float:
    """Check track's and capture's --label, --segment, --subject, --rate; return the rate."""
    import numpy as np

    if args.segment and args.label is not None:
        raise ValueError("--segment labels each reach with the slot it went to; leave out --label")
    if args.label is None:
        args.label = 0
    if not 0 <= args.label < n_slots:
        raise ValueError(f"--label {args.label} out of range 0..{n_slots - 1}")
    if args.subject is not None and args.subject < 0:
        raise ValueError(f"--subject {args.subject}: a person id is >= 0")
    rate = default_rate if args.rate is None else args.rate
    if not (rate > 0 and np.isfinite(rate)):
        raise ValueError(f"--rate {rate}: a rate is a positive number of Hz")
    return rate


def _write_reaches(args, cfg, what: str, timestamps, positions, rate: float) -> int:
    """Tracked ``positions`` at frame ``timestamps`` -> ``args.out`` (one reach or each), said."""
    import numpy as np

    from hrc_viz.perception.recording import tracked_dataset

    names = [s.name for s in cfg.workcell.slots]
    found = int(np.all(np.isfinite(positions), axis=1).sum())
    if found < 2:
        raise ValueError(
            f"{what}: the fingertip was found in {found} of {len(positions)} frames; need 2"
        )
    segment = None
    if args.segment:
        from hrc_viz.onset import OnsetDetector
        from hrc_viz.workcell import Workcell

        cell = Workcell.from_config(cfg.workcell)
        segment = (OnsetDetector.from_config(cell, cfg.onset, rate), cell)
    ds = tracked_dataset(timestamps, positions, args.label, names, rate, args.subject, segment)
    ds.save(args.out)
    frame_rate = 1.0 / float(np.median(np.diff(timestamps)))
    print(
        f"fingertip found in {found} of {len(positions)} frames (the rest are missing samples, NaN); "
        f"frames at {frame_rate:.4g} Hz (median), resampled to {rate:g} Hz"
    )
    if segment is not None:
        slots = ", ".join(f"{names[k]} {int(np.sum(ds.labels == k))}" for k in range(len(names)))
        print(f"{len(ds)} reaches, from onset to cessation as the supervisor sees them: {slots}")
    print(
        f"wrote {args.out}: {len(ds)} trajector{'y' if len(ds) == 1 else 'ies'}, {len(ds.positions)} samples"
    )
    if segment is None:  # the whole recording, rests and all, as one reach
        from hrc_viz.data.trim import rest_note

        if note := rest_note(ds, str(args.out)):
            print(
                f"{note}; or track {what} again with --segment, which cuts each reach at onset and cessation"
            )
    return 0


def cmd_track(args) -> int:
    from hrc_viz.config import load_config
    from hrc_viz.perception.hand import HandTracker
    from hrc_viz.perception.recording import load_recording, track_recording

    cfg = load_config(args.config)
    rate = _reach_options(args, len(cfg.workcell.slots), cfg.camera.rate_hz)
    recording = load_recording(args.recording)
    positions = track_recording(recording, HandTracker(recording.camera))
    return _write_reaches(args, cfg, str(args.recording), recording.timestamps, positions, rate)


MAX_CAPTURE_S = 3600.0  # s: an hour of fingertip positions is a few MB


def cmd_capture(args) -> int:
    from hrc_viz.config import load_config
    from hrc_viz.perception.hand import PerceptionError
    from hrc_viz.perception.recording import capture, open_realsense

    cfg = load_config(args.config)
    rate = _reach_options(args, len(cfg.workcell.slots), cfg.camera.rate_hz)
    if not 0 < args.seconds <= MAX_CAPTURE_S:
        raise ValueError(f"--seconds {args.seconds}: give 0 < seconds <= {MAX_CAPTURE_S:g}")
    source = open_realsense(args.camera, int(round(cfg.camera.rate_hz)))
    try:
        print(
            f"capturing {args.seconds:g} s from the camera (Ctrl-C ends it early, keeping what it has)"
        )
        timestamps, positions = capture(source, args.seconds)
    except PerceptionError:
        raise  # the source's own message names what happened
    except RuntimeError as exc:
        raise PerceptionError(f"the RealSense stopped giving frames: {exc}") from None
    finally:
        source.close()
    return _write_reaches(args, cfg, "the camera", timestamps, positions, rate)


MAX_RECORD_S = 60.0  # s: 640 x 480 colour and depth at 30 Hz is 2.8 GB a minute in memory


def cmd_record(args) -> int:
    from hrc_viz.config import load_config
    from hrc_viz.perception.recording import open_realsense, record

    cfg = load_config(args.config)
    if not 0 < args.seconds <= MAX_RECORD_S:
        raise ValueError(
            f"--seconds {args.seconds}: give 0 < seconds <= {MAX_RECORD_S:g} (the frames are kept "
            "in memory, 2.8 GB a minute; record several files for a longer session)"
        )
    source = open_realsense(args.camera, int(round(cfg.camera.rate_hz)), track=False)
    try:
        print(
            f"recording {args.seconds:g} s from the camera (Ctrl-C ends it early, keeping what it has)"
        )
        rec = record(source, args.seconds)
    finally:
        source.close()
    print(f"writing {args.out} ({len(rec)} frames: about as long as they took) ...", flush=True)
    rec.save(args.out)
    h, w = rec.color.shape[1:3]
    span = float(rec.timestamps[-1])
    print(
        f"recorded {len(rec)} frames ({w} x {h}) in {span:.1f} s, {rec.rate_hz:.1f} Hz median: "
        f"wrote {args.out}"
    )
    print(
        f"next: python -m hrc_viz.perception track {args.out} --segment --subject S --out "
        f"reaches.npz, or play it as the camera: python app.py --frames {args.out}"
    )
    return 0


def _live_arguments(p, seconds: str) -> None:
    """capture's and record's camera options."""
    p.add_argument("--camera", required=True, metavar="camera.yaml", help="from calibrate")
    p.add_argument("--seconds", required=True, type=float, help=seconds)


def _reach_arguments(p) -> None:
    """track's and capture's options for what is written."""
    p.add_argument("--out", required=True, metavar="OUT.npz")
    p.add_argument(
        "--label", type=int, help="slot index of the reach, the whole recording (default 0)"
    )
    p.add_argument(
        "--segment",
        action="store_true",
        help="cut the recording into its reaches, from the start area to the goal area (as the "
        "supervisor's onset and cessation), each labelled with the slot it went to",
    )
    p.add_argument(
        "--subject",
        type=int,
        metavar="S",
        help="who made the reach, a person id (train holds out whole people with it)",
    )
    p.add_argument(
        "--rate",
        type=float,
        metavar="HZ",
        help="resample to HZ at the frames' timestamps (default camera.rate_hz), the rate "
        "the other files of a dataset have",
    )


def main(argv: list[str] | None = None) -> int:
    from hrc_viz.perception.calibration import CalibrationError
    from hrc_viz.perception.hand import PerceptionError
    from hrc_viz.perception.recording import RecordingError

    parser = argparse.ArgumentParser(
        prog="python -m hrc_viz.perception", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--config", metavar="FILE", help="YAML laid over the shipped config.yaml")
    sub = parser.add_subparsers(dest="command", required=True)
    cal = sub.add_parser("calibrate", help="Zhang calibration from chessboard images")
    cal.add_argument("images", nargs="+", metavar="IMAGE")
    cal.add_argument(
        "--board", type=_board, default=(9, 6), help="inner corners COLSxROWS (default 9x6)"
    )
    cal.add_argument(
        "--square", type=float, default=0.025, help="square edge in metres (default 0.025)"
    )
    cal.add_argument("--out", required=True, metavar="camera.yaml")
    tr = sub.add_parser("track", help="an RGB-D recording -> a trajectory in the dataset format")
    tr.add_argument("recording", metavar="RECORDING.npz")
    cap = sub.add_parser(
        "capture",
        help="the live camera's fingertip for SECONDS -> a dataset (an Intel RealSense)",
        description="Track the fingertip live (MediaPipe on the RealSense's colour and aligned "
        "depth, in the world frame of --camera, a file of calibrate) for --seconds, and write "
        "what track writes for a recording; no frame is kept. Ctrl-C ends it early.",
    )
    _live_arguments(cap, "how long to capture")
    for p in (tr, cap):
        _reach_arguments(p)
    rec = sub.add_parser(
        "record",
        help="the live camera's frames for SECONDS -> an RGB-D recording (an Intel RealSense)",
        description="Record the RealSense's colour and aligned depth frames with the calibration "
        "of --camera (a file of calibrate), each frame timed when it arrives, for track and for "
        "python app.py --frames. No MediaPipe is needed. Ctrl-C ends it early.",
    )
    _live_arguments(rec, f"how long to record (at most {MAX_RECORD_S:g})")
    rec.add_argument("--out", required=True, metavar="REC.npz")
    args = parser.parse_args(argv)
    commands = {
        "calibrate": cmd_calibrate,
        "track": cmd_track,
        "capture": cmd_capture,
        "record": cmd_record,
    }
    errors = (CalibrationError, PerceptionError, RecordingError, ValueError)
    return run_command(lambda: commands[args.command](args), *errors)


if __name__ == "__main__":
    raise SystemExit(main())
