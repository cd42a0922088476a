"""The web app's loop thread without a browser: commands through the queue, the virtual hand, replay controls."""

from __future__ import annotations

import re
import threading
import time

import numpy as np
import pytest

from hrc_viz.config import default_config
from hrc_viz.data import load
from hrc_viz.robot import Pose, SimulatedPanda, taught_motions
from hrc_viz.robot.franky import RobotError
from hrc_viz.safety import minimum_jerk
from hrc_viz.ui.loop import AppLoop

CFG = default_config()
DEMO = "assets/demo_recordings.npz"


def make_loop(**kwargs) -> AppLoop:
    from hrc_viz.intent.streaming import StreamingPredictor

    predictors = {"lstm": lambda: StreamingPredictor.from_checkpoint("models/lstm.pt")}
    return AppLoop(CFG, load(DEMO), DEMO, predictors, with_robot=False, **kwargs)


def wait_until_paused(loop: AppLoop, timeout: float = 60.0) -> None:
    """Until the running loop stops playing (an error paused it), or ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while loop.state.playing and time.monotonic() < deadline:
        time.sleep(0.05)


def drain_and_tick(loop: AppLoop, n: int = 1) -> None:
    loop.apply_commands()
    for _ in range(n):
        loop.tick()


def test_slider_commands_reach_the_supervisor_and_bad_values_are_reported_not_fatal():
    loop = make_loop()
    loop.send("safety", 0.4, 0.08)
    drain_and_tick(loop)
    assert (loop.supervisor.safety.d_s, loop.supervisor.safety.d_u) == (0.4, 0.08)
    loop.send("safety", 0.1, 0.2)  # d_u >= d_s: refused with a message, the old values stay
    drain_and_tick(loop)
    assert loop.supervisor.safety.d_s == 0.4 and "d_u" in loop.state.message
    loop.send("reset")  # and by a reset (the replay's own restart, a seek): the slider shows them
    drain_and_tick(loop)
    assert (loop.supervisor.safety.d_s, loop.supervisor.safety.d_u) == (0.4, 0.08)
    loop.send("dmp", 6.0, 150.0)
    drain_and_tick(loop)
    assert loop.cfg.dmp.alpha_x == 6.0 and loop.motions.to_slot[0].K_p == 150.0


def drag_path(slot: int) -> np.ndarray:
    start = np.array(CFG.workcell.start_area.center)
    goal = np.array(CFG.workcell.slots[slot].position) + [0.0, 0.0, 0.03]
    s = minimum_jerk(np.linspace(0.0, 1.0, 45))[:, None]
    return np.concatenate(
        [np.repeat(start[None], 10, 0), start + (goal - start) * s, np.repeat(goal[None], 20, 0)]
    )


def test_dragging_the_virtual_hand_gives_onset_predictions_and_a_switch():
    loop = make_loop()
    loop.send("mode", "virtual hand")
    drain_and_tick(loop, 18)  # the robot picks (0.5 s) and heads for slot 1
    assert loop.supervisor.goal == 0
    for position in drag_path(1):  # the user drags the hand towards slot 2
        loop.send("hand", position)
        drain_and_tick(loop)
    kinds = [e.kind for e in loop.supervisor.events]
    assert "onset" in kinds and "prediction" in kinds and "switch" in kinds
    assert loop.state.probabilities and loop.state.trail
    # live mode: the trail is coloured by the predicted slot
    assert all(
        k == "unknown" or (isinstance(k, tuple) and k[0] == "slot") for _, k in loop.state.trail
    )


def test_replay_controls_pause_step_trajectory_and_reset():
    loop = make_loop()
    loop.send("trajectory", 3)
    drain_and_tick(loop, 60)
    assert [r[2] for r in loop.source.reaches] == [3]
    kinds = {k for _, k in loop.state.trail}
    assert kinds <= {"right", "wrong", "unknown"} and kinds & {
        "right",
        "wrong",
    }  # replay: coloured by correctness
    t = loop.supervisor.t
    loop.send("play", False)
    loop.send("step")
    loop.apply_commands()
    assert loop.supervisor.t == pytest.approx(t + 1 / 30.0) and not loop.state.playing
    loop.send("reset")
    loop.apply_commands()
    assert loop.supervisor.t == 0.0 and loop.state.trail == []
    loop.send("model", "none")
    loop.send("nonsense")
    loop.apply_commands()
    assert "unknown command" in loop.state.message


def test_the_thread_runs_the_supervisor_and_stops():
    loop = make_loop()
    loop.send("speed", 4.0)
    loop.start()
    deadline = time.monotonic() + 60.0
    while loop.supervisor.t < 1.0 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert loop.supervisor.t >= 1.0, "the loop thread did not advance the supervisor"
    loop.stop()
    assert not loop.running


class BreakingRobot(SimulatedPanda):
    """A robot of the caller's whose ``command`` raises ``error`` from its ``after``-th call on."""

    def __init__(self, error: Exception, after: int) -> None:
        motions = taught_motions(CFG)
        super().__init__(CFG, Pose(motions.pick_position, motions.pick_orientation))
        self.error, self.after, self.closed = error, after, False

    def reset(self, start: Pose) -> None:
        pass  # an external robot is brought back to the start on each reset; this one stays

    def command(self, pose: Pose) -> None:
        self.after -= 1
        if self.after < 0:
            raise self.error
        super().command(pose)

    def close(self) -> None:
        self.closed = True


