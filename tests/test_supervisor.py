"""The headless supervisor: the whole loop, placements and occupancy, hysteresis, retreat, lost-tracking fail-safe."""

from __future__ import annotations

import collections
import dataclasses
import functools
import json
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hrc_viz.config import default_config
from hrc_viz.data import load
from hrc_viz.intent.baselines import SCALE_FIT
from hrc_viz.policy import Occupant
from hrc_viz.robot import Pose, SimulatedPanda, taught_motions
from hrc_viz.robot.interface import RobotState
from hrc_viz.sources import VirtualHand, WorkerReplay
from hrc_viz.supervisor import OracleIntent, RobotPhase, Supervisor, event_lines, run, summary

CFG = default_config()
RATE = 30.0
PERIOD = 1.0 / RATE
START = np.array(CFG.workcell.start_area.center)
DEMO = "assets/demo_recordings.npz"


@functools.lru_cache(maxsize=1)
def motions():
    return taught_motions(CFG)


def supervisor(cfg=CFG, **kwargs) -> Supervisor:
    return Supervisor(cfg, motions=motions(), **kwargs)


def placements_are_unique(events: list[dict]) -> bool:
    """No slot receives two parts within one casting model."""
    filled: set[int] = set()
    for e in events:
        if e.kind in ("human_place", "robot_place"):
            if e.slot in filled:
                return False
            filled.add(e.slot)
        elif e.kind == "new_casting_model":
            filled = set()
    return True


class FixedIntent:
    """A scripted 'model': returns the given probability rows in turn (then the last)."""

    def __init__(self, rows):
        self.rows = [np.asarray(r, float) for r in rows]
        self.i = 0

    def reset(self):
        self.i = 0

    def update(self, c):
        row = self.rows[min(self.i, len(self.rows) - 1)]
        self.i += 1
        return row


def test_replay_with_the_oracle_fills_casting_models_without_double_placements(tmp_path):
    ds = load(DEMO)
    source = WorkerReplay.from_order(ds, range(len(ds)), CFG)
    sup = run(supervisor(predictor=None), source, 200.0)
    source = WorkerReplay.from_order(ds, range(len(ds)), CFG)
    sup_oracle = supervisor(predictor=OracleIntent(source, 4))
    run(sup_oracle, source, 200.0)
    for s in (sup, sup_oracle):
        m = s.metrics
        human_conflicts = sum(e.kind == "conflict" and e.by == "human" for e in s.events)
        # every reach: a placement or a conflict
        assert m.robot_parts >= 4 and m.human_parts + human_conflicts == len(ds)
        assert m.casting_models >= 2
        assert placements_are_unique(s.events)
        assert all(np.isfinite(s.dmp_state.y)) and s.dmp_state.is_finite()
        for line in event_lines(s.events).splitlines():
            json.loads(line)
    # the robot stands still whenever the hand is within d_u, with or without intention recognition
    assert (
        sup.metrics.max_speed_below_d_u <= 1e-6 and sup_oracle.metrics.max_speed_below_d_u <= 1e-6
    )
    # knowing the worker's slot, the robot never starts placing where the worker is reaching
    for t0, t1, _, label in source.reaches:
        placing = [
            e
            for e in sup_oracle.events
            if e.kind == "robot_phase" and e.phase == "placing" and t0 <= e.t <= t1
        ]
        assert all(e.slot != label for e in placing)


def test_worker_replay_strings_reaches_and_reports_truth():
    ds = load(DEMO)
    src = WorkerReplay.from_order(ds, [0, 1], CFG)
    targets, t = [], 0.0
    while not src.finished(t):
        src.read(t)
        targets.append(src.target)
        t += 1.0 / src.rate_hz
    labels = [int(ds.labels[0]), int(ds.labels[1])]
    # the target is the reach's slot during the reach and the rest at the slot, None in between
    runs = [x for i, x in enumerate(targets) if i == 0 or targets[i - 1] != x]
    assert runs == [None, labels[0], None, labels[1], None]
    expected = sum(len(ds.trajectory(j)) for j in (0, 1)) / ds.rate_hz
    assert t > expected  # plus rest, return and approach
    assert [r[2] for r in src.reaches] == [0, 1]
    with pytest.raises(ValueError, match="back in time"):
        src.read(0.0)


def hand_path(slot: int, seconds: float = 1.5) -> np.ndarray:
    """The worker's hand from the start area's centre to ``slot`` and back (minimum jerk)."""
    from hrc_viz.safety import minimum_jerk

    goal = np.array(CFG.workcell.slots[slot].position) + [0, 0, 0.02]
    n = int(seconds * RATE)
    s = minimum_jerk(np.linspace(0, 1, n))[:, None]
    rest = np.repeat(START[None], 10, 0)
    out, back = START + (goal - START) * s, goal + (START - goal) * s
    return np.concatenate([rest, out, np.repeat(goal[None], 15, 0), back, rest])


def test_hysteresis_ignores_a_flicker_and_follows_a_held_prediction():
    unsure = (
        [[0.25] * 4] * 23
    )  # below the confidence threshold: the onset catch-up's 17 rows (from the rest) and 6 more
    flicker = (
        unsure
        + [[0.1, 0.1, 0.1, 0.7]]
        + [[0.7, 0.1, 0.1, 0.1]] * 2
        + [[0.1, 0.1, 0.1, 0.7]]
        + [[0.1, 0.7, 0.1, 0.1]] * 40
    )
    sup = supervisor(predictor=FixedIntent(flicker))
    hand = VirtualHand.scripted(hand_path(1), RATE)
    run(sup, hand, 3.0)
    predictions = [e.slot for e in sup.events if e.kind == "prediction"]
    assert predictions == [0, 1]  # the one-sample 3s are ignored (hold = 2 samples)
    naive = dataclasses.replace(
        CFG, supervisor=dataclasses.replace(CFG.supervisor, prediction_hold_samples=1)
    )
    sup_naive = supervisor(cfg=naive, predictor=FixedIntent(flicker))
    run(sup_naive, VirtualHand.scripted(hand_path(1), RATE), 3.0)
    assert [e.slot for e in sup_naive.events if e.kind == "prediction"] == [3, 0, 3, 1]


def test_a_model_of_another_rate_is_not_used_and_the_log_says_so():
    """A model that learnt at 60 Hz, given the 30 Hz hand, predicts nothing (as no model), once
    logged; the same model at the hand's rate predicts.  Without the check the first run would
    predict slot 2 as the second does."""
    rows = [[0.25] * 4] * 20 + [[0.05, 0.85, 0.05, 0.05]]

    def predictions(model_hz):
        model = FixedIntent(rows)
        model.rate_hz = model_hz
        sup = supervisor(predictor=model)
        run(sup, VirtualHand.scripted(np.concatenate([hand_path(1), hand_path(2)]), RATE), 9.0)
        unfit = [(e.model_hz, e.hand_hz) for e in sup.events if e.kind == "model_unfit"]
        return [e.slot for e in sup.events if e.kind == "prediction"], unfit, sup

    seen, unfit, sup = predictions(60.0)
    assert seen == [] and unfit == [(60.0, 30.0)]  # two motions, one line in the log
    assert [e.slot for e in sup.events if e.kind == "human_place"] == [1, 2]  # the cell ran on
    assert predictions(30.2)[:2] == ([1, 1], [])  # within 1 %: a rate rounded in a file
    assert predictions(None)[:2] == ([1, 1], [])  # a model that does not say its rate is used


