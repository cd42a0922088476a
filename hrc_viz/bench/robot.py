"""Benchmark rows of the robot: one warm-started IK control step along a taught rollout, forward kinematics."""

from __future__ import annotations

from hrc_viz.bench import Row, bench, median_time
from hrc_viz.config import default_config
from hrc_viz.robot import IKSolver, Panda, taught_motions


@bench("robot")
def robot_rows() -> list[Row]:
    cfg = default_config()
    panda = Panda.from_config(cfg)
    ik = IKSolver(panda, cfg.robot)
    motions = taught_motions(cfg)
    _, y, o = motions.to_slot[0].rollout(1.0 / cfg.control.rate_hz)
    moving = range(100, len(y) - 300)  # samples where the target moves (one IK iteration or more)
    q0 = ik.solve(panda.q_rest, y[moving[0] - 1], o[moving[0] - 1]).q
    state = {"q": q0, "k": moving[0]}

    def ik_step() -> None:
        k = state["k"]
        state["q"] = ik.step(state["q"], y[k], o[k], 1.0 / cfg.control.rate_hz).q
        state["k"] = k + 1 if k + 1 < moving[-1] else moving[0]
        if state["k"] == moving[0]:
            state["q"] = q0

    step = median_time(ik_step, number=len(moving) // 4)
    fk = median_time(lambda: panda.tcp_pose(q0), number=2000)
    visual = median_time(lambda: panda.visual_poses(q0), number=500)
    return [
        Row("ik_step (1 kHz tracking, warm-started)", step * 1e6, "us", "<= 100 us"),
        Row("tcp_pose (forward kinematics)", fk * 1e6, "us"),
        Row("visual_poses (11 meshes)", visual * 1e6, "us"),
    ]