@pytest.mark.parametrize(
    "error, closed, says",
    [
        (
            RobotError("Franka at 127.0.0.9: reflex; the robot is stopped"),
            False,  # a robot fault has stopped the robot itself
            r"^Franka at 127\.0\.0\.9: reflex; the robot is stopped$",
        ),
        (
            ValueError("a bug"),
            True,  # anything else: the loop stops the robot
            r"^the loop stopped on an error: ValueError: a bug; the robot is stopped$",
        ),
    ],
)
def test_an_error_in_a_tick_stops_the_loop_says_why_and_stops_the_robot(error, closed, says, capfd):
    robot = BreakingRobot(error, after=20)
    loop = make_loop(robot=robot)
    loop.send("speed", 4.0)
    loop.start()
    try:
        wait_until_paused(loop)
        assert not loop.state.playing, "the loop went on after the error"
        assert loop.running, "the loop thread died: the page would freeze without a word"
        assert re.search(says, loop.state.message), loop.state.message
        assert robot.closed is closed
        if not isinstance(error, RobotError):  # the traceback is kept
            assert "ValueError: a bug" in capfd.readouterr().err
    finally:
        loop.stop()


class Unsure:
    """An intention model that says p = 0.7 for slot 2 after every sample."""

    def reset(self) -> None:
        pass

    def update(self, c: np.ndarray) -> np.ndarray:
        return np.array([0.1, 0.7, 0.1, 0.1])


def told_slots(loop: AppLoop) -> list[int]:
    """Drag the hand to slot 2 and back to the start area: the slots the robot was told."""
    for position in [*drag_path(1), *drag_path(1)[::-1]]:
        loop.send("hand", position)
        drain_and_tick(loop)
    return [e.slot for e in loop.supervisor.events if e.kind == "prediction"]


def test_the_threshold_command_decides_what_the_robot_is_told_and_survives_a_reset():
    loop = AppLoop(CFG, load(DEMO), DEMO, {"unsure": Unsure}, with_robot=False)
    loop.send("model", "unsure")
    loop.send("mode", "virtual hand")
    loop.send("confidence", 0.8)
    loop.send("reset")
    loop.apply_commands()
    assert loop.supervisor.intent.confidence == 0.8  # kept by the reset
    assert told_slots(loop) == []  # 0.7 < 0.8: never told
    loop.send("confidence", 0.6)  # from the next sample: the next reach is told slot 2
    assert told_slots(loop) == [1]
    loop.send("confidence", 1.5)
    loop.apply_commands()
    assert "a prediction threshold is a probability, 0 to 1; got 1.5" in loop.state.message
    assert (
        loop.supervisor.intent.confidence == 0.6
        and loop.cfg.supervisor.prediction_confidence == 0.6
    )


