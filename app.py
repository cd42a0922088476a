"""hrc_viz entry point: ``python app.py [--config FILE] [--headless] [--replay FILE] [--port N]`` -> http://localhost:8080.

Until the supervisor lands, the loop is the episode of ``hrc_viz.scripted``:
the shipped LSTM (``intent.model_path``) predicts the worker's slot as the
hand moves, and the robot's DMPs switch and slow down; the web page plays the
episodes of the replay file (the shipped demo recordings by default).
"""

from __future__ import annotations

import argparse
import socket
import sys
import time

from pathlib import Path

from hrc_viz.config import ConfigError, load_config
from hrc_viz.data import DatasetError, load
from hrc_viz.scripted import event_lines, run_episode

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


def episodes(cfg, replay, trajectory: int | None, predictor=None, robot_factory=None):
    """Yield ``(name, result)`` for each recording of ``replay`` (or one), run as an episode.

    ``robot_factory()``, if given, makes the robot each episode commands (a fresh one at the pick pose).
    """
    indices = range(len(replay)) if trajectory is None else [trajectory]
    for j in indices:
        robot = robot_factory() if robot_factory else None
        yield f"trajectory {j} ({replay.class_names[replay.labels[j]]})", run_episode(
            cfg, human_slot=int(replay.labels[j]), hand=replay.trajectory(j), predictor=predictor, robot=robot
        )


def load_predictor(path: Path, n_slots: int):
    """The streaming intention model at ``path``; raises ``ValueError`` if it does not fit the workcell."""
    from hrc_viz.intent.streaming import StreamingPredictor

    predictor = StreamingPredictor.from_checkpoint(path)
    if predictor.n_classes != n_slots:
        raise ValueError(f"{path} predicts {predictor.n_classes} classes but the workcell has {n_slots} slots")
    return predictor


def serve(cfg, port: int, replay, predictor) -> None:
    import viser

    from hrc_viz.robot import Panda, Pose, SimulatedPanda, taught_motions
    from hrc_viz.ui.robot_view import RobotView
    from hrc_viz.ui.scene import WorkcellScene
    from hrc_viz.workcell import Workcell

    panda = Panda.from_config(cfg)
    motions = taught_motions(cfg)
    start = Pose(motions.pick_position, motions.pick_orientation)
    server = viser.ViserServer(host=cfg.app.host, port=port, label="hrc_viz")
    scene = WorkcellScene(server, Workcell.from_config(cfg.workcell))
    robot_view = RobotView(server, panda, SimulatedPanda(cfg, start, panda=panda).state().q)
    print(f"hrc_viz: open http://localhost:{port} (Ctrl+C to stop)", flush=True)
    while True:
        for _, result in episodes(cfg, replay, None, predictor, lambda: SimulatedPanda(cfg, start, panda=panda)):
            play(scene, robot_view, result, cfg.camera.rate_hz)
            time.sleep(1.0)


def play(scene, robot_view, result, rate_hz: float) -> None:
    """Show one episode in real time."""
    from hrc_viz.policy import Occupant

    goal_changes = [
        (e["t"], e["to"] if e["event"] == "switch" else e["slot"])
        for e in result.events
        if e["event"] in ("robot_goal", "switch")
    ]
    period = 1.0 / rate_hz
    free = [Occupant.FREE] * scene.cell.n_slots  # occupancy arrives with the supervisor
    for i, (tcp, hand) in enumerate(zip(result.tcp, result.hand)):
        goal = [g for tg, g in goal_changes if tg <= i * period][-1]
        scene.update(tcp, hand, goal, free)
        robot_view.update(result.joints[i])
        time.sleep(period)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", metavar="FILE", help="YAML laid over the shipped config.yaml")
    parser.add_argument("--headless", action="store_true", help="run the loop without the web UI and print events")
    parser.add_argument("--port", type=int, help="web port (default: app.port in config, 8080)")
    parser.add_argument("--replay", metavar="FILE", help=f"dataset file to replay (default: {DEMO.relative_to(DEMO.parents[1])})")
    parser.add_argument("--trajectory", type=int, help="headless: replay only this trajectory index")
    parser.add_argument("--model", metavar="MODEL.pt", help="intention model (default: intent.model_path in config)")
    parser.add_argument("--no-model", action="store_true", help="announce the recorded slot instead of predicting it")
    args = parser.parse_args(argv)
    try:
        cfg = load_config(args.config)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    try:
        replay = load(args.replay or DEMO)
    except DatasetError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if replay.n_classes != len(cfg.workcell.slots):
        print(f"error: {args.replay or DEMO} has {replay.n_classes} classes but the workcell has "
              f"{len(cfg.workcell.slots)} slots", file=sys.stderr)
        return 2
    if args.trajectory is not None and not 0 <= args.trajectory < len(replay):
        print(f"error: --trajectory {args.trajectory} out of range 0..{len(replay) - 1}", file=sys.stderr)
        return 2
    predictor = None
    if not args.no_model:
        model_path = Path(args.model) if args.model else ROOT / cfg.intent.model_path
        try:
            predictor = load_predictor(model_path, len(cfg.workcell.slots))
        except ValueError as exc:
            print(f"error: {exc} (use --no-model to run without intention recognition)", file=sys.stderr)
            return 2
    if args.headless:
        for name, result in episodes(cfg, replay, args.trajectory, predictor):
            if args.trajectory is not None:
                print(event_lines(result))
            print(f"{name}: {result.summary()}")
        return 0
    port = args.port or cfg.app.port
    if not port_is_free(cfg.app.host, port):
        print(f"error: port {port} is already in use; pick another with --port N", file=sys.stderr)
        return 2
    try:
        serve(cfg, port, replay, predictor)
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
