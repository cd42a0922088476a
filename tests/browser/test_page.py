"""The web page in a real browser (Debian's chromium via playwright), checked by what the page itself shows.

Each test gets its own app, server and browser, so one failure leaves the
next with a fresh session.  Waits are on conditions the page shows (its
status text, what is drawn), never fixed sleeps.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from page_tools import (
    CHROMIUM,
    DEMO,
    ON_A_HANG,
    ROOT,
    VIEWPORT,
    client_camera,
    launch,
    make_app,
    occupancy_seen,
    open_page,
    project,
    screenshot,
    shown_time,
    status_text,
    wait_until,
)

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        not Path(CHROMIUM).exists(),
        reason="Debian's chromium is not installed (.ci/run installs it)",
    ),
    *ON_A_HANG,
]


@pytest.fixture
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = launch(p)
        yield b
        b.close()


@pytest.fixture
def web(request):
    """A fresh app whose loop the test starts, or ticks itself; lit plainly (page_tools.make_app)
    unless the test asks for another ``app.lighting`` (None: the shipped config's)."""
    app = make_app(lighting=getattr(request, "param", "plain"))
    yield app
    app.loop.stop()
    app.server.stop()


def test_page_loads_connects_and_shows_the_panels(browser, web):
    page = open_page(browser, web)
    for label in ("Status", "Hand", "Safety", "Robot DMPs", "Model", "d_u (m)", "alpha_x", "K_p",
                  "Adapt to this worker"):  # fmt: skip
        assert page.get_by_text(label, exact=True).count() >= 1, label
    assert page.get_by_text("Intention model", exact=True).count() == 1
    assert page.get_by_text("Rules' probabilities", exact=True).count() == 0  # no rule in the menu
    # replay time, speed, reach speed, d_s, d_u, speed-up time, alpha_x, K_p, prediction threshold
    assert page.get_by_role("slider").count() == 9


def test_the_safety_sliders_follow_the_keyboard_and_change_the_supervisor(browser, web):
    web.loop.start()
    page = open_page(browser, web)
    thumb = page.get_by_role("slider").nth(3)
    before = float(thumb.get_attribute("aria-valuenow"))
    assert before == pytest.approx(web.cfg.safety.d_s)
    thumb.focus()
    for _ in range(3):
        page.keyboard.press("ArrowRight")
    wait_until(
        lambda: float(thumb.get_attribute("aria-valuenow")) == pytest.approx(before + 0.03),
        15,
        "the slider to show d_s + 3 steps",
    )
    wait_until(
        lambda: web.loop.supervisor.safety.d_s == pytest.approx(before + 0.03),
        15,
        "the supervisor to take the new d_s",
    )
    # the speed-up time, two sliders on: four steps of 0.05 down to 0, back at once (the paper's)
    thumb = page.get_by_role("slider").nth(5)
    up = web.cfg.supervisor.speed_up_time
    assert float(thumb.get_attribute("aria-valuenow")) == pytest.approx(up)
    thumb.focus()
    for _ in range(round(up / 0.05)):
        page.keyboard.press("ArrowLeft")
    wait_until(
        lambda: web.loop.supervisor.cfg.supervisor.speed_up_time == 0.0,
        15,
        "the supervisor to take the speed-up time 0",
    )


def test_the_slot_policy_dropdown_picks_the_robots_policy(browser, web):
    # Paused: the loop thread applies the page's commands as it does between ticks, and a page
    # that is not redrawing the moving cell answers at once (with the cell moving, software
    # WebGL draws 2-3 frames/s here and each of the four clicks waited seconds for a frame).
    web.loop.send("play", False)
    web.loop.start()
    page = open_page(browser, web)
    box = page.get_by_label("Slot policy")
    assert box.input_value() == web.cfg.supervisor.policy
    box.click()  # as a person opens the list and clicks an entry
    page.get_by_role("option", name="confidence", exact=True).click()
    wait_until(lambda: box.input_value() == "confidence", 15, "the dropdown to show confidence")
    wait_until(
        lambda: web.loop.supervisor.policy.name == "confidence",
        15,
        "the supervisor to use the confidence policy",
    )
    box.click()  # and every entry is there: the newest one too
    page.get_by_role("option", name="anticipate", exact=True).click()
    wait_until(
        lambda: web.loop.supervisor.policy.name == "anticipate",
        15,
        "the supervisor to use the anticipate policy",
    )
    # In the same panel, the model for people unlike the demo's: the supervisor's model changes
    model = page.get_by_label("Intention model")
    assert model.input_value() == "lstm"
    model.click()
    page.get_by_role("option", name="lstm-people", exact=True).click()

    def uses_lstm_people() -> bool:  # lstm.pt reads world coordinates, lstm-people velocities
        models = web.loop.supervisor.intent.models()
        return any(
            getattr(m, "normalizer", None) and m.normalizer.mode == "velocity" for m in models
        )

    wait_until(uses_lstm_people, 15, "the supervisor to use lstm-people")
    assert web.loop.state.model == "lstm-people"
    # In the same panel, the prediction threshold: two key presses, two steps of 0.01
    thumb = page.get_by_role("slider").nth(8)
    assert float(thumb.get_attribute("aria-valuenow")) == pytest.approx(0.5)
    thumb.focus()
    for _ in range(2):
        page.keyboard.press("ArrowRight")
    wait_until(
        lambda: web.loop.supervisor.intent.confidence == pytest.approx(0.52),
        15,
        "the supervisor to take the threshold 0.52",
    )


def test_a_model_that_learnt_from_reaches_begun_mid_motion_says_so_while_it_is_chosen(
    browser, tmp_path
):
    """The Model panel's note for a model whose checkpoint says its training reaches began in
    mid-motion (models/lstm.pt marked so: its own checkpoint does not say), gone with another."""
    import torch

    from hrc_viz.intent.shipped import shipped_models

    ckpt = torch.load(ROOT / "models" / "lstm.pt", weights_only=False, map_location="cpu")
    ckpt["train"]["reach_start"] = {"median_share_of_peak_speed": 0.64}
    torch.save(ckpt, tmp_path / "onset_cut.pt")
    web = make_app(models={**shipped_models(), "onset_cut": tmp_path / "onset_cut.pt"})
    try:
        web.loop.send("play", False)
        web.loop.start()
        page = open_page(browser, web)
        said = "note: onset_cut learnt from reaches that begin with the hand already moving"
        box = page.get_by_label("Intention model")
        for name, noted in (("onset_cut", True), ("lstm", False), ("onset_cut", True)):
            box.click()  # as a person opens the list and clicks an entry
            page.get_by_role("option", name=name, exact=True).click()
            wait_until(
                lambda noted=noted: (page.get_by_text(said).count() == 1) == noted,
                30,
                f"the note to be {'shown' if noted else 'gone'} with {name}",
            )
        assert web.loop.state.model == "onset_cut"
        screenshot(page, tmp_path / "note.png")
    finally:
        web.loop.stop()
        web.server.stop()


@pytest.mark.parametrize("probabilities", [False, True], ids=["sure", "with-p"])
def test_a_fitted_baseline_picked_from_the_menu_says_it_is_a_rule_and_drives_the_cell(
    browser, tmp_path, probabilities
):
    """``python app.py --model runs/end-point.pt`` puts a rule in the Model menu: picked as a
    person picks it, the panel says that the threshold holds none of its slots back, and the
    replayed reach's prediction is a slot at p = 1.00 (a network's is seldom so sure).  With
    ``intent.rule_probabilities: true`` the panel says its p is a softmax, and the prediction
    shown is below 1."""
    import dataclasses
    import re

    from hrc_viz.config import load_config
    from hrc_viz.data import load
    from hrc_viz.intent import baselines
    from hrc_viz.intent.shipped import shipped_models

    cfg = load_config()
    cfg = dataclasses.replace(
        cfg, intent=dataclasses.replace(cfg.intent, rule_probabilities=probabilities)
    )
    baselines.save(tmp_path / "end-point.pt", baselines.fit("end-point", load(ROOT / DEMO)))
    web = make_app(models={"end-point": tmp_path / "end-point.pt", **shipped_models()}, cfg=cfg)
    try:
        web.loop.start()
        page = open_page(browser, web)
        page.get_by_label("Intention model").click()
        page.get_by_role("option", name="end-point", exact=True).click()
        said = "note: end-point is a rule, not a network" + (
            ": its p is the softmax" if probabilities else ""
        )
        wait_until(lambda: page.get_by_text(said, exact=False).count() == 1, 30, "the rule's note")
        if probabilities:  # the demo names its people: the scale was fit across them
            across = "people of its training file, each held out in turn"
            assert page.get_by_text(across, exact=False).count() == 1
        from hrc_viz.intent.streaming import BaselineStream

        def the_rules_prediction_shown() -> bool:  # the rule takes over at the next onset
            model = web.loop.supervisor.intent.model
            in_use = isinstance(model, BaselineStream) and model.probabilities == probabilities
            shown = [float(v) for v in re.findall(r"\(p = ([0-9.]+)\)", status_text(page))]
            return in_use and any((v < 1.0) == probabilities for v in shown)

        wait_until(the_rules_prediction_shown, 90, "the rule's prediction in the status")
        screenshot(page, tmp_path / "rule.png")
        # the Model panel's checkbox, clicked as a person clicks it, turns the rule's p the other
        # way: the note says so, and the rule in use from the next onset on
        page.get_by_text("Rules' probabilities", exact=True).click()
        other = ": its p is the softmax" if not probabilities else "with p = 1, so the prediction"
        wait_until(lambda: page.get_by_text(other, exact=False).count() == 1, 30, "the new note")

        def turned() -> bool:
            coming = web.loop.supervisor.intent.models()[-1]
            return isinstance(coming, BaselineStream) and coming.probabilities != probabilities

        wait_until(turned, 30, "the rule made again the other way")
        assert web.loop.state.rule_probabilities != probabilities
        screenshot(page, tmp_path / "rule_turned.png")
    finally:
        web.loop.stop()
        web.server.stop()


def test_a_model_of_another_rate_than_the_hand_says_it_is_not_used_while_chosen(browser, tmp_path):
    """The Model panel says so, with both rates, once the supervisor leaves a 60 Hz model unused
    on the 30 Hz replay (models/lstm.pt marked 60 Hz), and no more with a model of its rate; and
    for a model whose classes are not the slots' names, which slot each is taken as."""
    import torch

    from hrc_viz.intent.shipped import shipped_models

    ckpt = torch.load(ROOT / "models" / "lstm.pt", weights_only=False, map_location="cpu")
    ckpt["rate_hz"] = 60.0
    torch.save(ckpt, tmp_path / "lstm60.pt")
    ckpt["rate_hz"], ckpt["class_names"] = 30.0, ["1", "2", "3", "4"]
    torch.save(ckpt, tmp_path / "numbered.pt")
    models = {
        **shipped_models(),
        "lstm60": tmp_path / "lstm60.pt",
        "numbered": tmp_path / "numbered.pt",
    }
    web = make_app(models=models)
    try:
        web.loop.send("speed", 4.0)  # the replay's onsets come four times as often
        web.loop.start()
        page = open_page(browser, web)
        said = "the model learnt from samples at 60 Hz and the hand comes at 30 Hz"
        box = page.get_by_label("Intention model")
        box.click()  # and classes named otherwise than the slots: the panel pairs them
        page.get_by_role("option", name="numbered", exact=True).click()
        pairs = "1 -> slot_1, 2 -> slot_2, 3 -> slot_3, 4 -> slot_4"
        wait_until(lambda: page.get_by_text(pairs).count() == 1, 30, "the classes' slots to show")
        for name, noted in (("lstm60", True), ("lstm", False)):
            box.click()  # as a person opens the list and clicks an entry
            page.get_by_role("option", name=name, exact=True).click()
            wait_until(  # the supervisor takes a model at the next onset
                lambda noted=noted: (page.get_by_text(said).count() == 1) == noted,
                60,
                f"the note to be {'shown' if noted else 'gone'} with {name}",
            )
        assert web.loop.supervisor.intent.refused is None
    finally:
        web.loop.stop()
        web.server.stop()


def test_the_status_text_follows_the_replayed_robot_from_slot_to_slot(browser, web):
    # Real time: the robot heads for a slot for about 3 s each time (2.5 s taught motion and
    # placing), long enough for polls of a slow page on a loaded machine to catch it; at 4x
    # speed each window was under a second of wall time, and a fresh-clone run of .ci/run
    # timed out here after 120 s.
    web.loop.send("speed", 1.0)
    web.loop.start()
    page = open_page(browser, web)
    goals: set[str] = set()

    def two_goals_shown() -> bool:
        text = status_text(page)
        if "goal slot" in text:
            goals.add(text.split("goal slot")[1].split()[0])
        return len(goals) >= 2

    def seen() -> str:  # a failure says whether the page or the loop stood still
        view = web.loop.supervisor.view()
        return (
            f"the page's status to show the robot heading for two slots (goals seen: "
            f"{sorted(goals)}; the page last showed {status_text(page)!r}; the loop is at "
            f"t = {view.t:.1f} s, goal {view.goal})"
        )

    wait_until(two_goals_shown, 120, seen)
    # The page keeps updating: its time changes.  Not "grows": the 46 s demo
    # replay starts again from t = 0 when it ends, and under load the wait for
    # the new cycle to pass the old time can outlast any timeout (CI, stop 24).
    t_before = shown_time(page)
    wait_until(lambda: shown_time(page) not in (None, t_before), 20, "the page's time to change")


# what the page draws, under the shipped config's light and under the plain one
@pytest.mark.parametrize(
    "web", [None, "plain"], ids=["shipped-light", "plain-light"], indirect=True
)
def test_slots_show_their_occupancy_colours(browser, web, tmp_path):
    from hrc_viz.policy import Occupant
    from hrc_viz.supervisor import RobotPhase

    page = open_page(browser, web)
    camera = client_camera(web)
    loop = web.loop
    sup = lambda: loop.supervisor  # noqa: E731 (the loop may start a fresh supervisor on reset)

    def both_agents_placed_and_away() -> bool:
        # the robot back at its loading area and the worker's hand out of the casting model,
        # so that neither hides a slot from the worker's side
        s = sup()
        hand = s.view().hand
        return (
            s.phase is RobotPhase.PICKING
            and not s.detector.active
            and {Occupant.ROBOT, Occupant.HUMAN} <= set(s.occupancy.slots)
            and (hand is None or np.linalg.norm(s.cell.slot_positions - hand, axis=1).min() > 0.15)
        )

    for _ in range(3000):  # the loop thread is not started: the test ticks it, like step presses
        loop.tick()
        if both_agents_placed_and_away():
            break
    assert both_agents_placed_and_away(), "the demo never had both agents' parts in the model"
    loop.send("play", False)  # paused, as a person would to look: the page redraws at once
    loop.apply_commands()
    t = sup().t
    wait_until(
        lambda: (shown := shown_time(page)) is not None and abs(shown - t) < 0.051,
        30,
        f"the page's status to show t = {t:.1f} s",
    )
    expected = [o.name.lower() if o is not Occupant.FREE else "free" for o in sup().occupancy.slots]
    pixels = project(camera, page, sup().cell.slot_positions)
    seen: list[str] = []

    def drawn_as_expected() -> bool:
        image = screenshot(page, tmp_path / "slots.png")
        seen[:] = [occupancy_seen(image, uv) for uv in pixels]
        return seen == expected

    wait_until(drawn_as_expected, 30, lambda: f"slots drawn as {expected} (seen: {seen})", poll=0.5)


def test_dragging_the_hand_with_the_mouse_gives_onset_a_prediction_and_a_switch(
    browser, web, tmp_path
):
    """A person presses on the magenta hand, drags it towards slot 2 over the table, and lets go."""
    loop = web.loop
    page = open_page(browser, web)
    camera = client_camera(web)
    start = np.array(web.cfg.workcell.start_area.center, float)
    loop.send("mode", "virtual hand")
    # a twentieth of real time: the robot's 2.4 s reach takes 48 s, longer than a drag takes to
    # render in software WebGL, so the hand is predicted while the robot is still on its way
    # (at a tenth, a slow CI run once took 23 s from the robot setting off to the drag's onset)
    loop.send("speed", 0.05)
    loop.start()
    # the robot has picked and is on its way to slot 1 (index 0), which neighbours slot 2
    wait_until(lambda: loop.supervisor.goal == 0, 30, "the robot to head for slot 1")
    wait_until(
        lambda: "robot: to_slot" in status_text(page), 30, "the page to show the robot moving"
    )
    goal = web.scene.cell.slot_positions[1] + np.array([0.0, 0.0, start[2]])
    goal[2] = start[2]  # the drag keeps the hand at its height
    path = start + np.linspace(0.0, 1.0, 8)[:, None] * (goal - start)
    pixels = project(camera, page, path)
    page.mouse.move(*pixels[0])
    page.mouse.down()
    for uv in pixels[1:]:
        page.mouse.move(*uv)
    wait_until(
        lambda: np.linalg.norm(loop.virtual_hand.read(0.0)[:2] - goal[:2]) < 0.05,
        60,
        lambda: f"the hand to follow the mouse to slot 2 (at {loop.virtual_hand.read(0.0)})",
    )
    page.mouse.up()
    kinds = lambda: {e.kind.value for e in loop.supervisor.events}  # noqa: E731
    wait_until(
        lambda: {"onset", "prediction"} <= kinds(),
        30,
        lambda: f"onset and a prediction ({kinds()})",
    )
    wait_until(
        lambda: "prediction: slot" in status_text(page),
        30,
        lambda: f"the page to show a prediction (it shows: {status_text(page)!r})",
    )
    wait_until(
        lambda: "switch" in kinds(),
        30,
        lambda: (
            "the robot to switch away (events: "
            + ", ".join(f"{e.t:.1f} {e.kind.value} {e.slot}" for e in loop.supervisor.events)
            + ")"
        ),
    )
    switch = next(e for e in loop.supervisor.events if e.kind.value == "switch")
    assert switch.from_slot == 0 and switch.to_slot != 1


def test_clicking_reach_slot_sends_the_hand_there_and_the_page_shows_the_prediction(browser, web):
    loop = web.loop
    loop.send("model", "oracle")
    loop.send("play", False)  # paused while the person sets the page up: see the slot policy test
    loop.start()
    page = open_page(browser, web)
    reach_speed = page.get_by_role("slider").nth(2)
    reach_speed.focus()
    for _ in range(5):
        page.keyboard.press("ArrowLeft")  # half the subject's pace: a reach of 2-4 s, easy to watch
    wait_until(lambda: reach_speed.get_attribute("aria-valuenow") == "0.5", 15, "reach speed 0.5")
    page.get_by_role("button", name="3", exact=True).click()
    wait_until(lambda: loop.state.mode == "virtual hand", 15, "the mode to become virtual hand")
    loop.send("play", True)
    wait_until(
        lambda: "prediction: slot 3" in status_text(page),
        60,
        lambda: f"the page to show the reach to slot 3 predicted (it shows {status_text(page)!r})",
    )
    wait_until(
        lambda: any(e.kind.value == "human_place" and e.slot == 2 for e in loop.supervisor.events),
        60,
        "the hand to place in slot 3",
    )


def test_the_replay_slider_jumps_to_a_moment_and_the_page_shows_it(browser, web):
    web.loop.send("play", False)
    web.loop.start()
    page = open_page(browser, web)
    slider = page.get_by_role("slider").nth(0)  # Replay time (s), the first slider of the panel
    assert float(slider.get_attribute("aria-valuemax")) == pytest.approx(
        round(web.loop.replay_duration, 1)
    )
    slider.focus()
    for _ in range(5):
        page.keyboard.press("ArrowRight")  # five steps of 0.1 s along the slider
    wait_until(
        lambda: web.loop.supervisor.t == pytest.approx(0.5, abs=0.02),
        30,
        lambda: f"the supervisor to be re-run to 0.5 s (it is at {web.loop.supervisor.t:.2f} s)",
    )
    target = web.loop.supervisor.t
    wait_until(
        lambda: "replay: " in status_text(page) and f"replay: {target:.1f} of" in status_text(page),
        30,
        lambda: f"the page to show replay time {target:.1f} s (it shows {status_text(page)!r})",
    )


def test_two_tabs_share_the_session_and_closing_one_leaves_the_other(browser, web):
    web.loop.send("play", False)  # the tabs open on a paused cell (see the slot policy test) ...
    web.loop.start()
    first, second = open_page(browser, web), open_page(browser, web)
    first.close()
    (before,) = wait_until(  # (t,): a time of 0.0 s is shown too
        lambda: (t := shown_time(second)) is not None and (t,), 20, "the tab to show the time"
    )
    web.loop.send("play", True)  # ... that then runs
    wait_until(lambda: shown_time(second) > before + 0.5, 20, "the remaining tab's time to move on")
    assert web.loop.running


def test_exported_page_plays_offline(browser, tmp_path):
    import subprocess
    import sys

    out = tmp_path / "demo.viser"
    proc = subprocess.run(
        [sys.executable, "app.py", "--export-viser", str(out), "--trajectory", "0"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    page = browser.new_page(viewport=VIEWPORT)
    page.goto(out.with_suffix(".html").as_uri())  # a file: no server, no network

    def playback_time() -> float | None:
        values = page.eval_on_selector_all("input", "els => els.map(e => e.value)")
        numbers = [float(v) for v in values if v.replace(".", "", 1).isdigit()]
        return numbers[0] if numbers else None

    first = wait_until(lambda: (t := playback_time()) is not None and t > 0 and t, 60, "playback")
    before = screenshot(page, tmp_path / "before.png")
    wait_until(lambda: playback_time() > first + 0.5, 60, "the playback time to advance")
    canvas = page.locator("canvas").first.bounding_box()
    rows = slice(int(canvas["y"]), int(canvas["y"] + canvas["height"] * 0.9))  # above the play bar

    def frames_differ() -> bool:
        after = screenshot(page, tmp_path / "after.png")
        return float(np.abs(after[rows].astype(int) - before[rows].astype(int)).mean()) > 0.5

    wait_until(frames_differ, 60, "the drawn frame to change as the recording plays", poll=0.5)


@pytest.fixture
def camera_web(tmp_path):
    """The app with a camera: a recorded session, its frames read by a table for MediaPipe."""
    from camera_session import TableTracker, session, table_recording

    from hrc_viz.config import load_config
    from hrc_viz.perception.recording import RecordingSource, load_recording

    positions = session(load_config())
    recording = load_recording(table_recording(positions, tmp_path / "session.npz"))
    camera = RecordingSource(recording, TableTracker(positions), rate_hz=30.0)
    app = make_app(camera=camera, camera_label="session.npz")
    yield app
    app.loop.stop()
    app.server.stop()


def test_with_a_camera_the_page_starts_in_camera_mode_and_shows_the_worker_it_sees(
    browser, camera_web
):
    web = camera_web
    web.loop.send("speed", 0.5)  # the 3 s session at half speed: each reach shows for about 2 s
    web.loop.start()
    page = open_page(browser, web)
    mode = page.get_by_role("combobox", name="Mode", exact=True)
    assert mode.input_value() == "camera"
    wait_until(
        lambda: (
            "camera: session.npz," in status_text(page)
            and "prediction: slot 4" in status_text(page)
        ),
        90,
        lambda: f"the page to show the camera's reach to slot 4 (it showed {status_text(page)!r})",
    )
    # Paused, the page answers the clicks at once (a moving cell takes seconds per frame here);
    # the loop applies the commands, and redraws, while paused
    web.loop.send("play", False)
    mode.click()  # as a person switches to the replay and back
    page.get_by_role("option", name="replay", exact=True).click()
    wait_until(lambda: "replay: " in status_text(page), 30, "the status to show the replay")
    assert web.loop.source is not web.loop.camera
    mode.click()
    page.get_by_role("option", name="camera", exact=True).click()
    wait_until(lambda: "camera: session.npz" in status_text(page), 30, "the camera back")
    assert web.loop.source is web.loop.camera