@pytest.mark.parametrize("probabilities", [False, True], ids=["sure", "with-p"])
def test_a_fitted_baseline_is_the_supervisors_model_and_names_each_reachs_slot(probabilities):
    """The end-point rule fit on the demo's reaches, streamed (``BaselineStream``): the hand
    goes to slots 1, 2, 3 and the supervisor's last prediction before each placement is its
    slot (in the reach to slot 3 the rule first names slot 2, nearest where the hand is
    going at first: at p = 1 the threshold holds none of its slots back).  With its
    probabilities (as ``intent.rule_probabilities`` and the benchmark's ``+p`` stream it) the
    same, each prediction at a p between the threshold and 1."""
    from hrc_viz.intent import baselines
    from hrc_viz.intent.streaming import BaselineStream

    rule = BaselineStream(baselines.fit("end-point", load(DEMO)), probabilities)
    sup = supervisor(predictor=rule)
    path = np.concatenate([hand_path(1), hand_path(2), hand_path(3)])
    run(sup, VirtualHand.scripted(path, RATE), len(path) / RATE)
    said = [(e.kind, e.slot) for e in sup.events if e.kind in ("prediction", "human_place")]
    placed = [j for j, (kind, _) in enumerate(said) if kind == "human_place"]
    assert [said[j][1] for j in placed] == [1, 2, 3]
    assert all(said[j - 1] == ("prediction", said[j][1]) for j in placed), said
    assert not [e for e in sup.events if e.kind == "model_unfit"]  # fit at the hand's 30 Hz
    told = [e.p for e in sup.events if e.kind == "prediction"]
    confidence = CFG.supervisor.prediction_confidence
    if probabilities:
        assert told and all(confidence <= p < 1.0 for p in told), told
    else:
        assert told and all(p == 1.0 for p in told), told


def test_the_benchmarks_rule_with_p_is_the_same_fit_streamed_with_its_probabilities():
    """``end-point+p`` in the benchmark: the baseline fit once for both names, streamed with
    probabilities under ``+p`` only; a name that is no rule is refused."""
    from hrc_viz.collaboration import MODELS, fit_baselines, intent_model, rule_kind
    from hrc_viz.intent.shipped import MODELS_DIR

    fitted = fit_baselines(["none", "end-point", "end-point+p", "lstm"], load(DEMO))
    assert list(fitted) == ["end-point"]
    sure = intent_model("end-point", None, 4, MODELS_DIR, fitted)
    with_p = intent_model("end-point+p", None, 4, MODELS_DIR, fitted)
    assert not sure.probabilities and with_p.probabilities
    assert sure.baseline is with_p.baseline
    assert rule_kind("lstm") is None and rule_kind("minimum-jerk+p") == "minimum-jerk"
    assert "lstm+p" not in MODELS
    with pytest.raises(ValueError, match="unknown model 'lstm\\+p'"):
        intent_model("lstm+p", None, 4, MODELS_DIR, fitted)


def test_the_web_apps_line_on_an_unfit_model_says_when_a_model_picked_since_takes_over():
    """The Model panel's "not used" line stays while the unfit model still has the motion, and
    says that the model picked since takes over at the next reach; then it is gone."""
    from hrc_viz.ui.web import unfit_line

    model = FixedIntent([[0.25] * 4] * 20 + [[0.05, 0.85, 0.05, 0.05]])
    model.rate_hz = 60.0
    sup = supervisor(predictor=model)
    first, second = hand_path(1), hand_path(2)
    run(sup, VirtualHand.scripted(first[:30], RATE), 1.0)  # into the first reach
    assert sup.intent.refused is model
    said = "**not used:** the model learnt from samples at 60 Hz and the hand comes at 30 Hz"
    assert unfit_line(sup.intent) == said + ", so the robot keeps to its plan"
    sup.set_predictor(FixedIntent([[0.25] * 4]))  # picked in the menu mid-reach
    assert unfit_line(sup.intent).endswith("(the model picked since takes over at the next reach)")
    run(sup, VirtualHand.scripted(np.concatenate([first[30:], second]), RATE), 6.0)
    assert sup.intent.refused is None and unfit_line(sup.intent) == ""


class DroppingCamera(VirtualHand):
    """A live camera whose tracker misses frames: read gives the next frame it kept and
    ``missed`` the samples it dropped before it (``drops(k)``: how many before the k-th read)."""

    live = True

    def __init__(self, path, drops):
        super().__init__(path[0], RATE)
        self.path, self.drops, self.reads, self.index = path, drops, 0, -1

    def read(self, t):
        self.missed = self.drops(self.reads)
        self.index = min(self.index + 1 + self.missed, len(self.path) - 1)
        self.reads += 1
        return self.path[self.index].copy()

    def finished(self, t):
        return self.index >= len(self.path) - 1


class SlowCamera(DroppingCamera):
    """A camera that makes only every other frame for a while (a long exposure), read by a
    tracker that keeps up: its missed samples are ``unmade`` too."""

    def read(self, t):
        hand = super().read(t)
        self.unmade = self.missed
        return hand


def test_samples_a_camera_did_not_make_are_told_apart_from_frames_a_busy_tracker_dropped():
    """The same gaps as a tracker keeping one frame in two, but the camera made none of them:
    the clock is the same, and the summary, the log and the status say the camera ran below
    its rate instead of frames dropped, which call for another mend."""
    path = np.concatenate([hand_path(1), np.repeat(START[None], 60, 0)])
    halves = lambda k: 1 if 30 <= k < 75 else 0  # noqa: E731
    sup = supervisor(predictor=FixedIntent([[0.25] * 4]))
    run(sup, SlowCamera(path, halves), 60.0)
    dropped = supervisor(predictor=FixedIntent([[0.25] * 4]))
    run(dropped, DroppingCamera(path, halves), 60.0)
    assert sup.t == pytest.approx(dropped.t) and sup.metrics.frames_dropped == 45
    assert sup.metrics.frames_unmade == 45 and dropped.metrics.frames_unmade == 0
    assert summary(sup).endswith(
        "; 45 camera samples not seen (0 dropped while the tracker was busy, 45 not made: the "
        "camera ran below its rate)"
    )
    said = [e for e in sup.events if e.kind == "frames_dropped"]
    assert len(said) == 1 and said[0].unmade_share == said[0].share >= 0.1
    assert [e.unmade_share for e in dropped.events if e.kind == "frames_dropped"] == [0.0]
    from hrc_viz.ui.web import hand_status

    view = dataclasses.replace(sup.view(), dropped_share=0.4, unmade_share=0.4)
    assert hand_status(view) == "seen (camera: 40% of samples not made: it runs below its rate)"
    view = dataclasses.replace(view, unmade_share=0.1)
    assert hand_status(view) == "seen (camera: 40% of samples missed: 30% dropped, 10% not made)"


