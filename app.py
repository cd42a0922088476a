"""hrc_viz entry point: ``python app.py [--config FILE] [--headless] [--replay FILE] [--port N]`` -> http://localhost:8080.

The supervisor (``hrc_viz.supervisor``) runs the worker of the replay file
(the shipped demo recordings by default) against the simulated Panda: the
shipped LSTM (``intent.model_path``) predicts the worker's slot as the hand
moves, the robot's DMPs switch away and slow down near the hand, and both
fill the casting model.  ``--headless`` prints what happened instead of
serving the web page.  ``--camera camera.yaml`` (a live RealSense) or
``--frames REC.npz`` (an RGB-D recording) makes the fingertip the camera
tracks the worker's hand.
"""

from __future__ import annotations

import argparse
import socket
from pathlib import Path

import numpy as np

from hrc_viz.cli import run_command
from hrc_viz.config import load_config
from hrc_viz.data import load
from hrc_viz.data.cell_frame import hand_frame_problem
from hrc_viz.intent.shipped import shipped_models
from hrc_viz.perception.hand import PerceptionError
from hrc_viz.robot.franky import RobotError, parse_robot_url
from hrc_viz.supervisor import Supervisor, event_lines, finish, run, summary
from hrc_viz.supervisor.intent import rate_problem
from hrc_viz.supervisor.replay import reach_report, replay_session, seen_reach_report
from hrc_viz.workcell import Workcell, slot_names_note, slot_order_problem

ROOT = Path(__file__).resolve().parent
DEMO = ROOT / "assets" / "demo_recordings.npz"


def port_is_free(host: str, port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((host, port))
        except OSError:
            return False
    return True


def serve(
    cfg,
    port: int,
    replay_path: Path,
    replay,
    model_files: dict[str, Path],
    model: str,
    robot=None,
    camera=None,
    camera_label: str = "",
) -> None:
    from hrc_viz.ui.web import WebApp

    def shown(path: Path) -> str:  # paths under the project as the README writes them
        path = path.resolve()
        return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)

    candidates = [replay_path, DEMO, *sorted((ROOT / "data").glob("split_*/test.npz"))]
    files = list(dict.fromkeys(shown(p) for p in candidates))
    app = WebApp(
        cfg,
        port,
        replay,
        shown(replay_path),
        model_files,
        files,
        model=model,
        robot=robot,
        camera=camera,
        camera_label=camera_label,
    )
    print(f"hrc_viz: open http://localhost:{port} (Ctrl+C to stop)", flush=True)
    app.serve_forever()


def _franky(cfg, host: str):
    """The Franka at ``host``, moved to the taught pick pose (RobotError if it cannot be used)."""
    from hrc_viz.robot import Pose, taught_motions
    from hrc_viz.robot.franky import FrankyRobot

    motions = taught_motions(cfg)
    print(f"hrc_viz: connecting to the Franka at {host} ...", flush=True)
    robot = FrankyRobot(host, cfg, Pose(motions.pick_position, motions.pick_orientation))
    print(f"hrc_viz: connected to {robot.label}; the arm is at the pick pose", flush=True)
    return robot