def test_the_speed_up_command_sets_how_fast_k_tau_rises_after_a_stop_and_survives_a_reset():
    loop = make_loop()
    loop.send("mode", "virtual hand")
    loop.send("speed_up", 0.5)
    loop.send("reset")
    drain_and_tick(loop)
    sup = loop.supervisor
    assert sup.cfg.supervisor.speed_up_time == 0.5  # kept by the reset
    loop.send("hand", sup.cycle.tcp[0])  # on the TCP: the robot stops in the sample
    drain_and_tick(loop)
    assert sup.k_tau < 1e-3
    far = np.array(CFG.workcell.start_area.center)  # over d_s from the robot at pick
    loop.send("hand", far)
    ks = []
    for _ in range(4):
        drain_and_tick(loop)
        ks.append(sup.k_tau)
    period = 1.0 / CFG.camera.rate_hz
    assert np.diff([0.0, *ks]) == pytest.approx(period / 0.5, abs=1e-3)  # 0.2 s would be 3x
    loop.send("speed_up", 0.0)  # 0: back at once, the paper's
    loop.send("hand", sup.cycle.tcp[0])
    drain_and_tick(loop)
    loop.send("hand", far)
    drain_and_tick(loop)
    assert sup.k_tau == 1.0
    for bad in (-0.1, float("nan"), 11.0):
        loop.send("speed_up", bad)
        loop.apply_commands()
        assert f"a speed-up time is 0 to 10 s; got {bad}" in loop.state.message
        assert sup.cfg.supervisor.speed_up_time == 0.0 == loop.cfg.supervisor.speed_up_time


def test_the_slot_policy_command_changes_the_supervisors_policy_and_survives_a_reset():
    loop = make_loop()
    assert loop.supervisor.policy.name == CFG.supervisor.policy
    loop.send("policy", "confidence")
    loop.apply_commands()
    assert loop.supervisor.policy.name == "confidence" and loop.state.policy == "confidence"
    loop.send("reset")
    loop.apply_commands()
    assert loop.supervisor.policy.name == "confidence"
    loop.send("policy", "yield")
    loop.apply_commands()
    assert "unknown slot policy 'yield'" in loop.state.message


def test_a_drag_slides_the_hand_on_the_table_plane_and_shift_moves_it_up():
    from hrc_viz.ui.drag import on_table_plane, vertical

    camera = np.array([-0.4, -0.6, 0.64])
    hand = np.array([-0.3, -0.25, 0.08])
    # a pointer on the ray towards a table point at the hand's height lands exactly there
    target = np.array([0.1, 0.2, 0.08])
    pointer = camera + 0.3 * (target - camera)
    np.testing.assert_allclose(on_table_plane(camera, pointer, hand[2]), target, atol=1e-12)
    # a ray that goes up never meets the table in front of the camera
    assert on_table_plane(camera, camera + np.array([1.0, 1.0, 0.2]), hand[2]) is None
    # a ray nearly parallel to the table is cut at the reach limit
    far = on_table_plane(camera, camera + np.array([1.0, 0.0, -1e-6]), 0.08)
    assert far is not None and np.linalg.norm(far[:2] - camera[:2]) == pytest.approx(2.0)
    up = vertical(hand, np.array([5.0, 5.0, 0.30]), grab_offset=0.02)
    np.testing.assert_allclose(up, [-0.3, -0.25, 0.28])
    assert vertical(hand, np.array([0.0, 0.0, -1.0]), 0.0)[2] == 0.0  # never into the table


def test_the_robots_decisions_are_explained_in_words():
    from hrc_viz.supervisor import Event, EventKind
    from hrc_viz.ui.decision import explain

    switch = Event(1.0, EventKind.SWITCH, from_slot=1, to_slot=3, x=0.5)
    text = explain(switch, 0, np.array([0.93, 0.03, 0.02, 0.02]))
    assert (
        text == "switched from slot 2 to slot 4 because the worker is heading for slot 1, p = 0.93"
    )
    hover = Event(2.0, EventKind.ROBOT_PHASE, phase="hovering", slot=2)
    assert explain(hover, None, None) == "waits above slot 3 until a slot is free and safe"
    assert explain(Event(3.0, EventKind.ONSET), 0, None) is None
    unfit = Event(4.0, EventKind.MODEL_UNFIT, model_hz=60.0, hand_hz=30.0)
    assert explain(unfit, None, None) == (
        "keeps to its plan without the model: it learnt from samples at 60 Hz and the hand comes "
        "at 30 Hz"
    )


