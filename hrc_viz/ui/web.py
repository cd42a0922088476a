"""The web app: the viser scene and GUI over the app loop (``python app.py`` -> http://localhost:8080).

Panels (``server.gui`` is shared by every browser tab, so all tabs show and
steer the same session; closing a tab changes nothing for the others):

* **Status**: onset state, the worker's predicted slot and confidence, the
  robot's phase and goal, k_tau, hand-TCP distance, tracking; p(slot) bars and
  a uPlot of p(slot) over the current motion.
* **Hand**: mode (virtual hand: drag the orange gizmo; replay; camera, where
  the app was started with ``--camera`` or ``--frames``: the tracked
  fingertip), the replay file, trajectory (-1: all, in order), play / pause,
  speed, step, reset.
* **Safety**: d_s and d_u (d_u < d_s is kept: a d_u at or above d_s is
  lowered to just below it).
* **Robot DMPs**: alpha_x and K_p; the taught motions are re-fitted and used
  from the robot's next reach on.
* **Model**: LSTM, transformer, P&F, none (fixed plan) or the oracle, from the
  next motion onset on; the robot's slot policy (paper, time, confidence,
  anticipate) and the prediction threshold (``supervisor.prediction_confidence``),
  from the next hand sample on; adapting to this worker.
"""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import viser
from viser import uplot

from hrc_viz.config import Config
from hrc_viz.data import Dataset
from hrc_viz.policy import POLICIES
from hrc_viz.supervisor.tracking import DROP_SHARE
from hrc_viz.ui.drag import on_table_plane, vertical
from hrc_viz.ui.loop import CAMERA, AppLoop
from hrc_viz.ui.robot_view import RobotView
from hrc_viz.ui.scene import (
    RIGHT,
    SLOT_COLOURS,
    UNKNOWN,
    WRONG,
    WorkcellScene,
    light,
    slot_colour,
)
from hrc_viz.workcell import Workcell

PLOT_SAMPLES = 120  # samples of p(slot) kept in the plot
LEGEND = """\
- **magenta sphere**: the worker's hand; drag it (Shift + drag: up and down)
- **slots**: grey free, orange filled by the worker, blue filled by the robot
- **trail** of the current reach: green while the prediction is right, red while wrong
  (replay); in the predicted slot's colour (virtual hand, camera)
- **blue line**: the robot's remaining DMP path; **small blue sphere**: its goal
- boxes: start area (yellow), casting model (green), loading area (blue)
"""


def _hex(rgb) -> str:
    r, g, b = rgb
    return f"#{r:02x}{g:02x}{b:02x}"


def unfit_line(intent) -> str:
    """While the model in use is not used for its rate (``PredictionFilter``), that, with both
    rates; and where another model was picked since, that it takes over at the next reach."""
    if intent.refused is None or intent.hand_hz is None:
        return ""
    line = (
        f"**not used:** the model learnt from samples at {intent.refused.rate_hz:g} Hz and the "
        f"hand comes at {intent.hand_hz:g} Hz, so the robot keeps to its plan"
    )
    if intent.replacing:
        line += " (the model picked since takes over at the next reach)"
    return line


def hand_status(view) -> str:
    """The status line's word on the hand: seen, or missing for how long; and, while a live
    camera drops :data:`DROP_SHARE` or more of its frames, how many: dropped while the
    tracker was busy (a tracker slower than the camera), or not made (the camera runs below
    its rate: a long exposure), which call for different mends."""
    text = "seen" if view.hand_missing_for < 1e-9 else f"missing {view.hand_missing_for:.2f} s"
    share, unmade = view.dropped_share, view.unmade_share
    if share < DROP_SHARE:
        return text
    if unmade <= 0.0:
        return text + f" (camera: {share:.0%} of frames dropped)"
    if unmade >= share:
        return text + f" (camera: {share:.0%} of samples not made: it runs below its rate)"
    return text + (
        f" (camera: {share:.0%} of samples missed: {share - unmade:.0%} dropped, "
        f"{unmade:.0%} not made)"
    )