def test_frames_a_live_camera_drops_keep_the_clock_and_are_logged_where_they_are_many():
    """A tracker that keeps one frame in two for 3 s: the supervisor's clock keeps the camera's
    (a reach of 2.5 s of samples takes 2.5 s, not 1.5), the reach is still placed, and the log
    says when the drops began and ended; one frame in 20 is counted but not logged."""
    path = np.concatenate([hand_path(1), np.repeat(START[None], 60, 0)])

    def drive(drops):
        sup = supervisor(predictor=FixedIntent([[0.25] * 4]))
        camera = DroppingCamera(path, drops)
        run(sup, camera, 60.0)
        return sup, camera

    halves = lambda k: 1 if 30 <= k < 75 else 0  # noqa: E731 - reads 30..74: every other frame
    sup, camera = drive(halves)
    assert camera.reads == len(path) - 45  # the 45 frames dropped were never read
    assert sup.t == pytest.approx(len(path) / RATE)  # the camera's clock, not the reads'
    assert sup.metrics.frames_dropped == 45
    logged = [
        (e.kind.value, e.t, e.share) for e in sup.events if e.kind.value.startswith("frames_")
    ]
    assert [kind for kind, _, _ in logged] == ["frames_dropped", "frames_kept"]
    assert 0.1 <= logged[0][2] <= 0.5 and logged[1][2] < 0.05
    # drops from 1 s to 4 s: said once the 2 s window is full, and ended within 2 s of their end
    assert logged[0][1] <= 2.0 and 4.0 < logged[1][1] <= 6.0
    assert [e.slot for e in sup.events if e.kind == "human_place"] == [1]
    assert summary(sup).endswith("; 45 camera frames dropped (samples not seen)")
    from hrc_viz.ui.web import hand_status

    view = sup.view()
    assert hand_status(view) == "seen"  # the drops ended 2 s before
    assert hand_status(dataclasses.replace(view, dropped_share=0.25)) == (
        "seen (camera: 25% of frames dropped)"
    )
    # a dropped sample moves the clock, not the robot (a Franka's commands wait on its clock)
    moving = supervisor()
    run(moving, VirtualHand(START, RATE), 1.0)  # the robot picked and is on its way
    tcp, t = moving.cycle.tcp[0].copy(), moving.t
    moving.tick(None, PERIOD, dropped=True)
    assert np.array_equal(moving.cycle.tcp[0], tcp) and moving.t == pytest.approx(t + PERIOD)
    moving.tick(START, PERIOD)
    assert not np.array_equal(moving.cycle.tcp[0], tcp)
    with pytest.raises(ValueError, match="a dropped frame has no hand"):
        moving.tick(START, PERIOD, dropped=True)
    with pytest.raises(ValueError, match="a sample the camera did not make is a dropped one"):
        moving.tick(None, PERIOD, unmade=True)
    rare = lambda k: 1 if k % 20 == 19 else 0  # noqa: E731
    sup, camera = drive(rare)
    assert sup.metrics.frames_dropped == sum(rare(k) for k in range(camera.reads)) >= 5
    assert sup.t == pytest.approx(len(path) / RATE, abs=1.01 / RATE)  # the last may overrun
    assert not [e for e in sup.events if e.kind.value.startswith("frames_")]


def test_the_worker_placing_where_the_robot_aims_makes_it_switch():
    sup = supervisor(predictor=FixedIntent([[0.9, 0.05, 0.03, 0.02]]))
    run(
        sup, VirtualHand.scripted(hand_path(0), RATE), 0.6
    )  # robot picked, heads for slot 1 (index 0)
    assert sup.goal == 0
    run(sup, VirtualHand.scripted(hand_path(0)[18:], RATE), 4.0)
    switches = [e for e in sup.events if e.kind == "switch"]
    assert (
        switches and switches[0].from_slot == 0 and switches[0].to_slot == 3
    )  # farthest from the worker's slot
    assert [e.slot for e in sup.events if e.kind == "human_place"] == [0]
    assert sup.occupancy.slots[0] is Occupant.HUMAN


def test_no_free_slot_but_the_workers_turns_the_robot_back_to_pick():
    sup = supervisor(predictor=FixedIntent([[0.25] * 4] * 10 + [[0.02, 0.03, 0.05, 0.9]]))
    for slot in (0, 1, 2):
        sup.occupancy.place(slot, Occupant.HUMAN)
    run(sup, VirtualHand(START, RATE), 1.0)  # the robot picks and heads for the only free slot
    assert sup.goal == 3 and sup.phase is RobotPhase.TO_SLOT
    run(sup, VirtualHand.scripted(hand_path(3), RATE), 8.0)
    events = [e.kind for e in sup.events]
    order = [
        events.index(k) for k in ("retreat", "human_place", "new_casting_model", "robot_place")
    ]
    assert order == sorted(
        order
    )  # back off, the worker fills slot 4, a new model, then the robot places
    retreat = sup.events[events.index("retreat")]
    assert retreat.slot == 3
    assert placements_are_unique(sup.events)