def test_the_loop_publishes_the_latest_decision():
    loop = make_loop()
    loop.send("model", "oracle")
    # demo trajectory 0 goes to slot 2: the robot heading for slot 1 (its neighbour) switches
    loop.send("trajectory", 0)
    loop.apply_commands()
    for _ in range(150):
        loop.tick()
        if loop.state.decision.startswith("switched"):
            break
    expected = "switched from slot 1 to slot 4 because the worker is heading for slot 2, p = 1.00"
    assert loop.state.decision == expected


def test_sending_the_hand_to_slots_makes_synthetic_reaches_that_the_robot_reacts_to():
    loop = make_loop()
    loop.send("model", "oracle")
    loop.send("mode", "virtual hand")
    loop.apply_commands()
    loop.send("reach", [0, 3], 2, 1.0)  # slot 1, then slot 4, by subject 2
    loop.apply_commands()
    for _ in range(30 * 12):
        loop.tick()
    events = loop.supervisor.events
    # each reach ends with the part in its slot, or finding it taken (the robot may have been first)
    placed = [
        e.slot
        for e in events
        if e.kind == "human_place" or (e.kind == "conflict" and e.by == "human")
    ]
    assert placed == [0, 3]
    # the oracle knows the scripted reaches' slots
    assert [e.slot for e in loop.supervisor.events if e.kind == "prediction"] == [0, 3]
    assert loop.source is loop.virtual_hand  # back to the person's hand when the reaches are over
    loop.send("mode", "replay")
    loop.send("reach", [1])
    loop.apply_commands()
    assert "switch Mode to virtual hand" in loop.state.message
    loop.send("mode", "virtual hand")
    loop.send("reach", [7])
    loop.apply_commands()
    assert "slot 8 out of range 1..4" in loop.state.message


def test_seeking_the_replay_rebuilds_the_supervisor_as_if_played_there():
    played, sought = make_loop(), make_loop()
    played.send("model", "oracle")
    sought.send("model", "oracle")
    played.apply_commands()
    sought.apply_commands()
    for _ in range(300):  # 10 s
        played.tick()
    sought.send("seek", 10.0)
    sought.apply_commands()
    assert sought.source_time == pytest.approx(played.source_time)
    a, b = played.supervisor, sought.supervisor
    assert a.t == pytest.approx(b.t) and [e.to_dict() for e in a.events] == [
        e.to_dict() for e in b.events
    ]
    np.testing.assert_allclose(a.tcp, b.tcp)
    assert sought.replay_duration > 40.0  # the 12 demo reaches
    sought.send("seek", 1e6)  # past the end: stops at the end
    sought.apply_commands()
    assert sought.source_time <= sought.replay_duration + 1e-9


def test_the_adapt_switch_teaches_the_lstm_each_reach_and_survives_a_reset():
    loop = make_loop()
    assert not loop.state.adapt and loop.adapted_reaches() == 0
    loop.send("adapt", True)
    loop.apply_commands()
    assert loop.supervisor.adapting and loop.state.message == ""
    for _ in range(600):  # 20 s of the demo replay: several reaches placed
        loop.tick()
    assert loop.adapted_reaches() >= 2
    loop.send("reset")
    loop.apply_commands()
    assert loop.supervisor.adapting and loop.adapted_reaches() == 0  # a reset: the trained model
    loop.send("model", "none")
    loop.send("adapt", True)
    loop.apply_commands()
    assert loop.state.message == ""  # no model: nothing to adapt, and nothing to complain about
    loop.send("adapt", False)
    loop.apply_commands()
    assert not loop.supervisor.adapting