class WebApp:
    """Scene, GUI and loop of one viser server; ``loop`` is the thread-safe boundary to the supervisor."""

    def __init__(
        self,
        cfg: Config,
        port: int,
        replay: Dataset,
        replay_file: str,
        model_files: dict[str, Path],
        replay_files: list[str],
        model: str = "lstm",
        robot=None,
        camera=None,
        camera_label: str = "",
    ) -> None:
        from hrc_viz.intent.streaming import (
            file_baseline_note,
            file_slot_note,
            file_start_note,
            open_model,
        )

        self.cfg = cfg
        self.server = viser.ViserServer(host=cfg.app.host, port=port, label="hrc_viz")
        self.server.gui.configure_theme(control_width="medium")
        light(self.server, cfg.app.lighting)
        cell = Workcell.from_config(cfg.workcell)
        self.scene = WorkcellScene(self.server, cell)

        def rules_p() -> bool:  # a fitted baseline: with its p, or always sure (the Model panel)
            loop = getattr(self, "loop", None)  # None while the loop makes its first model
            return (cfg if loop is None else loop.cfg).intent.rule_probabilities

        predictors = {
            name: (lambda p=path: open_model(p, cell.n_slots, cell, rules_p()))
            for name, path in model_files.items()
        }
        predictors["none"] = None

        said = {  # what each model file's notes say, but for a rule's (below)
            name: (
                file_start_note(path, cfg.onset.rest_lookback, name),
                file_slot_note(path, cell, name),
            )
            for name, path in model_files.items()
        }
        rule_notes = {  # a fitted baseline's, as its p are on or off ("" for a network)
            on: {name: file_baseline_note(path, name, on) for name, path in model_files.items()}
            for on in (True, False)
        }
        self.model_notes = {  # said in the panel while that model is chosen, rules' p on / off
            on: {
                name: note
                for name in model_files
                if (note := "  \n".join(n for n in (*said[name], rule_notes[on][name]) if n))
            }
            for on in (True, False)
        }
        # the fitted baselines among the models: the Model panel can switch their p off and on
        self.rules = [name for name in model_files if rule_notes[False][name]]
        self._ticks = 0
        self._shown_path = None
        self.model_choices = (*model_files, "none", "oracle")
        self._gui_lock = threading.Lock()
        self.loop = AppLoop(
            cfg,
            replay,
            replay_file,
            predictors,
            model=model,
            on_tick=self.render,
            robot=robot,
            camera=camera,
            camera_label=camera_label,
        )
        self.robot_view = RobotView(
            self.server,
            self.loop.display_model,
            self.loop.supervisor.view().joints,
            cfg.robot.display_mesh_cell,
        )
        self._build_gui(replay_files, len(replay))
        self._grab: tuple[np.ndarray, np.ndarray] | None = None  # (hand, grab point) at drag start
        hand = self.scene.hand
        hand.on_drag("left")(self._drag_on_table)
        hand.on_drag("left", modifier="shift")(self._drag_up_down)

    # ------------------------------------------------------------------ the hand, by mouse

    def _hand_now(self) -> np.ndarray:
        with self.loop.lock:
            view = self.loop.state.view
        if view is not None and view.hand is not None:
            return view.hand
        return np.array(self.cfg.workcell.start_area.center, float)

    def _start_grab(self, event) -> None:
        hand = self._hand_now()
        self._grab = (hand, np.array(event.start_position, float))
        if self.loop.state.mode != "virtual hand":  # grabbing the replayed hand takes it over
            self.loop.send("hand", hand)
            self._set_mode("virtual hand")

    def _drag_on_table(self, event) -> None:
        """Drag: the hand slides on the table plane at its height, under the pointer."""
        if event.phase == "start" or self._grab is None:
            self._start_grab(event)
        hand, grabbed = self._grab
        camera = np.array(event.client.camera.position, float)
        point = on_table_plane(camera, np.array(event.end_position, float), grabbed[2])
        if point is not None:
            self.loop.send("hand", hand + (point - grabbed) * np.array([1.0, 1.0, 0.0]))
        if event.phase == "end":
            self._grab = None

    def _drag_up_down(self, event) -> None:
        """Shift + drag: the hand moves up and down only."""
        if event.phase == "start" or self._grab is None:
            self._start_grab(event)
        hand, grabbed = self._grab
        self.loop.send("hand", vertical(hand, np.array(event.end_position), grabbed[2] - hand[2]))
        if event.phase == "end":
            self._grab = None

    def _set_mode(self, mode: str) -> None:
        self.mode.value = mode  # viser calls the dropdown's callback at once: it sends "mode"

    # ------------------------------------------------------------------ GUI

    def _build_gui(self, replay_files: list[str], n_trajectories: int) -> None:
        gui, loop, cfg = self.server.gui, self.loop, self.cfg
        with gui.add_folder("Status"):
            self.status = gui.add_markdown("starting ...")
            self.bars = [
                gui.add_progress_bar(0.0, color=_hex(SLOT_COLOURS[i]))
                for i in range(len(cfg.workcell.slots))
            ]
            self.bar_labels = gui.add_markdown("")
            x = np.arange(PLOT_SAMPLES, dtype=float)
            self.plot = gui.add_uplot(
                data=(x, *[np.full(PLOT_SAMPLES, np.nan) for _ in self.bars]),
                series=(
                    uplot.Series(label="sample"),
                    *[
                        uplot.Series(label=f"slot {i + 1}", stroke=_hex(c), width=2)
                        for i, c in enumerate(SLOT_COLOURS[: len(self.bars)])
                    ],
                ),
                scales={
                    "x": uplot.Scale(time=False, auto=True),
                    "y": uplot.Scale(range=(0.0, 1.0)),
                },
                title="p(slot) over the motion",
                aspect=1.6,
            )
        with gui.add_folder("Legend", expand_by_default=False):
            gui.add_markdown(LEGEND)
        with gui.add_folder("Hand"):
            mode = self.mode = gui.add_dropdown(
                "Mode",
                loop.modes,
                initial_value=loop.state.mode,
                hint="virtual hand: drag the magenta hand (Shift + drag: up and down)"
                + ("; camera: the fingertip the camera tracks" if loop.camera else ""),
            )

            replay_file = gui.add_dropdown(
                "Replay file", replay_files, initial_value=loop.state.replay_file
            )
            self.trajectory = gui.add_number(
                "Trajectory (-1: all)", -1, min=-1, max=n_trajectories - 1, step=1
            )
            self.replay_time = gui.add_slider(
                "Replay time (s)",
                0.0,
                max(round(loop.replay_duration, 1), 0.1),
                0.1,
                0.0,
                hint="jump to a moment of the replay (the supervisor is re-run up to it)",
            )
            playing = gui.add_checkbox("Playing", True)
            speed = gui.add_slider("Speed", 0.25, 4.0, 0.25, 1.0)
            step = gui.add_button("Step one sample")
            reset = gui.add_button("Reset")
        with gui.add_folder("Send the hand"):
            n_slots = len(cfg.workcell.slots)
            reach = gui.add_button_group("Reach slot", tuple(str(k + 1) for k in range(n_slots)))
            subject = gui.add_number(
                "Subject", 0, min=0, max=cfg.synthetic.n_subjects - 1, step=1,
                hint="which synthetic worker makes the reach",
            )  # fmt: skip
            reach_speed = gui.add_slider(
                "Reach speed", 0.5, 2.0, 0.1, 1.0, hint="times the subject's pace"
            )
            sequence = gui.add_text("Sequence", "1, 4, 2", hint="slots, reached in turn")
            run_sequence = gui.add_button("Run sequence")
        with gui.add_folder("Safety"):
            self.d_s = gui.add_slider(
                "d_s (m)",
                0.06,
                0.8,
                0.01,
                cfg.safety.d_s,
                hint="full speed beyond this hand-TCP distance",
            )
            self.d_u = gui.add_slider(
                "d_u (m)",
                0.01,
                0.5,
                0.01,
                cfg.safety.d_u,
                hint="stop below this distance; kept below d_s",
            )
            up = cfg.supervisor.speed_up_time
            speed_up = gui.add_slider(
                "Speed-up time (s)",
                0.0,
                max(1.0, up),
                0.05,
                up,
                hint="k_tau rises from 0 to 1 over at least this time after a slow-down or stop "
                "(the hand, lost tracking, a hold; supervisor.speed_up_time); it falls at once. "
                "0: back at once, the paper's",
            )
        with gui.add_folder("Robot DMPs"):
            alpha = gui.add_slider(
                "alpha_x",
                1.0,
                12.0,
                0.5,
                cfg.dmp.alpha_x,
                hint="phase decay; the DMPs are re-fitted",
            )
            k_p = gui.add_slider(
                "K_p", 20.0, 400.0, 10.0, cfg.dmp.K_p, hint="stiffness; the DMPs are re-fitted"
            )
        with gui.add_folder("Model"):
            model = gui.add_dropdown(
                "Intention model",
                self.model_choices,
                initial_value=loop.state.model,
                hint="lstm, transformer, pf: trained on the demo's people (split 1); lstm-people: "
                "on six more varied people, for a person unlike the demo's; none: the fixed "
                "plan; oracle: the true slot from onset",
            )
            policy = gui.add_dropdown(
                "Slot policy",
                tuple(POLICIES),
                initial_value=loop.state.policy,
                hint="paper: same/adjacent slot -> farthest free, else retreat; time: nearest safe "
                "slot, hover instead of retreat; confidence: least risk under the whole p(slot); "
                "anticipate: confidence, with the worker's next slot learnt from their order",
            )
            confidence = cfg.supervisor.prediction_confidence
            threshold = gui.add_slider(
                "Prediction threshold",
                min(0.3, confidence),
                max(0.99, confidence),
                0.01,
                confidence,
                hint="p(slot) a new predicted slot needs, for "
                f"{cfg.supervisor.prediction_hold_samples} samples in a row, before the robot "
                "reacts (supervisor.prediction_confidence); higher: fewer wrong slots, told later",
            )
            adapt = gui.add_checkbox(
                "Adapt to this worker",
                loop.state.adapt,
                hint="the LSTM's output layer and end-point prior, or a rule's end points, learn "
                "from each finished reach (the slot the hand went to); off, or a reset: the "
                "trained model again",
            )
            if self.rules:  # only where a rule is in the menu
                rules_p = gui.add_checkbox(
                    "Rules' probabilities",
                    loop.state.rule_probabilities,
                    hint=f"{', '.join(self.rules)}: on, a rule's p is the softmax of its scores, "
                    "so the prediction threshold holds its early guesses back; off, it is always "
                    "sure of the slot it names (intent.rule_probabilities)",
                )
                rules_p.on_update(lambda _e: loop.send("rule_probabilities", rules_p.value))
        self.message = gui.add_markdown(self._model_note())

        @mode.on_update
        def _(_e) -> None:
            loop.send("mode", mode.value)

        @replay_file.on_update
        def _(_e) -> None:
            loop.send("replay_file", replay_file.value)

        @self.trajectory.on_update
        def _(_e) -> None:
            loop.send("trajectory", int(self.trajectory.value))

        def send_reaches(slots_text: str) -> None:
            try:
                slots = [int(k) - 1 for k in slots_text.replace(",", " ").split()]
            except ValueError:
                self.message.content = (
                    f"**Sequence: slot numbers 1..{n_slots}, got {slots_text!r}**"
                )
                return
            if self.loop.state.mode != "virtual hand":
                self._set_mode("virtual hand")
            loop.send("reach", slots, int(subject.value), float(reach_speed.value))

        reach.on_click(lambda _e: send_reaches(reach.value))
        run_sequence.on_click(lambda _e: send_reaches(sequence.value))

        @self.replay_time.on_update
        def _(event) -> None:
            if event.client is not None:  # a person moved it (the server moves it while playing)
                loop.send("seek", float(self.replay_time.value))

        playing.on_update(lambda _e: loop.send("play", playing.value))
        speed.on_update(lambda _e: loop.send("speed", speed.value))
        step.on_click(lambda _e: loop.send("step"))
        reset.on_click(lambda _e: loop.send("reset"))
        model.on_update(lambda _e: loop.send("model", model.value))
        policy.on_update(lambda _e: loop.send("policy", policy.value))
        threshold.on_update(lambda _e: loop.send("confidence", threshold.value))
        adapt.on_update(lambda _e: loop.send("adapt", adapt.value))
        speed_up.on_update(lambda _e: loop.send("speed_up", speed_up.value))

        @self.d_s.on_update
        def _(_e) -> None:
            self._safety_changed()

        @self.d_u.on_update
        def _(_e) -> None:
            self._safety_changed()

        def dmp_changed(_e) -> None:
            loop.send("dmp", alpha.value, k_p.value)

        alpha.on_update(dmp_changed)
        k_p.on_update(dmp_changed)

    def _safety_changed(self) -> None:
        with self._gui_lock:
            d_s, d_u = float(self.d_s.value), float(self.d_u.value)
            if d_u >= d_s:  # keep d_u < d_s
                d_u = round(d_s - 0.01, 2)
                self.d_u.value = d_u
            self.loop.send("safety", d_s, d_u)

    # ------------------------------------------------------------------ per tick

    def render(self, loop: AppLoop) -> None:
        """Show the loop's latest view (called by the loop thread after every hand sample)."""
        self._ticks += 1
        # 10 Hz is enough for the trail, the bars and the plot; a paused loop redraws on every command
        refresh = self._ticks % 3 == 0 or not loop.state.playing
        with loop.lock:
            st = loop.state
            view, path, message, decision = st.view, st.path, st.message, st.decision
            mode, reach, source_time = st.mode, st.reach, st.source_time
            if refresh:
                trail, probabilities = list(st.trail), list(st.probabilities)
        self.scene.update(view.hand, view.goal, view.occupancy)
        if view.joints is not None:
            self.robot_view.update(view.joints)
        if path is not self._shown_path:
            self.scene.set_path(path)
            self._shown_path = path
        if refresh:
            points = np.array(
                [p if p is not None else np.full(3, np.nan) for p, _ in trail]
            ).reshape(-1, 3)
            colours = [
                RIGHT
                if k == "right"
                else WRONG
                if k == "wrong"
                else slot_colour(k[1])
                if isinstance(k, tuple)
                else UNKNOWN
                for _, k in trail
            ]
            self.scene.set_trail(points, colours)
            source = "replay: -"
            if mode == "replay":
                self._show_replay_time(source_time, loop.replay_duration)
                source = f"replay: {source_time:.1f} of {loop.replay_duration:.1f} s"
                if reach is not None:
                    source += f", trajectory {reach[0]} (recorded slot {reach[1] + 1})"
            elif mode == CAMERA:
                source = f"camera: {loop.camera_label}"
                if hasattr(loop.camera, "duration"):  # a recording, played again and again
                    source += f", {source_time:.1f} of {loop.camera.duration():.1f} s"
            self._update_status(view, probabilities, message, decision, source)

    def _show_replay_time(self, t: float, duration: float) -> None:
        top = max(round(duration, 1), 0.1)
        if self.replay_time.max != top:
            self.replay_time.max = top
        self.replay_time.value = min(round(t, 1), top)

    def _update_status(self, view, probabilities, message: str, decision: str, source: str) -> None:
        p = view.p if view.p is not None else np.zeros(len(self.bars))
        for bar, value in zip(self.bars, p):
            bar.value = float(100.0 * value)
        self.bar_labels.content = " ".join(f"**{i + 1}**: {v:.2f}" for i, v in enumerate(p))
        predicted = (
            "-"
            if view.p is None
            else f"slot {int(np.argmax(view.p)) + 1} (p = {float(np.max(view.p)):.2f})"
        )
        worker = "-" if view.human_slot is None else f"slot {view.human_slot + 1}"
        goal = "-" if view.goal is None else f"slot {view.goal + 1}"
        tracking = hand_status(view)
        self.status.content = (
            f"t = {view.t:.1f} s &nbsp; onset: **{view.onset_phase}** &nbsp; hand: {tracking}  \n"
            f"prediction: **{predicted}** &nbsp; robot reacts to: {worker}  \n"
            f"robot: **{view.phase.value}**, goal {goal} &nbsp; k_tau = {view.k_tau:.3f} &nbsp; "
            f"hand-TCP = {view.distance:.3f} m  \n"
            f"decision: {decision or '-'}  \n"
            f"{source}" + self._adapt_line() + self._robot_line()
        )
        rows = probabilities[-PLOT_SAMPLES:]
        columns = [np.full(PLOT_SAMPLES, np.nan) for _ in self.bars]
        for i, row in enumerate(rows):
            for c in range(len(columns)):
                columns[c][i] = row[c]
        self.plot.data = (np.arange(PLOT_SAMPLES, dtype=float), *columns)
        note = self._model_note()  # while that model is chosen
        unfit = self._unfit_line()
        self.message.content = "  \n".join(
            t for t in (message and f"**{message}**", unfit, note) if t
        )

    def _model_note(self) -> str:
        """The chosen model's notes, as the rules' p are now."""
        st = self.loop.state
        return self.model_notes[st.rule_probabilities].get(st.model, "")

    def _unfit_line(self) -> str:
        return unfit_line(self.loop.supervisor.intent)

    def _adapt_line(self) -> str:
        """How far the model has adapted to this worker (nothing while adaptation is off)."""
        if not self.loop.state.adapt:
            return ""
        return f"  \nadapted on {self.loop.adapted_reaches()} reaches of this worker"

    def _robot_line(self) -> str:
        """The Franka's connection, for the status (nothing for the simulated Panda)."""
        robot = self.loop.robot
        if robot is None:
            return ""
        if robot.fault is not None:
            return f"  \nrobot connection: {robot.label}: **stopped**: {robot.fault}"
        held = getattr(robot, "holds", 0)  # the watchdog's holds of a late loop's target
        late = f", {held} held at rest (the loop came late)" if held else ""
        waiting = self.loop.supervisor.waiting_after_hold
        if waiting is not None:
            late += f"; waiting {waiting:.1f} s for the arm to rest at its target"
        return f"  \nrobot connection: {robot.label}: connected, {robot.commands} commands{late}"

    def serve_forever(self) -> None:
        self.loop.start()
        try:
            threading.Event().wait()
        finally:
            self.loop.stop()