def test_the_robot_stops_short_of_a_hand_on_its_path_and_would_not_without_speed_scaling(
    monkeypatch,
):
    path = motions().to_slot[0].rollout(1e-3)[1]
    on_path = path[len(path) // 2]  # the worker's hand held still on the robot's way to slot 1
    sup = supervisor()
    run_more(sup, VirtualHand(on_path, RATE), 6.0)
    d_u = CFG.safety.d_u
    assert sup.metrics.min_distance >= d_u - 1e-3 and sup.metrics.max_speed_below_d_u <= 1e-6
    assert sup.phase is RobotPhase.TO_SLOT  # still waiting there
    import hrc_viz.supervisor.loop as module

    monkeypatch.setattr(
        module, "speed_factor", lambda *args: 1.0
    )  # a supervisor that ignores the hand
    blind = supervisor()
    run_more(blind, VirtualHand(on_path, RATE), 6.0)
    assert blind.metrics.min_distance < 0.01 and blind.metrics.max_speed_below_d_u > 0.01


class LaggingPanda(SimulatedPanda):
    """A simulated Panda whose arm follows its commands ``lead`` s late (franky's queue of
    targets): its TCP is where it was commanded ``lead`` s ago; ``told`` says so to the supervisor."""

    def __init__(self, lead: float, told: bool = True):
        super().__init__(CFG, Pose(motions().pick_position, motions().pick_orientation))
        self.lead = lead if told else 0.0
        n = int(round(lead * self.rate_hz))
        self._late = collections.deque([super().state().tcp] * (n + 1), maxlen=n + 1)

    def command(self, pose: Pose) -> None:
        super().command(pose)
        self._late.append(super().state().tcp)

    def state(self) -> RobotState:
        st = super().state()
        return RobotState(st.time, st.q, self._late[0], st.position_error, st.orientation_error)


@pytest.mark.parametrize("told", [True, False])
def test_the_hands_distance_is_reckoned_from_where_a_late_robot_was_sent_as_well(told):
    """The arm 50 ms behind its commands, at full speed towards the hand: the supervisor's
    distance is the nearer of the measured TCP and the last position commanded (where the arm
    gets in 50 ms), which is nearer here; a robot that does not say it is late gets the TCP's."""
    robot = LaggingPanda(0.05, told)
    sup = supervisor(robot=robot)
    run_more(sup, VirtualHand(np.array([-0.5, -0.6, 0.3]), RATE), 0.5)  # far away: full speed
    while sup.cycle.tcp_speed(sup.k_tau) < 0.3:
        run_more(sup, VirtualHand(np.array([-0.5, -0.6, 0.3]), RATE), PERIOD)
    ahead = sup.remaining_path()[40]  # 0.4 s further along its path
    sup.tick(ahead, PERIOD)
    tcp, sent = robot.state().tcp.position, sup.cycle.commanded
    # (the distance is taken before the sample's robot step: from the TCP and command before it)
    sup.tick(ahead, PERIOD)
    from_tcp = float(np.linalg.norm(ahead - tcp))
    from_sent = float(np.linalg.norm(ahead - sent))
    assert from_sent < from_tcp - 0.01, (from_sent, from_tcp)  # 50 ms at over 0.3 m/s
    expected = from_sent if told else from_tcp
    assert sup.distance == pytest.approx(expected, abs=1e-12), (sup.distance, from_sent, from_tcp)


def tcp_moved(sup: Supervisor, hand: VirtualHand, seconds: float) -> float:
    before = sup.tcp.copy()
    run_more(sup, hand, seconds)
    return float(np.linalg.norm(sup.tcp - before))


def run_more(sup: Supervisor, hand, seconds: float) -> None:
    for _ in range(int(round(seconds * RATE))):
        sup.tick(hand.read(0.0), PERIOD)


def test_lost_tracking_slows_then_stops_then_resumes_smoothly():
    lost = CFG.supervisor.lost_tracking
    far = np.array([-0.5, -0.6, 0.3])  # far from the robot: only the fail-safe slows it
    hand = VirtualHand(far, RATE)
    sup = supervisor()
    run_more(sup, hand, 0.7)  # picking done, moving to a slot
    assert sup.phase is RobotPhase.TO_SLOT and sup.k_tau == 1.0
    hand.hide()
    ks = []
    for _ in range(int((lost.stop_after + 0.5) * RATE)):
        sup.tick(hand.read(0.0), PERIOD)
        ks.append(sup.k_tau)
    ks = np.array(ks)
    missing = (
        np.arange(len(ks)) + 1
    ) * PERIOD  # the hand was last seen one sample before the first hidden one
    assert np.all(ks[missing < lost.slow_after - 1e-9] == 1.0)
    slow = (missing >= lost.slow_after + 1e-9) & (missing < lost.stop_after - 1e-9)
    assert np.all(ks[slow] <= lost.safe_speed) and np.all(ks[slow] > 0)
    assert np.all(ks[missing >= lost.stop_after + 1e-9] == 0.0)
    assert tcp_moved(sup, hand, 1.0) == 0.0  # stopped while the hand stays unseen
    hand.set(far)
    ramp = []
    for _ in range(int(lost.resume_time * RATE) + 3):
        sup.tick(hand.read(0.0), PERIOD)
        ramp.append(sup.k_tau)
    assert np.all(np.diff(ramp) <= PERIOD / lost.resume_time + 1e-9)  # no jump back to full speed
    assert ramp[0] <= PERIOD / lost.resume_time + 1e-9 and ramp[-1] == 1.0
    kinds = [e.kind for e in sup.events]
    assert (
        kinds.index("tracking_slow") < kinds.index("tracking_stop") < kinds.index("tracking_back")
    )


def test_without_the_fail_safe_the_robot_would_keep_moving_blind():
    """The control case of the test above: with the timeouts pushed out, the hidden hand changes nothing."""
    off = dataclasses.replace(
        CFG.supervisor,
        lost_tracking=dataclasses.replace(
            CFG.supervisor.lost_tracking, slow_after=1e9, stop_after=1e9
        ),
    )
    sup = supervisor(cfg=dataclasses.replace(CFG, supervisor=off))
    hand = VirtualHand(np.array([-0.5, -0.6, 0.3]), RATE)
    run_more(sup, hand, 0.7)
    hand.hide()
    assert tcp_moved(sup, hand, 1.0) > 0.05


def test_a_hand_never_seen_counts_as_lost_from_the_start():
    sup = supervisor()
    hidden = VirtualHand(START, RATE)
    hidden.hide()
    run_more(sup, hidden, CFG.supervisor.lost_tracking.stop_after + 0.2)
    assert sup.k_tau == 0.0


def test_the_simulated_panda_follows_the_supervisor():
    panda_robot = SimulatedPanda(CFG, Pose(motions().pick_position, motions().pick_orientation))
    sup = supervisor(robot=panda_robot)
    run_more(sup, VirtualHand(np.array([-0.5, -0.6, 0.3]), RATE), 3.5)
    state = panda_robot.state()
    assert state.position_error < 1e-3 and state.orientation_error < np.radians(1)
    np.testing.assert_allclose(state.tcp.position, sup.dmp_state.y, atol=1e-3)
    assert sup.view().joints.shape == (7,)


class HoldingPanda(SimulatedPanda):
    """A simulated Panda whose own watchdog holds its target at rest once, after command ``at``
    (franky's, when the loop comes late), and which then swings about it for ``swing`` s of its
    clock (20 mm, 4 Hz: through the target at 0.5 m/s); it counts what the supervisor sends."""

    def __init__(self, at: int, swing: float = 0.0):
        super().__init__(CFG, Pose(motions().pick_position, motions().pick_orientation))
        self.at, self.swing, self.commands, self.held_for = at, swing, 0, 0.0
        self.held_at: float | None = None

    def command(self, pose: Pose) -> None:
        super().command(pose)
        self.commands += 1
        if self.commands == self.at:
            self.holds += 1
            self.held_at = self._time

    def hold(self, period: float) -> None:
        super().hold(period)
        self.held_for += period

    def swinging(self) -> float:
        """The offset (m, along x) of the swing now."""
        since = self._time - self.held_at if self.held_at is not None else math.inf
        return 0.02 * math.cos(2 * math.pi * 4.0 * since) if since < self.swing else 0.0

    def state(self) -> RobotState:
        st = super().state()
        off = self.swinging()
        tcp = Pose(st.tcp.position + np.array([off, 0.0, 0.0]), st.tcp.orientation)
        return RobotState(st.time, st.q, tcp, st.position_error + abs(off), st.orientation_error)


def test_after_the_robot_held_a_late_loops_target_the_speed_eases_back_in():
    """The robot holds its target at rest 7 steps into a sample (of 33): the sample's other
    targets are not sent (they would start the arm from rest at full speed at once), the DMP
    stays where the 7th left it, and k_tau is 0 until the arm rests at the target, then rises
    to 1 over resume_after_hold.  With resume_after_hold at 0 it is back at 1 at once
    (speed_up_time, which would ease it in too, is 0 here: the next test)."""
    far = np.array([-0.5, -0.6, 0.3])  # far from the robot: full speed but for the hold
    hand = VirtualHand(far, RATE)
    shipped, swing = CFG.supervisor.resume_after_hold, 0.4
    assert shipped > 0.0
    for ramp_s in (shipped, 0.0):
        cfg = dataclasses.replace(
            CFG,
            supervisor=dataclasses.replace(
                CFG.supervisor, resume_after_hold=ramp_s, speed_up_time=0.0
            ),
        )
        robot = HoldingPanda(at=10**9, swing=swing)
        sup = supervisor(cfg=cfg, robot=robot)
        run_more(sup, hand, 0.7)
        assert sup.phase is RobotPhase.TO_SLOT and sup.k_tau == 1.0
        before, steps = sup.dmp_state, int(round(PERIOD * CFG.control.rate_hz))
        robot.at, robot.held_for = robot.commands + 7, 0.0
        sup.tick(hand.read(0.0), PERIOD)
        assert robot.commands == robot.at and robot.holds == 1
        assert robot.held_for == pytest.approx((steps - 7) / CFG.control.rate_hz)
        expected, _, _ = sup.cycle.dmp.advance(before, 1.0 / CFG.control.rate_hz, 7)
        np.testing.assert_allclose(sup.dmp_state.y, expected.y, atol=1e-12)
        assert [e.kind for e in sup.events].count("robot_held") == 0  # seen on the next sample
        ks, swings, waits = [], [], []
        for _ in range(int(round((swing + ramp_s) * RATE)) + 4):
            sup.tick(hand.read(0.0), PERIOD)
            ks.append(sup.k_tau)
            swings.append(robot.swinging())
            waits.append(sup.waiting_after_hold)
        held = [e for e in sup.events if e.kind == "robot_held"]
        assert len(held) == 1 and held[0].holds == 1 and held[0].to_dict()["holds"] == 1
        ks, swings = np.array(ks), np.array(swings)
        # stopped while the arm swings, through the target too (a sample within 5 mm of it)
        assert np.any(np.abs(swings[swings != 0.0]) < CFG.supervisor.arrive_tolerance)
        # the state a sample sees is the last one's, and the arm's speed is over a sample: k_tau
        # is 0 for two samples after the swing's last one
        waited = int(np.flatnonzero(swings != 0.0)[-1]) + 2
        assert np.all(ks[: waited + 1] == 0.0), ks[: waited + 1]
        (resumed,) = [e for e in sup.events if e.kind == "robot_resumed"]
        assert resumed.after == pytest.approx(waited * PERIOD, abs=1e-4)
        assert waits[waited] == pytest.approx(resumed.after) and waits[waited + 1] is None
        assert ks[-1] == 1.0
        if ramp_s > 0.0:  # from 0 by PERIOD / ramp_s a sample: no jump back to full speed
            rising = np.diff(ks[waited:])[: int(ramp_s * RATE) - 1]
            np.testing.assert_allclose(rising, PERIOD / ramp_s)
        else:
            assert ks[waited + 1] == 1.0


class RecordingPanda(SimulatedPanda):
    """A simulated Panda that keeps the TCP position of every command, one a control step."""

    def __init__(self):
        super().__init__(CFG, Pose(motions().pick_position, motions().pick_orientation))
        self.sent: list[np.ndarray] = []

    def command(self, pose: Pose) -> None:
        super().command(pose)
        self.sent.append(np.array(pose.position, float))


def test_a_hand_that_leaves_at_once_eases_the_robot_back_to_full_speed():
    """The hand within d_u beside the TCP on its way to a slot for 0.5 s, then far away at once
    (a dragged hand): k_tau falls to epsilon in that sample, then rises by PERIOD /
    speed_up_time a sample, so the commanded TCP's speed steps by at most that share of full
    speed in a control step (at most 0.17 of the fastest the DMP goes).  With speed_up_time 0 (the paper's k_tau,
    the distance's alone) it steps from rest to full speed in one control step: checked here."""
    far = np.array([-0.5, -0.6, 0.3])  # far from the robot: full speed
    shipped = CFG.supervisor.speed_up_time
    assert shipped > 0.0
    for up in (shipped, 0.0):
        cfg = dataclasses.replace(
            CFG, supervisor=dataclasses.replace(CFG.supervisor, speed_up_time=up)
        )
        robot = RecordingPanda()
        sup = supervisor(cfg=cfg, robot=robot)
        hand = VirtualHand(far, RATE)
        for _ in range(int(3 * RATE)):  # on its way to a slot, near its fastest
            sup.tick(hand.read(0.0), PERIOD)
            if sup.phase is RobotPhase.TO_SLOT and sup.cycle.tcp_speed(1.0) > 0.4:
                break
        assert sup.phase is RobotPhase.TO_SLOT and sup.k_tau == 1.0
        full = sup.cycle.tcp_speed(1.0)
        assert full > 0.4
        hand.set(sup.tcp + np.array([0.0, 0.0, 0.6 * CFG.safety.d_u]))
        sup.tick(hand.read(0.0), PERIOD)
        assert sup.k_tau < 1e-6  # falls at once
        run_more(sup, hand, 0.5)
        hand.set(far)
        first, ks = len(robot.sent) - 1, []
        for _ in range(int(round(0.5 * RATE))):
            sup.tick(hand.read(0.0), PERIOD)
            ks.append(sup.k_tau)
        assert sup.phase is RobotPhase.TO_SLOT and ks[-1] == 1.0
        sent = np.array(robot.sent[first:])  # from where it stood
        speed = np.linalg.norm(np.diff(sent, axis=0), axis=1) * CFG.control.rate_hz
        steps = np.abs(np.diff(speed, prepend=0.0))  # from rest
        if up > 0.0:
            rise = PERIOD / up
            assert ks[0] == pytest.approx(rise)
            assert np.all(np.diff(ks) <= rise + 1e-12)
            assert ks[int(math.ceil(up * RATE - 1e-9)) - 2] < 1.0  # not full speed before
            top = speed.max()  # at k_tau 1, later on the DMP's path
            assert steps.max() < 1.05 * rise * top, (steps.max(), rise * top)
        else:
            assert ks[0] == 1.0 and steps.max() > 0.9 * full


def test_bad_period_is_refused():
    with pytest.raises(ValueError, match="period"):
        supervisor().tick(START, 0.0)


# -------------------------------------------------------------- properties over random hand paths

box_lo = np.array([-0.45, -0.40, 0.0])
box_hi = np.array([0.70, 0.65, 0.45])
waypoint = st.tuples(*(st.floats(float(lo), float(hi)) for lo, hi in zip(box_lo, box_hi)))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    waypoints=st.lists(waypoint, min_size=2, max_size=6),
    seconds=st.lists(st.floats(0.2, 1.5), min_size=6, max_size=6),
    dropout=st.floats(0.0, 0.3),
    seed=st.integers(0, 1000),
)
def test_property_stop_within_d_u_finite_states_unique_placements(
    waypoints, seconds, dropout, seed
):
    rng = np.random.default_rng(seed)
    points = [START] + [np.array(w) for w in waypoints]
    path = [np.repeat(START[None], 10, 0)]
    for a, b, s in zip(points[:-1], points[1:], seconds):
        n = max(2, int(s * RATE))
        path.append(a + (b - a) * np.linspace(0, 1, n)[:, None])
    path = np.concatenate(path)
    path[rng.random(len(path)) < dropout] = np.nan
    sup = supervisor(predictor=FixedIntent([rng.dirichlet(np.ones(4)) for _ in range(20)]))
    run(sup, VirtualHand.scripted(path, RATE), len(path) / RATE + 1.0)
    # the TCP speed over every control step with the hand within d_u: zero up to the paper's epsilon
    assert sup.metrics.max_speed_below_d_u <= 1e-6
    assert sup.dmp_state is None or sup.dmp_state.is_finite()
    assert placements_are_unique(sup.events)