def _camera(cfg, args: argparse.Namespace):
    """The camera hand source of ``--camera`` (a live RealSense) or ``--frames`` (a recording), or None."""
    if args.camera:
        from hrc_viz.perception.recording import open_realsense

        print(f"hrc_viz: starting the RealSense ({args.camera}) ...", flush=True)
        return open_realsense(args.camera, int(round(cfg.camera.rate_hz)))
    if args.frames:
        from hrc_viz.perception import hand
        from hrc_viz.perception.recording import RecordingSource, load_recording

        recording = load_recording(args.frames)
        tracker = hand.HandTracker(recording.camera)
        return RecordingSource(recording, tracker, rate_hz=cfg.camera.rate_hz)
    return None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", metavar="FILE", help="YAML laid over the shipped config.yaml")
    parser.add_argument(
        "--headless", action="store_true", help="run the loop without the web UI and print events"
    )
    parser.add_argument("--port", type=int, help="web port (default: app.port in config, 8080)")
    parser.add_argument(
        "--replay",
        metavar="FILE",
        help=f"dataset file to replay (default: {DEMO.relative_to(DEMO.parents[1])})",
    )
    parser.add_argument(
        "--trajectory", type=int, help="headless: replay only this trajectory index"
    )
    parser.add_argument(
        "--model",
        metavar="MODEL.pt",
        help="intention model: a network's file or a fitted baseline's (python -m hrc_viz.intent "
        "train --arch end-point ...; default: intent.model_path in config)",
    )
    parser.add_argument(
        "--no-model",
        action="store_true",
        help="no intention recognition: a fixed plan, slow-down only",
    )
    parser.add_argument(
        "--oracle",
        action="store_true",
        help="intention known from onset (the recorded slot), for comparison",
    )
    parser.add_argument(
        "--robot",
        metavar="franky://HOST",
        help="drive a Franka (real, or franky-sim: make sim) at HOST through franky instead of the "
        "simulated Panda (README: Driving a Franka)",
    )
    hand = parser.add_mutually_exclusive_group()
    hand.add_argument(
        "--camera",
        metavar="CAMERA.yaml",
        help="the worker's hand from a live Intel RealSense, calibrated by `python -m "
        "hrc_viz.perception calibrate` (README: A camera as the hand)",
    )
    hand.add_argument(
        "--frames",
        metavar="REC.npz",
        help="the worker's hand from an RGB-D recording, tracked as a live camera's frames",
    )
    parser.add_argument(
        "--seconds",
        type=float,
        help="headless with --camera: stop after this many seconds (default: Ctrl+C)",
    )
    parser.add_argument(
        "--export-viser",
        metavar="OUT.viser",
        help="record the replay (or --trajectory J) as a .viser file and a self-contained OUT.html, then exit",
    )
    args = parser.parse_args(argv)
    # ConfigError, DatasetError and bad model files are ValueErrors; RobotError: the Franka;
    # PerceptionError: the camera (or MediaPipe missing)
    return run_command(lambda: _run(args), ValueError, RobotError, PerceptionError)


def _run(args: argparse.Namespace) -> int:
    import torch

    # The loop's models see one sample at a time: torch's second thread only waits on the first
    # (the shipped LSTM's update took 8 ms, 38 ms at the 90th percentile, with two threads on
    # this 2-core machine; 4.7 and 5.4 ms with one), and a Franka's stream waits on the loop
    torch.set_num_threads(1)
    cfg = load_config(args.config)
    n_slots = len(cfg.workcell.slots)
    replay = load(args.replay or DEMO)
    if replay.n_classes != n_slots:
        raise ValueError(
            f"{args.replay or DEMO} has {replay.n_classes} classes but the workcell has {n_slots} slots"
        )
    slots = [slot.name for slot in cfg.workcell.slots]  # the replay's labels are its slots
    if problem := slot_order_problem(replay.class_names, slots, str(args.replay or DEMO)):
        raise ValueError(problem)
    if note := slot_names_note(replay.class_names, slots, str(args.replay or DEMO)):
        print(note, flush=True)
    cell = Workcell.from_config(cfg.workcell)
    if problem := hand_frame_problem(replay, cell, str(args.replay or DEMO)):
        raise ValueError(problem)
    if args.trajectory is not None and not 0 <= args.trajectory < len(replay):
        raise ValueError(f"--trajectory {args.trajectory} out of range 0..{len(replay) - 1}")
    predictor = None  # loaded in every mode, so that a bad model file is refused at once
    if not (args.no_model or args.oracle):
        model_path = Path(args.model) if args.model else ROOT / cfg.intent.model_path
        predictor = _load_model(model_path, n_slots, cfg)
        # the hand the run starts with: the camera's (live or recorded) or the replayed recordings'
        hand_hz = cfg.camera.rate_hz if (args.camera or args.frames) else replay.rate_hz
        if problem := rate_problem(predictor.rate_hz, hand_hz, str(model_path)):
            raise ValueError(f"{problem} (use --no-model to run without intention recognition)")
    host = parse_robot_url(args.robot) if args.robot else None
    if host is not None and args.export_viser:
        raise ValueError("--export-viser records the simulated Panda; leave out --robot")
    _check_camera_options(args)
    if args.headless and (args.camera or args.frames):
        return _headless_camera(cfg, args, predictor, host)
    if args.headless:
        indices = range(len(replay)) if args.trajectory is None else [args.trajectory]
        robot = _franky(cfg, host) if host else None
        try:
            supervisor, source = replay_session(
                cfg, replay, indices, predictor, oracle=args.oracle, robot=robot
            )
            run(supervisor, source, duration=1e9)
            rest = np.array(cfg.workcell.start_area.center)
            finish(supervisor, rest, 1.0 / source.rate_hz)  # the robot's last cycle
        finally:
            if robot is not None:
                robot.close()
        if args.trajectory is not None:
            print(event_lines(supervisor.events))
        print("\n".join(reach_report(supervisor, source, replay)))
        print(summary(supervisor))
        return 0
    model_files = shipped_models()
    model = "none" if args.no_model else "oracle" if args.oracle else "lstm"
    if args.model:
        model_files = {Path(args.model).stem: Path(args.model), **model_files}
        model = Path(args.model).stem
    if args.export_viser:
        from hrc_viz.ui.export import export_replay

        out, html, seconds = export_replay(
            cfg,
            replay,
            str(args.replay or DEMO.relative_to(ROOT)),
            args.trajectory,
            model_files,
            model,
            Path(args.export_viser),
        )
        size = out.stat().st_size / 1e6
        print(f"wrote {out} ({size:.1f} MB, {seconds:.1f} s) and {html}: open {html} in a browser")
        return 0
    port = args.port or cfg.app.port
    if not port_is_free(cfg.app.host, port):
        raise ValueError(f"port {port} is already in use; pick another with --port N")
    camera = _camera(cfg, args)
    try:
        robot = _franky(cfg, host) if host else None
        try:
            replay_path = Path(args.replay) if args.replay else DEMO
            label = args.camera or args.frames or ""
            serve(cfg, port, replay_path, replay, model_files, model, robot, camera, label)
        except KeyboardInterrupt:
            pass
        finally:
            if robot is not None:
                robot.close()
    finally:
        if camera is not None:
            camera.close()
    return 0