def camera_loop(tmp_path, positions, **kwargs) -> AppLoop:
    """The loop with a recorded camera (a table for MediaPipe) as its camera source."""
    from camera_session import TableTracker, table_recording

    from hrc_viz.perception.recording import RecordingSource, load_recording

    recording = load_recording(table_recording(positions, tmp_path / "session.npz"))
    camera = RecordingSource(recording, TableTracker(positions), rate_hz=CFG.camera.rate_hz)
    return make_loop(camera=camera, camera_label="session.npz", **kwargs)


def test_with_a_camera_the_loop_starts_in_camera_mode_and_the_tracked_hand_drives_the_supervisor(
    tmp_path,
):
    from camera_session import session

    from hrc_viz.supervisor.events import EventKind

    positions = session(CFG)
    positions[86:89] = np.nan  # the hand unseen for three frames on its way back from slot_2
    loop = camera_loop(tmp_path, positions)
    assert loop.modes == ("virtual hand", "replay", "camera") and loop.state.mode == "camera"
    hands, missing = [], []
    for _ in range(len(positions)):
        loop.tick()
        hands.append(loop.supervisor.view().hand)
        missing.append(loop.supervisor.view().hand_missing_for)
    seen = np.isfinite(positions).all(axis=1)
    np.testing.assert_allclose(np.array(hands)[seen], positions[seen])  # each frame, in order
    assert max(np.array(missing)[seen]) < 1e-9
    # the lost frames are lost tracking (the supervisor's fail-safe), not a hand held still
    np.testing.assert_allclose(np.array(missing)[~seen], [1 / 30, 2 / 30, 3 / 30], atol=1e-9)
    assert loop.state.view.hand_missing_for == 0.0  # the status then says "hand: seen"
    placed = [e.slot for e in loop.supervisor.events if e.kind is EventKind.HUMAN_PLACE]
    assert placed == [3, 1]  # the worker's two reaches, seen through the camera
    assert loop.camera.duration() == pytest.approx((len(positions) - 1) / 30.0)
    loop.tick()  # the recording is over: it starts again, with an empty casting model
    assert loop.state.mode == "camera" and loop.source_time == pytest.approx(1 / 30.0)
    assert not [e for e in loop.supervisor.events if e.kind is EventKind.HUMAN_PLACE]
    loop.send("mode", "replay")
    drain_and_tick(loop)
    assert loop.source is not loop.camera and loop.state.mode == "replay"
    loop.send("mode", "camera")
    drain_and_tick(loop)
    assert loop.source is loop.camera and loop.state.message == ""


def test_without_a_camera_the_camera_mode_is_refused_and_says_how_to_get_one():
    loop = make_loop()
    assert "camera" not in loop.modes and loop.state.mode == "replay"
    loop.send("mode", "camera")
    drain_and_tick(loop)
    assert loop.state.mode == "replay"
    assert "mode 'camera': one of virtual hand, replay" in loop.state.message
    assert "--camera or --frames" in loop.state.message


class FailingCamera:
    """A live camera that gives ``frames`` frames at the start area, then fails as an unplugged one does."""

    rate_hz = 30.0
    target = None
    live = True

    def __init__(self, frames: int) -> None:
        self.frames = frames

    def read(self, t):
        from hrc_viz.perception.hand import PerceptionError

        self.frames -= 1
        if self.frames < 0:
            raise PerceptionError(
                "the RealSense gave no frame for 1 s (timeout): is it still plugged in?"
            )
        return np.array(CFG.workcell.start_area.center, float)

    def finished(self, t):
        return False


def test_a_camera_that_fails_stops_the_loop_and_the_robot_and_names_the_camera(capfd):
    robot = BreakingRobot(RobotError("never"), after=10**9)
    loop = make_loop(robot=robot, camera=FailingCamera(frames=20), camera_label="camera.yaml")
    loop.start()
    try:
        wait_until_paused(loop)
        assert not loop.state.playing, "the loop went on without a camera"
        assert loop.running
        assert loop.state.message == (
            "the loop stopped: the camera failed: the RealSense gave no frame for 1 s (timeout): "
            "is it still plugged in?; the robot is stopped"
        )
        assert robot.closed  # towards stopping: the robot is let go with its tracker stopped
        assert "Traceback" not in capfd.readouterr().err  # a known cause, said in words
    finally:
        loop.stop()