def benchmark_cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    command = [sys.executable, "-m", "hrc_viz.supervisor", "benchmark", *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout)


def test_the_benchmark_refuses_a_model_of_another_rate_than_its_worker(tmp_path):
    """Its cells would have run without the model (the supervisor does not use it) and been
    tabled as the model's; and one whose classes are the slots in another order."""
    import torch
    from conftest import ROOT, run_cli

    models = tmp_path / "models"
    models.mkdir()
    ckpt = torch.load(ROOT / "models" / "lstm.pt", weights_only=False, map_location="cpu")
    ckpt["rate_hz"] = 60.0
    torch.save(ckpt, models / "lstm.pt")
    args = ["benchmark", "--test", str(ROOT / DEMO), "--models", "lstm", "--models-dir", str(models),
            "--seeds", "1", "--duration", "5", "--out", str(tmp_path / "out")]  # fmt: skip
    proc = run_cli("hrc_viz.supervisor", *args)
    assert proc.returncode == 2 and not (tmp_path / "out").exists()
    assert "learnt from hand samples at 60 Hz, but the hand comes at 30 Hz" in proc.stderr
    assert "demo_recordings.npz is the hand here" in proc.stderr
    ckpt["rate_hz"], ckpt["class_names"] = 30.0, ["slot_4", "slot_3", "slot_2", "slot_1"]
    torch.save(ckpt, models / "lstm.pt")  # the slots in another order: refused the same way
    proc = run_cli("hrc_viz.supervisor", *args)
    assert proc.returncode == 2 and "as its classes in another order" in proc.stderr
    from test_app import moved_model

    moved = moved_model(tmp_path, (1.2, 0.9, 0.4))  # trained in a lab's own frame
    moved.rename(models / "lstm.pt")
    proc = run_cli("hrc_viz.supervisor", *args)
    assert proc.returncode == 2 and not (tmp_path / "out").exists()
    assert "lstm.pt: its training reaches lie around (+1.14, +0.89, +0.51) m" in proc.stderr
    reversed_ = dataclasses.replace(
        load(DEMO), class_names=np.array(["slot_4", "slot_3", "slot_2", "slot_1"])
    )
    reversed_.save(tmp_path / "reversed.npz")  # the worker's labels are slots, so the file too
    args[2], args[4] = str(tmp_path / "reversed.npz"), "none"
    proc = run_cli("hrc_viz.supervisor", *args)
    assert (
        proc.returncode == 2
        and "reversed.npz has the workcell's slots as its classes" in proc.stderr
    )


