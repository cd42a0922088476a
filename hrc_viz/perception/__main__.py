"""CLI: ``python -m hrc_viz.perception {calibrate,track}``.

calibrate IMAGES... --board 9x6 --square 0.025 --out camera.yaml   (the last image's board is the world frame)
track RECORDING --out traj.npz [--label SLOT | --segment] [--subject S]   (an RGB-D recording -> dataset
                                   trajectories: the whole recording, or each reach in it; data merge joins files)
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


def cmd_track(args) -> int:
    import numpy as np

    from hrc_viz.config import load_config
    from hrc_viz.perception.hand import HandTracker
    from hrc_viz.perception.recording import load_recording, track_recording, tracked_dataset

    cfg = load_config(args.config)
    names = [s.name for s in cfg.workcell.slots]
    if args.segment and args.label is not None:
        print(
            "error: --segment labels each reach with the slot it went to; leave out --label",
            file=sys.stderr,
        )
        return 2
    if args.label is None:
        args.label = 0
    if not 0 <= args.label < len(names):
        print(f"error: --label {args.label} out of range 0..{len(names) - 1}", file=sys.stderr)
        return 2
    if args.subject is not None and args.subject < 0:
        print(f"error: --subject {args.subject}: a person id is >= 0", file=sys.stderr)
        return 2
    rate = cfg.camera.rate_hz if args.rate is None else args.rate
    if not (rate > 0 and np.isfinite(rate)):
        print(f"error: --rate {rate}: a rate is a positive number of Hz", file=sys.stderr)
        return 2
    recording = load_recording(args.recording)
    tracker = HandTracker(recording.camera)
    positions = track_recording(recording, tracker)
    found = int(np.all(np.isfinite(positions), axis=1).sum())
    if found < 2:
        print(
            f"error: {args.recording}: the fingertip was found in {found} of {len(recording)} frames; need 2",
            file=sys.stderr,
        )
        return 2
    segment = None
    if args.segment:
        from hrc_viz.onset import OnsetDetector
        from hrc_viz.workcell import Workcell

        cell = Workcell.from_config(cfg.workcell)
        segment = (OnsetDetector.from_config(cell, cfg.onset), cell)
    ds = tracked_dataset(recording, positions, args.label, names, rate, args.subject, segment)
    ds.save(args.out)
    print(
        f"fingertip found in {found} of {len(recording)} frames (the rest are missing samples, NaN); "
        f"frames at {recording.rate_hz:.4g} Hz (median), resampled to {rate:g} Hz"
    )
    if segment is not None:
        slots = ", ".join(f"{names[k]} {int(np.sum(ds.labels == k))}" for k in range(len(names)))
        print(f"{len(ds)} reaches, from onset to cessation as the supervisor sees them: {slots}")
    print(
        f"wrote {args.out}: {len(ds)} trajector{'y' if len(ds) == 1 else 'ies'}, {len(ds.positions)} samples"
    )
    return 0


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
    tr.add_argument("--out", required=True, metavar="traj.npz")
    tr.add_argument(
        "--label", type=int, help="slot index of the reach, the whole recording (default 0)"
    )
    tr.add_argument(
        "--segment",
        action="store_true",
        help="cut the recording into its reaches, from the start area to the goal area (as the "
        "supervisor's onset and cessation), each labelled with the slot it went to",
    )
    tr.add_argument(
        "--subject",
        type=int,
        metavar="S",
        help="who made the reach, a person id (train holds out whole people with it)",
    )
    tr.add_argument(
        "--rate",
        type=float,
        metavar="HZ",
        help="resample to HZ at the frames' timestamps (default camera.rate_hz), the rate "
        "the other files of a dataset have",
    )
    args = parser.parse_args(argv)
    commands = {"calibrate": cmd_calibrate, "track": cmd_track}
    errors = (CalibrationError, PerceptionError, RecordingError, ValueError)
    return run_command(lambda: commands[args.command](args), *errors)


if __name__ == "__main__":
    raise SystemExit(main())