class Waits(threading.Event):
    """The loop's stop event, keeping the waits the loop made between its ticks while playing."""

    def __init__(self, loop: AppLoop) -> None:
        super().__init__()
        self.loop, self.waits = loop, []

    def wait(self, timeout=None):
        if timeout is not None and self.loop.state.playing:
            self.waits.append(timeout)
        return super().wait(timeout)


@pytest.mark.parametrize("live", [True, False])
def test_a_live_camera_sets_the_loops_pace_and_the_speed_adds_no_wait(live):
    camera = FailingCamera(frames=40)  # a live camera's read waits for its frame
    camera.live = live
    loop = make_loop(camera=camera, camera_label="camera.yaml")
    loop._stop = Waits(loop)
    loop.send("speed", 0.25)  # at a quarter speed a paced loop waits 4 periods per tick
    loop.start()
    try:
        wait_until_paused(loop)
    finally:
        loop.stop()
    assert not loop.state.playing and camera.frames < 0  # every frame read, then the failure
    waits = loop._stop.waits
    if live:
        assert waits == [], waits  # no wait of the loop's own
    else:  # the same source, not live: paced by the wall clock at the speed asked
        assert len(waits) >= 30 and np.median(waits) > 3.0 / 30, waits


class PacedCamera(FailingCamera):
    """A live camera whose frames arrive at the times of ``clock`` (s), counted by FramePace."""

    def __init__(self) -> None:
        from hrc_viz.perception.recording import FramePace

        super().__init__(frames=10**6)
        self.now, self.missed, self.number = 0.0, 0, None
        self.pace = FramePace(self.rate_hz, 30)

    def read(self, t):
        self.missed = self.pace.arrived(self.now, self.number)
        self.unmade = self.pace.unmade
        return super().read(t)

    def resume(self):
        from hrc_viz.perception.recording import FramePace

        self.pace = FramePace(self.rate_hz, 30)


def test_frames_a_live_camera_dropped_advance_the_loop_but_a_pause_drops_none():
    """The samples a busy tracker missed are ticked, unseen, so the supervisor keeps the camera's
    clock; the seconds the loop was paused, or stepped, are not frames dropped."""
    camera = PacedCamera()
    loop = make_loop(camera=camera, camera_label="camera.yaml")
    drain_and_tick(loop)  # the first frame, at 0 s
    camera.now = 0.1  # two samples went by while the tracker was busy
    drain_and_tick(loop)
    sup = loop.supervisor
    assert sup.t == pytest.approx(4 / 30) and sup.metrics.frames_dropped == 2
    assert loop.source_time == pytest.approx(4 / 30)
    loop.send("play", False)
    loop.apply_commands()
    camera.now = 5.0  # paused for 5 s, then one step
    loop.send("step")
    loop.apply_commands()
    camera.now = 7.0
    loop.send("play", True)
    drain_and_tick(loop)  # playing again, 2 s later
    camera.now += 1 / 30
    drain_and_tick(loop)
    assert sup.metrics.frames_dropped == 2 and sup.t == pytest.approx(7 / 30)
    assert sup.metrics.frames_unmade == 0  # no frame numbers: every missed sample is dropped


def test_samples_a_live_camera_did_not_make_are_counted_as_its_own_by_the_loop():
    """Frame numbers 1 then 2, 0.1 s apart: the camera made no frame between, so the two
    samples that went by are the camera's, not a busy tracker's."""
    camera = PacedCamera()
    loop = make_loop(camera=camera, camera_label="camera.yaml")
    camera.number = 1
    drain_and_tick(loop)
    camera.now, camera.number = 0.1, 2
    drain_and_tick(loop)
    sup = loop.supervisor
    assert sup.metrics.frames_dropped == 2 and sup.metrics.frames_unmade == 2
    camera.now, camera.number = 0.2, 5  # two made and not read
    drain_and_tick(loop)
    assert sup.metrics.frames_dropped == 4 and sup.metrics.frames_unmade == 2