def test_collaboration_benchmark_cli_writes_tables_json_and_plot_and_resumes(tmp_path):
    test = tmp_path / "test.npz"
    load(DEMO).save(test)
    out = tmp_path / "out"
    args = ["--test", str(test), "--duration", "20", "--models", "none", "oracle", "--policies",
            "paper", "time", "--workers", "avoiding", "own-order", "--conflicts", "costly",
            "--seeds", "2", "--jobs", "2", "--out", str(out)]  # fmt: skip
    proc = benchmark_cli(*args)
    assert proc.returncode == 0, proc.stderr
    payload = json.loads((out / "collaboration.json").read_text())
    groups = {(g["worker"], g["model"], g["policy"]): g for g in payload["groups"]}
    assert set(groups) == {
        (w, m, p)
        for w in ("avoiding", "own-order")
        for m, p in (("none", "fixed"), ("oracle", "paper"), ("oracle", "time"))
    }
    assert len(payload["cells"]) == 2 * 3 * 2
    for g in groups.values():
        mean = g["mean"]
        assert g["seeds"] == 2 and g["duration_s"] == pytest.approx(20.0)
        assert mean["total_ppm"] == pytest.approx(mean["robot_ppm"] + mean["worker_ppm"])
        assert mean["robot_ppm"] > 0 and mean["worker_ppm"] >= 3 * 3  # >= 3 parts in 20 s
        assert 0.0 <= mean["h_idle"] <= 1.0 and 0.0 <= mean["c_act"] <= 1.0
        assert mean["c_act"] <= 1.0 - max(mean["h_idle"], mean["r_idle"]) + 1e-9
        assert mean["max_speed_within_d_u_m_s"] <= 1e-6
        parts_time = sum(v for k, v in mean.items() if k.startswith("part_"))
        assert parts_time * mean["robot_ppm"] / 60 * 20 == pytest.approx(20.0, rel=0.05)
    table = (out / "collaboration.md").read_text()
    assert "| parts per minute, total |" in table and "F-DEL" in table and " ± " in table
    assert "| oracle / time | avoiding | costly |" in table  # the goal check
    assert (out / "collaboration.png").stat().st_size > 10_000
    # a second run finds every cell done and rewrites the same tables
    again = benchmark_cli(*args)
    assert again.returncode == 0 and "12/12" in again.stderr
    assert (out / "collaboration.md").read_text() == table
    proc = benchmark_cli("--test", str(tmp_path / "no.npz"), timeout=60)
    assert proc.returncode == 2 and "python -m hrc_viz.data generate" in proc.stderr