def _check_camera_options(args: argparse.Namespace) -> None:
    given = "--camera" if args.camera else "--frames" if args.frames else None
    if given is None:
        if args.seconds is not None:
            raise ValueError("--seconds is for --headless with --camera")
        return
    if args.oracle:
        raise ValueError(
            f"--oracle needs a replay's recorded slots; with {given} nothing knows where the hand "
            "is going"
        )
    if args.trajectory is not None:
        raise ValueError(f"--trajectory picks a reach of the replay; leave it out with {given}")
    if args.export_viser:
        raise ValueError(f"--export-viser records the replay; leave out {given}")
    if args.seconds is not None and not (args.headless and args.camera and args.seconds > 0):
        raise ValueError(
            "--seconds S (S > 0) is for --headless with --camera: a recording ends by itself"
        )


def _headless_camera(cfg, args: argparse.Namespace, predictor, host: str | None) -> int:
    """The supervisor on the camera's hand until the recording ends, --seconds pass or Ctrl+C."""
    camera = _camera(cfg, args)
    try:
        robot = _franky(cfg, host) if host else None
        try:
            supervisor = Supervisor(cfg, predictor=predictor, robot=robot)
            if args.camera:
                print("hrc_viz: the camera's hand drives the cell (Ctrl+C stops)", flush=True)
            try:
                run(supervisor, camera, duration=args.seconds or 1e9)
            except KeyboardInterrupt:
                pass
            if robot is None:  # the simulated robot ends its cycle, for the summary; a real
                rest = np.array(cfg.workcell.start_area.center)  # arm stops where it is: the
                finish(supervisor, rest, 1.0 / camera.rate_hz)  # worker's hand is not seen now
        finally:
            if robot is not None:
                robot.close()
    finally:
        camera.close()
    names = [s.name for s in cfg.workcell.slots]
    print("\n".join(seen_reach_report(supervisor, names)) or "no reach seen")
    print(summary(supervisor))
    return 0


def _load_model(path: Path, n_slots: int, cfg):
    from hrc_viz.intent.streaming import (
        file_baseline_note,
        file_slot_note,
        file_start_note,
        open_model,
    )

    try:  # a network, or a fitted baseline (python -m hrc_viz.intent train --arch end-point ...)
        predictor = open_model(
            path, n_slots, Workcell.from_config(cfg.workcell), cfg.intent.rule_probabilities
        )
    except ValueError as exc:
        raise ValueError(f"{exc} (use --no-model to run without intention recognition)") from exc
    if note := file_baseline_note(path, None, cfg.intent.rule_probabilities):
        print(note, flush=True)  # it runs: always sure of the slot it names, or with its p
    if note := file_start_note(path, cfg.onset.rest_lookback):
        print(note, flush=True)  # it runs, but on reaches that begin unlike those it learnt from
    if note := file_slot_note(path, Workcell.from_config(cfg.workcell)):
        print(note, flush=True)  # it runs, each class taken as the slot of its index
    return predictor


if __name__ == "__main__":
    raise SystemExit(main())