def test_adapting_with_a_camera_learns_each_reach_the_camera_saw(tmp_path):
    """Item 5 with a tracked worker: each finished reach seen through the camera is a lesson."""
    from camera_session import session

    loop = camera_loop(tmp_path, session(CFG))
    loop.send("adapt", True)
    loop.apply_commands()
    assert loop.supervisor.adapting and loop.state.message == ""
    taught = []
    for model in loop.supervisor.intent.models():
        adapter = getattr(model, "adapter", None)
        if adapter is not None:
            learn = adapter.learn
            adapter.learn = lambda z, label, *a, learn=learn, **k: (
                taught.append(label) or learn(z, label, *a, **k)
            )
    for _ in range(len(session(CFG))):
        loop.tick()
    assert taught == [3, 1] and loop.adapted_reaches() == 2  # slot_4, then slot_2


def test_plain_lighting_sends_the_browser_no_environment_map_no_shadows_and_a_sky_light():
    """What ``app.lighting`` sends each browser: nothing for the shipped environment light; for
    ``plain``, an empty environment map, the default lights without shadows, a hemisphere light."""
    import socket

    import viser
    from viser import _messages

    from hrc_viz.ui.scene import light

    def sent(lighting):
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
        try:
            buffer = server._websock_server._broadcast_buffer.message_from_id  # what a tab is sent
            before = set(buffer)
            light(server, lighting)
            return [m for i, m in buffer.items() if i not in before]
        finally:
            server.stop()

    assert sent("environment") == []
    plain = sent("plain")
    kinds = {type(m) for m in plain}
    assert {_messages.EnvironmentMapMessage, _messages.HemisphereLightMessage} <= kinds
    assert all(m.hdri_data is None for m in plain if isinstance(m, _messages.EnvironmentMapMessage))
    lights = [m for m in plain if isinstance(m, _messages.EnableLightsMessage)]
    assert lights and all(m.enabled and not m.cast_shadow for m in lights)
    with pytest.raises(ValueError, match="app.lighting must be environment or plain, got 'dim'"):
        light(None, "dim")


def test_the_rules_probabilities_switch_remakes_a_rule_with_or_without_its_p_and_survives_a_reset():
    """The Model panel's *Rules' probabilities*: a fitted rule in use is made again, with its p
    or always sure, from the next onset on (and after a reset); a network is left as it is."""
    from hrc_viz.intent import baselines
    from hrc_viz.intent.streaming import BaselineStream, StreamingPredictor

    rule = baselines.fit("end-point", load(DEMO))

    loop = None

    def probabilities() -> bool:  # as the web app's factories: the loop's config when called
        return (CFG if loop is None else loop.cfg).intent.rule_probabilities

    predictors = {
        "end-point": lambda: BaselineStream(rule, probabilities()),
        "lstm": lambda: StreamingPredictor.from_checkpoint("models/lstm.pt"),
    }
    loop = AppLoop(CFG, load(DEMO), DEMO, predictors, model="end-point", with_robot=False)

    def rule_in_use() -> BaselineStream:
        models = loop.supervisor.intent.models()
        return models[-1]  # the one queued for the next onset, else the one in use

    assert loop.state.rule_probabilities and rule_in_use().probabilities
    loop.send("rule_probabilities", False)
    loop.apply_commands()
    assert not loop.state.rule_probabilities and not rule_in_use().probabilities
    loop.send("reset")
    loop.apply_commands()
    assert not loop.supervisor.intent.model.probabilities  # kept by a reset
    loop.send("model", "lstm")
    loop.apply_commands()
    network = rule_in_use()
    loop.send("rule_probabilities", True)
    loop.apply_commands()
    assert rule_in_use() is network  # a network is not made again (nor its adaptation lost)
    loop.send("model", "end-point")
    loop.apply_commands()
    assert rule_in_use().probabilities