def test_the_benchmark_runs_a_baseline_fit_on_its_training_file_and_refuses_one_it_cannot_fit(
    tmp_path,
):
    """``--models minimum-jerk``: fit on ``--train`` and streamed in every cell; a cell is
    done only if fit on the same file (another ``--train`` runs it again), a ``+p`` cell only
    if its scale was fit as now; a missing training file and one at another rate are refused
    before any cell runs."""
    test = tmp_path / "test.npz"
    load(DEMO).save(test)
    out = tmp_path / "out"

    def bench(train, timeout: float = 300) -> subprocess.CompletedProcess:
        return benchmark_cli("--test", str(test), "--train", str(train), "--duration", "20",
                             "--models", "none", "minimum-jerk", "minimum-jerk+p", "--policies", "paper",
                             "--workers", "own-order", "--conflicts", "costly", "--seeds", "1",
                             "--jobs", "1", "--out", str(out), timeout=timeout)  # fmt: skip

    proc = bench(test)
    assert proc.returncode == 0, proc.stderr
    assert "note: minimum-jerk is a rule, not a network" in proc.stdout
    payload = json.loads((out / "collaboration.json").read_text())
    groups = {(g["model"], g["policy"]): g["mean"] for g in payload["groups"]}
    assert set(groups) == {
        ("none", "fixed"),
        ("minimum-jerk", "paper"),
        ("minimum-jerk+p", "paper"),
    }
    rule, plan = groups["minimum-jerk", "paper"], groups["none", "fixed"]
    assert rule["robot_ppm"] > 0
    # the rule acted: the fixed plan never switches for a prediction, the rule's robot did
    assert rule["switches_per_part"] > plan["switches_per_part"]
    cells = {p.name: p for p in (out / "cells").glob("*minimum-jerk*.json")}
    sure = json.loads(next(p for n, p in cells.items() if "+p" not in n).read_text())
    with_p = next(p for n, p in cells.items() if "+p" in n)
    assert sure["train"] == str(test) and "scale_fit" not in sure
    assert json.loads(with_p.read_text())["scale_fit"] == SCALE_FIT
    older = json.loads(with_p.read_text())
    del older["scale_fit"]  # a +p cell of before the scale was fit across people
    with_p.write_text(json.dumps(older))
    again = bench(test)
    assert again.returncode == 0 and "2/3" in again.stderr  # that cell alone run again
    load(DEMO).save(tmp_path / "train2.npz")
    again = bench(tmp_path / "train2.npz")
    assert again.returncode == 0 and "1/3" in again.stderr  # none's cell read back, the rules' run

    proc = bench(tmp_path / "no.npz", timeout=60)
    assert proc.returncode == 2 and "(--train, for the baselines)" in proc.stderr
    assert "python -m hrc_viz.data generate" in proc.stderr
    dataclasses.replace(load(DEMO), rate_hz=60.0).save(tmp_path / "fast.npz")
    proc = bench(tmp_path / "fast.npz", timeout=60)
    assert proc.returncode == 2 and "at 60 Hz, but the hand comes at 30 Hz" in proc.stderr
    assert "the baselines are fit on --train" in proc.stderr


def test_a_hovering_robot_waits_above_a_filled_slot_and_places_once_the_model_is_new():
    """The time-aware policy does not retreat when only the worker's slot is free, and does not deadlock."""
    from hrc_viz.policy import TimeAwarePolicy

    sure_of_4 = [[0.25] * 4] * 10 + [[0.02, 0.03, 0.05, 0.9]]
    sup = supervisor(predictor=FixedIntent(sure_of_4), policy=TimeAwarePolicy())
    for slot in (0, 1, 2):
        sup.occupancy.place(slot, Occupant.HUMAN)
    run(sup, VirtualHand(START, RATE), 1.0)  # picks and heads for the only free slot
    assert sup.goal == 3 and sup.phase is RobotPhase.TO_SLOT
    slow_reach = hand_path(3, seconds=4.0)
    run(sup, VirtualHand.scripted(slow_reach, RATE), 10.0)
    kinds = [e.kind for e in sup.events]
    assert "retreat" not in kinds
    switch = next(e for e in sup.events if e.kind == "switch")
    assert switch.from_slot == 3 and switch.to_slot in (0, 1, 2)  # away, to a filled slot
    hovering = [e for e in sup.events if e.kind == "robot_phase" and e.phase == "hovering"]
    assert hovering and hovering[0].slot in (0, 1, 2)  # above a filled slot, not the worker's
    order = [kinds.index(k) for k in ("human_place", "new_casting_model", "robot_place")]
    assert order == sorted(order)  # the worker fills slot 4, a new model, then the robot places
    robot_place = next(e for e in sup.events if e.kind == "robot_place")
    new_model = next(e for e in sup.events if e.kind == "new_casting_model")
    assert robot_place.t - new_model.t < 1.5  # it was waiting right there
    assert placements_are_unique(sup.events)
    assert sup.metrics.max_speed_below_d_u <= 1e-6


def test_worker_replay_holds_mid_reach_while_told_and_reports_the_real_reach_times():
    ds = load(DEMO)
    free = WorkerReplay.from_order(ds, [0], CFG)
    held = WorkerReplay.from_order(ds, [0], CFG)
    waits = iter([False] * 5 + [True] * 30)
    held.hold = lambda slot: next(waits, False)
    run_free, run_held = [], []
    for i in range(200):
        run_free.append(free.read(i / RATE))
        run_held.append(held.read(i / RATE))
    assert held.held_time == pytest.approx(30 / RATE)
    (t0, t1, _, _), (h0, h1, _, _) = free.reaches[0], held.reaches[0]
    assert h0 == pytest.approx(t0) and h1 == pytest.approx(t1 + 30 / RATE)
    # the hand stood still for those 30 samples, then went on where it had stopped
    start = int(round(t0 * RATE))
    stood = np.array(run_held[start + 5 : start + 36])
    assert np.ptp(stood, axis=0).max() < 1e-12
    np.testing.assert_allclose(run_held[start + 36 :][:50], run_free[start + 6 :][:50])


def test_a_held_worker_waits_at_most_its_patience_in_each_reach_then_reaches_on():
    """A robot crawling at the speed scaling's k_tau towards the hand's slot never leaves it: the
    worker must give up waiting, or both stand still for good (a benchmark cell once held 216 of 300 s)."""
    ds = load(DEMO)
    patience = CFG.supervisor.worker.patience
    free = WorkerReplay.from_order(ds, [0, 1], CFG)
    held = WorkerReplay.from_order(ds, [0, 1], CFG)
    held.hold = lambda slot: True  # the robot never leaves
    n = int(round((free.duration() + 2 * patience + 1.0) * RATE))
    for i in range(n):
        free.read(i / RATE)
        held.read(i / RATE)
    assert held.finished((n - 1) / RATE)
    assert held.held_time == pytest.approx(2 * patience, abs=1 / RATE)
    for (t0, t1, j, _), (h0, h1, k, _), late in zip(
        free.reaches, held.reaches, (patience, 2 * patience)
    ):
        assert j == k and h0 == pytest.approx(t0 + late - patience, abs=1.5 / RATE)
        assert h1 == pytest.approx(t1 + late, abs=1.5 / RATE)  # waited, then the whole reach