def test_the_rules_probabilities_switch_leaves_a_rule_fit_before_p_as_it_was_and_says_why():
    """Switched on with a rule file that has no scale, nothing changes but the message."""
    import dataclasses

    from hrc_viz.intent import baselines
    from hrc_viz.intent.streaming import BaselineStream

    old = dataclasses.replace(baselines.fit("end-point", load(DEMO)), scale=None)
    sure = dataclasses.replace(
        CFG, intent=dataclasses.replace(CFG.intent, rule_probabilities=False)
    )
    loop = None

    def make() -> BaselineStream:
        return BaselineStream(old, (sure if loop is None else loop.cfg).intent.rule_probabilities)

    loop = AppLoop(sure, load(DEMO), DEMO, {"old": make}, model="old", with_robot=False)
    in_use = loop.supervisor.intent.model
    loop.send("rule_probabilities", True)
    loop.apply_commands()
    assert "fit before the rules had probabilities" in loop.state.message
    assert not loop.state.rule_probabilities and not loop.cfg.intent.rule_probabilities
    assert loop.supervisor.intent.models() == [in_use] and not in_use.probabilities


def test_the_adapt_switch_teaches_a_fitted_rule_each_reach_too():
    """*Adapt to this worker* with a rule in use: its end points learn each placed reach (no
    message that it cannot), and a reset returns to the trained rule."""
    from hrc_viz.intent import baselines
    from hrc_viz.intent.streaming import BaselineStream

    rule = baselines.fit("end-point", load(DEMO))
    predictors = {"end-point": lambda: BaselineStream(rule, probabilities=True)}
    loop = AppLoop(CFG, load(DEMO), DEMO, predictors, model="end-point", with_robot=False)
    loop.send("adapt", True)
    loop.apply_commands()
    assert loop.supervisor.adapting and loop.state.message == ""
    for _ in range(600):  # 20 s of the demo replay: several reaches placed
        loop.tick()
    in_use = loop.supervisor.intent.model
    assert loop.adapted_reaches() >= 2 and in_use.adapter.reaches == loop.adapted_reaches()
    assert not np.allclose(in_use.baseline.end_points, rule.end_points)
    loop.send("reset")
    loop.apply_commands()
    assert loop.supervisor.adapting and loop.adapted_reaches() == 0
    assert np.array_equal(loop.supervisor.intent.model.baseline.end_points, rule.end_points)


def test_the_rules_probabilities_switch_keeps_what_the_rule_learnt_of_this_worker():
    """Adapting, *Rules' probabilities* makes the rule again with its end points as adapted, and
    a reach under way at the switch, learnt at its end by the rule in use, is the new one's too."""
    from hrc_viz.intent import baselines
    from hrc_viz.intent.streaming import BaselineStream

    rule = baselines.fit("end-point", load(DEMO))
    loop = None

    def make() -> BaselineStream:
        return BaselineStream(rule, (CFG if loop is None else loop.cfg).intent.rule_probabilities)

    loop = AppLoop(CFG, load(DEMO), DEMO, {"end-point": make}, model="end-point", with_robot=False)
    loop.send("adapt", True)
    loop.apply_commands()
    for _ in range(600):  # 20 s of the demo replay: several reaches placed
        loop.tick()
    old = loop.supervisor.intent.model
    learnt = old.adapter.reaches
    assert learnt >= 2
    while loop.supervisor.intent.p is None:  # into the next reach, then switch
        loop.tick()
    loop.send("rule_probabilities", False)
    loop.apply_commands()
    new = loop.supervisor.intent.models()[-1]
    assert new is not old and not new.probabilities and new.adapter is old.adapter
    assert np.array_equal(new.baseline.end_points, old.baseline.end_points)
    while loop.supervisor.intent.model is old:  # the reach ends, the new rule takes over
        loop.tick()
    assert old.adapter.reaches == learnt + 1 and loop.adapted_reaches() == learnt + 1
    assert np.array_equal(new.baseline.end_points, old.baseline.end_points)
    assert not np.allclose(new.baseline.end_points, rule.end_points)
    # a rule fit on other reaches does not take over this one's adaptation
    other = BaselineStream(baselines.fit("end-point", load(DEMO).subset(np.arange(8))))
    with pytest.raises(ValueError, match="cannot take over the adaptation of another rule"):
        other.take_adaptation(new)