def test_conflicts_count_reach_ends_and_arrivals_and_which_came_before_onset():
    """A conflict: the robot aims at a reach's slot as it ends, or starts placing where the worker reaches."""
    from hrc_viz.collaboration import count_conflicts
    from hrc_viz.supervisor import EventKind
    from hrc_viz.supervisor.events import Event

    rate, n = 10.0, 60
    goal, target, moving = np.full(n, 2), np.full(n, -1), np.zeros(n, int)
    target[10:20] = 1  # reach 1 -> slot 1, seen from sample 14
    moving[14:20] = 1
    target[30:40] = 2  # reach 2 -> slot 2 (the robot's goal), never seen (lost in the start area)
    reaches = [(1.0, 2.0, 0, 1), (3.0, 4.0, 1, 2)]

    def placing(t: float, slot: int) -> Event:
        return Event(t=t, kind=EventKind.ROBOT_PHASE, phase=RobotPhase.PLACING.value, slot=slot)

    events = [
        placing(1.2, 1),  # where the worker reaches, before onset
        placing(1.6, 1),  # the same, after onset
        placing(1.8, 3),  # elsewhere: no conflict
        Event(t=1.9, kind=EventKind.ROBOT_PHASE, phase=RobotPhase.HOVERING.value, slot=1),
    ]
    # reach 2 ends with the robot aiming at its slot: one more; reach 1 ends while it aims at 2
    assert count_conflicts(reaches, events, goal, target, moving, rate) == (3, 1)
    moving[:] = 1
    assert count_conflicts(reaches, events, goal, target, moving, rate) == (3, 0)


def test_mean_interval_is_students_t():
    from hrc_viz.collaboration import mean_interval

    mean, half = mean_interval([1.0, 2.0, 3.0, 4.0, 5.0])
    # sd = sqrt(2.5), t_{0.975, 4} = 2.776
    assert mean == 3.0 and half == pytest.approx(2.776 * np.sqrt(2.5) / np.sqrt(5), rel=1e-6)
    assert mean_interval([2.0]) == (2.0, 0.0)


def test_the_own_order_worker_keeps_its_order_whatever_the_robot_does():
    from hrc_viz.collaboration import FreeSlotWorker, OwnOrderWorker

    ds = load(DEMO)
    sup = supervisor()
    own = OwnOrderWorker(ds, np.random.default_rng(3), sup)
    slots = [int(ds.labels[own.next_reach()]) for _ in range(8)]
    assert slots == own.order * 2  # its permutation, over and over
    # the robot placing in the worker's next slot changes nothing for it; the avoiding worker keeps out
    nxt = own.order[own.k]
    sup.cycle.goal, sup.cycle.phase = nxt, RobotPhase.PLACING
    assert int(ds.labels[own.next_reach()]) == nxt
    avoiding = FreeSlotWorker(ds, np.random.default_rng(3), sup)
    assert all(int(ds.labels[avoiding.next_reach()]) != nxt for _ in range(20))
    # a filled slot is skipped: the one after it in the order comes next
    skipped, after = own.order[own.k], own.order[(own.k + 1) % 4]
    sup.occupancy.place(skipped, Occupant.ROBOT)
    assert int(ds.labels[own.next_reach()]) == after


def test_the_confidence_policy_hovers_while_the_worker_is_undecided_and_places_after_without_deadlock():
    from hrc_viz.policy import ConfidencePolicy

    undecided = [[0.25, 0.25, 0.25, 0.25]]  # never sure: every slot's risk stays at 0.25
    policy = ConfidencePolicy(place_risk=0.2, max_hold=6.0)  # longer than this worker takes
    sup = supervisor(predictor=FixedIntent(undecided), policy=policy)
    run(sup, VirtualHand(START, RATE), 1.0)
    run(sup, VirtualHand.scripted(hand_path(3, seconds=4.0), RATE), 10.0)
    hover = next(e for e in sup.events if e.kind == "robot_phase" and e.phase == "hovering")
    placing = next(e for e in sup.events if e.kind == "robot_phase" and e.phase == "placing")
    human = next(e for e in sup.events if e.kind == "human_place")
    assert (
        hover.t < human.t <= placing.t < human.t + 0.1
    )  # waited while the worker moved, then placed
    assert placements_are_unique(sup.events) and sup.metrics.robot_parts == 1


def costly_session(policy, seconds: float = 60.0):
    """The benchmark's avoiding worker, who waits mid-reach while the robot is at its slot, for ``seconds``.

    This worker never runs out of patience, so that the policy alone must keep the two from waiting
    for each other.
    """
    from hrc_viz.collaboration import FreeSlotWorker

    ds = load(DEMO)
    sup = supervisor(predictor=FixedIntent([[0.25] * 4]), policy=policy)  # a worker never predicted
    worker = FreeSlotWorker(ds, np.random.default_rng(0), sup)
    endless = dataclasses.replace(CFG.supervisor.worker, patience=1e9)
    cfg = dataclasses.replace(CFG, supervisor=dataclasses.replace(CFG.supervisor, worker=endless))
    source = WorkerReplay(ds, worker.next_reach, cfg)
    source.hold = worker.robot_at
    run(sup, source, seconds)
    return sup, source


def test_the_confidence_policys_wait_cannot_deadlock_with_a_worker_who_waits_for_the_robot():
    from hrc_viz.policy import AnticipatingPolicy, ConfidencePolicy

    for policy in (ConfidencePolicy(), AnticipatingPolicy()):  # anticipate waits as confidence does
        sup, source = costly_session(policy)
        assert sup.metrics.robot_parts >= 5 and sup.metrics.human_parts >= 8  # both keep working
        assert source.held_time < 15.0
    # the control: a pure yield (wait as long as the worker may come) freezes both for good
    stuck, stuck_source = costly_session(ConfidencePolicy(max_hold=1e9))
    assert stuck.metrics.robot_parts <= 2 and stuck_source.held_time > 30.0


def test_the_anticipate_policy_learns_an_own_order_worker_and_sets_off_elsewhere():
    """Against the benchmark's own-order worker, once the habits are learnt, the robot seldom sets off
    for the slot the worker takes next; the lowest free slot (confidence, with no motion) often does."""
    from hrc_viz.collaboration import OwnOrderWorker
    from hrc_viz.policy import POLICIES

    def session(name):
        ds = load(DEMO)
        sup = supervisor(predictor=FixedIntent([[0.25] * 4]), policy=POLICIES[name]())
        worker = OwnOrderWorker(ds, np.random.default_rng(1), sup)
        source = WorkerReplay(ds, worker.next_reach, CFG)
        hits, setoffs, phase = 0, 0, sup.phase
        for i in range(int(240.0 * RATE)):
            sup.tick(source.read(i / RATE), 1.0 / RATE)
            if phase.value == "picking" and sup.phase.value == "to_slot" and i / RATE > 60.0:
                free = set(sup.occupancy.free_slots())
                order = worker.order[worker.k :] + worker.order[: worker.k]
                # the two slots the worker fills next: the one under way (if any), then its order's
                under_way = [] if source.target is None else [source.target]
                upcoming = under_way + [k for k in order if k in free and k not in under_way]
                if set(free) - set(upcoming[:2]):  # a slot the worker will not take soon is free
                    setoffs += 1
                    hits += sup.goal in upcoming[:2]
            phase = sup.phase
        return sup, setoffs, hits

    sup, setoffs, hits = session("anticipate")
    assert sup.placements.habits.observed >= 10 and setoffs >= 8
    _, plain_setoffs, plain_hits = session("confidence")
    assert hits / setoffs < 0.15 < 0.3 < plain_hits / plain_setoffs
