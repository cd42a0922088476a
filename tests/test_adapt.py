"""Online adaptation of the streaming LSTM's output layer and of a fitted rule's end points, and
early stopping on held-out people."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from hrc_viz.config import default_config
from hrc_viz.data.format import from_trajectories
from hrc_viz.intent.inputs import Normalizer
from hrc_viz.intent.models import ModelConfig, build_model
from hrc_viz.intent.streaming import StreamingPredictor
from hrc_viz.intent.training import held_out_what, hold_out

ACFG = default_config().intent.adapt


def predictor(arch: str = "lstm-noprep", **extra) -> StreamingPredictor:
    torch.manual_seed(0)
    cfg = ModelConfig(arch=arch, n_classes=4, d_model=32, **extra)
    rng = np.random.default_rng(0)
    norm = Normalizer.fit([rng.normal(0, 0.1, (20, 3)) for _ in range(4)], "world")
    return StreamingPredictor(build_model(cfg).eval(), cfg, norm)


def reach(k: int, rng, n: int = 25) -> np.ndarray:
    goal = np.array([0.4, 0.1 * (k - 1.5), 0.0])
    s = np.linspace(0, 1, n)[:, None]
    return s * goal + rng.normal(0, 0.005, (n, 3))


def stream(p: StreamingPredictor, traj) -> np.ndarray:
    p.reset()
    return np.array([p.update(c) for c in traj])


@pytest.mark.parametrize("extra", [{}, {"prep_mode": "causal"}])
def test_adapting_without_a_reach_changes_nothing_and_disabling_restores(extra):
    arch = "lstm" if extra else "lstm-noprep"
    rng = np.random.default_rng(1)
    traj = reach(2, rng)
    p = predictor(arch, **extra)
    plain = stream(p, traj)
    assert p.enable_adaptation(ACFG)
    assert np.allclose(stream(p, traj), plain, atol=1e-6)  # the adapter starts as the trained layer
    assert p.learn(3)
    assert not np.allclose(stream(p, traj), plain, atol=1e-4)
    p.disable_adaptation()
    assert np.allclose(stream(p, traj), plain, atol=1e-6)


def test_learning_a_workers_reaches_moves_p_towards_their_slots_and_wrong_labels_do_not():
    rng = np.random.default_rng(2)
    train = [(k, reach(k, rng)) for k in (0, 1, 2, 3) * 5]
    test = [(k, reach(k, rng)) for k in (0, 1, 2, 3) * 3]

    def accuracy(p) -> float:
        return float(np.mean([np.argmax(stream(p, t)[-1]) == k for k, t in test]))

    p = predictor()
    before = accuracy(p)  # an untrained network: about chance
    p.enable_adaptation(ACFG)
    for k, t in train:
        stream(p, t)
        p.learn(k)
    adapted = accuracy(p)
    wrong = predictor()
    wrong.enable_adaptation(ACFG)
    for k, t in train:  # a deliberately wrong teacher: every reach labelled as the next slot
        stream(wrong, t)
        wrong.learn((k + 1) % 4)
    assert adapted >= 0.9 and adapted > before + 0.3, (before, adapted)
    assert accuracy(wrong) <= 0.25


def test_a_transformer_says_it_cannot_adapt():
    assert not predictor("transformer").enable_adaptation(ACFG)


@pytest.mark.parametrize("kind", ["lstm", "end-point"])
def test_the_supervisor_teaches_the_model_each_placed_reach_when_switched_on(kind):
    from pathlib import Path

    from hrc_viz.data import load
    from hrc_viz.intent import baselines
    from hrc_viz.intent.streaming import BaselineStream
    from hrc_viz.supervisor import run
    from hrc_viz.supervisor.events import EventKind
    from hrc_viz.supervisor.replay import replay_session

    root = Path(__file__).resolve().parent.parent
    demo = load(root / "assets" / "demo_recordings.npz")
    cfg = default_config()
    on = dataclasses.replace(
        cfg, intent=dataclasses.replace(cfg.intent, adapt=dataclasses.replace(ACFG, enabled=True))
    )
    rule = baselines.fit("end-point", demo) if kind == "end-point" else None
    for config, expect in ((cfg, False), (on, True)):
        if rule is None:
            model = StreamingPredictor.from_checkpoint(root / "models" / "lstm.pt", 4)
        else:
            model = BaselineStream(rule, probabilities=True)
        sup, source = replay_session(config, demo, range(6), model)
        run(sup, source, duration=1e9)
        placed = [
            e
            for e in sup.events
            if e.kind is EventKind.HUMAN_PLACE or (e.kind is EventKind.CONFLICT and e.by == "human")
        ]
        reaches = 0 if model.adapter is None else model.adapter.reaches
        assert sup.adapting is expect
        assert reaches == (len(placed) if expect else 0)
        assert (reaches > 0) is expect
        if rule is not None and expect:  # it learnt the reaches the worker made, their slots
            assert not np.allclose(model.baseline.end_points, rule.end_points)


def five_people(n: int = 50):
    """``n`` random trajectories of four classes, 10 by each person in turn."""
    rng = np.random.default_rng(3)
    trajs = [rng.normal(0, 1, (10, 3)) for _ in range(50)][:n]
    subject = np.repeat(np.arange(5), 10)[:n]
    return from_trajectories(trajs, np.arange(n) % 4, list("abcd"), 30.0, subject=subject)


def test_early_stopping_holds_out_whole_people():
    ds = five_people()
    train, val = hold_out(ds, 0.2, seed=0, by="subject")
    assert set(train.subject) & set(val.subject) == set()  # no person on both sides
    assert len(val) >= 10 and len(set(train.subject)) >= 2
    train, val = hold_out(ds, 0.2, seed=0, by="random")
    assert set(train.subject) & set(val.subject)  # a random share mixes people: what subject avoids
    two = five_people(20)
    train, val = hold_out(two, 0.2, seed=0, by="subject")  # 2 people: random share instead
    assert set(train.subject) & set(val.subject)


def test_a_share_too_small_to_hold_out_says_what_would_do():
    """8 reaches, 2 per class, by 2 people: 20 % of each class rounds to none; the message names
    --val and the share that would hold one out (which then does), and one reach per class
    names what is missing."""
    small = five_people(8)
    with pytest.raises(ValueError, match=r"20% of each class's 2-2 rounds to none\. Give a "
                       r"validation file \(--val VAL\.npz.*val_fraction of at least 0\.26"):  # fmt: skip
        hold_out(small, 0.2, seed=0, by="subject")
    train, val = hold_out(small, 0.26, seed=0, by="subject")  # (0.25 * 2 = 0.5 rounds to 0)
    assert len(val) == 4 and len(train) == 4  # one of each class on each side
    one = five_people(4)
    with pytest.raises(ValueError, match=r"each class needs 2 trajectories or more"):
        hold_out(one, 0.2, seed=0, by="random")


def test_train_says_what_early_stopping_holds_out():
    """People held out by name; a random share with the reason (a user's CSV without subjects)."""
    ds = five_people()
    _, val = hold_out(ds, 0.2, seed=0, by="subject")
    people = ", ".join(str(s) for s in sorted(set(val.subject.tolist())))
    said = held_out_what(val, "subject", 5)
    assert said == f"{len(val)} trajectories of held-out people (subject {people})"
    nobody = dataclasses.replace(ds, subject=None)
    _, val = hold_out(nobody, 0.2, seed=0, by="subject")
    said = held_out_what(val, "subject", 0)
    assert said.startswith(f"a random {len(val)} trajectories") and "subject column" in said
    assert "from 3 on" in held_out_what(val, "subject", 2)
    assert "val_by: random" in held_out_what(val, "random", 5)


# A fitted rule adapts too: its end points move to where this worker's reaches end.


def worker(shift: float, rng, per_class: int = 4, n: int = 25):
    """Minimum-jerk reaches of a worker whose slot k ends ``shift`` m beside the trained
    person's, in y (the slots 10 cm apart; 2 mm noise: the end-point rules' look-ahead reads
    the velocity of the last 0.1 s)."""
    from hrc_viz.safety import minimum_jerk

    s = minimum_jerk(np.linspace(0, 1, n))[:, None]
    trajs, labels = [], []
    for j in range(per_class * 4):
        k = j % 4
        goal = np.array([0.4, 0.1 * (k - 1.5) + shift, 0.0])
        trajs.append(s * goal + rng.normal(0, 0.002, (n, 3)))
        labels.append(k)
    return trajs, labels


def trained_rule(kind: str):
    from hrc_viz.intent import baselines

    rng = np.random.default_rng(1)
    trajs, labels = worker(0.0, rng)
    return baselines.fit(kind, from_trajectories(trajs, labels, list("abcd"), 30.0))


def end_accuracy(rule, trajs, labels) -> float:
    """Share of reaches the rule names right after their last sample."""
    return float(np.mean([rule.predict_sequence(t)[-1] == y for t, y in zip(trajs, labels)]))


@pytest.mark.parametrize("kind", ["end-point", "end-point-start", "heading", "minimum-jerk",
                                  "nearest-neighbour", "class-mean"])  # fmt: skip
def test_a_rule_learns_where_a_new_workers_reaches_end_and_wrong_labels_do_not(kind):
    """A new worker's slots end 6 cm beside the trained person's, more than half their spacing:
    the trained rule names the next slot.  Two of their reaches per slot move it onto theirs;
    the same reaches with wrong slots do not."""
    from hrc_viz.intent import baselines
    from hrc_viz.intent.streaming import BaselineStream

    rule = trained_rule(kind)
    rng = np.random.default_rng(2)
    seen, seen_labels = worker(0.06, rng, per_class=2)
    later, later_labels = worker(0.06, rng, per_class=4)
    before = end_accuracy(rule, later, later_labels)
    assert before <= 0.5, before  # the shift is one the trained rule gets wrong
    right = baselines.adapted(rule, seen, seen_labels, ACFG.rule_prior)
    wrong = baselines.adapted(rule, seen, [(y + 1) % 4 for y in seen_labels], ACFG.rule_prior)
    assert end_accuracy(right, later, later_labels) >= 0.9, end_accuracy(right, later, later_labels)
    assert end_accuracy(wrong, later, later_labels) <= before
    # Streamed, as the supervisor teaches it: reach by reach, the same rule (p and class)
    stream_ = BaselineStream(rule, probabilities=True)
    assert stream_.enable_adaptation(ACFG)
    for t, y in zip(seen, seen_labels):
        stream(stream_, t)
        assert stream_.learn(y)
    assert stream_.adapter.reaches == len(seen)
    for t in later[:4]:
        assert np.allclose(stream(stream_, t), right.probabilities(t), atol=1e-9)
    # ... and switched off, the trained rule again
    stream_.disable_adaptation()
    assert stream_.adapter is None
    for t in later[:4]:
        assert np.allclose(stream(stream_, t), rule.probabilities(t), atol=1e-12)


def test_a_rules_adaptation_weighs_the_trained_end_point_as_rule_prior_reaches():
    from hrc_viz.intent import baselines

    rule = trained_rule("end-point")
    rng = np.random.default_rng(4)
    seen, labels = worker(0.06, rng, per_class=1)
    for prior in (0.0, 1.0, 3.0):
        ends = baselines.adapted(rule, seen, labels, prior).end_points
        for t, y in zip(seen, labels):
            assert np.allclose(ends[y], (prior * rule.end_points[y] + t[-1]) / (prior + 1))
    # a slot not yet reached keeps its trained end point
    ends = baselines.adapted(rule, seen[:1], labels[:1], 2.0).end_points
    assert np.allclose(ends[1:], rule.end_points[1:]) and not np.allclose(
        ends[0], rule.end_points[0]
    )
    with pytest.raises(ValueError, match="label 4 is not one of the rule's 4 classes"):
        baselines.adapted(rule, seen[:1], [4], 2.0)
    with pytest.raises(ValueError, match="reach 0 has no valid sample"):
        baselines.adapted(rule, [np.full((5, 3), np.nan)], [0], 2.0)


def switched_on_mid_reach(model, traj, at: int = 10) -> None:
    """``traj`` streamed from a reset, adaptation switched on after its first ``at`` samples."""
    model.reset()
    for c in traj[:at]:
        model.update(c)
    assert model.enable_adaptation(ACFG)
    for c in traj[at:]:
        model.update(c)


def test_a_rule_switched_to_adapt_mid_reach_learns_the_whole_reach():
    """As in the web app, where *Adapt to this worker* is ticked while the hand moves."""
    from hrc_viz.intent import baselines
    from hrc_viz.intent.streaming import BaselineStream

    rule = trained_rule("nearest-neighbour")  # its curve is the whole reach from its start
    (traj, *_), (label, *_) = worker(0.06, np.random.default_rng(5), per_class=1)
    s = BaselineStream(rule, probabilities=True)
    switched_on_mid_reach(s, traj)
    assert s.learn(label)
    whole = baselines.adapted(rule, [traj], [label], ACFG.rule_prior)
    assert np.array_equal(s.baseline.curves, whole.curves)


def test_a_rule_given_a_reach_it_never_saw_a_sample_of_learns_nothing():
    from hrc_viz.intent.streaming import BaselineStream

    s = BaselineStream(trained_rule("end-point"))
    assert s.enable_adaptation(ACFG)
    stream(s, np.full((5, 3), np.nan))
    assert not s.learn(0) and s.adapter.reaches == 0


def test_one_adaptation_step_is_the_preconditioned_gradient_step_by_hand():
    """theta - lr A^-1 grad of the reach's gamma-weighted cross-entropy, A = l2 I + sum w z z^T."""
    from hrc_viz.intent.adapt import HeadAdapter
    from hrc_viz.intent.inputs import gamma

    rng = np.random.default_rng(6)
    w, b, z = rng.normal(0, 0.3, (5, 4)), rng.normal(0, 0.1, 4), rng.normal(0, 1, (8, 5))
    one = dataclasses.replace(ACFG, steps=1)
    adapter = HeadAdapter(w, b, one)
    adapter.learn(z, 2)
    weights = gamma(8, 5.0)
    weights = weights / weights.sum()
    z1 = np.c_[z, np.ones(len(z))]
    logits = z @ w + b
    p = np.exp(logits - logits.max(axis=1, keepdims=True))
    p /= p.sum(axis=1, keepdims=True)
    grad = z1.T @ ((p - np.eye(4)[2]) * weights[:, None])
    a = one.l2 * np.eye(6) + (z1 * weights[:, None]).T @ z1
    theta = np.r_[w, b[None]] - one.lr * np.linalg.solve(a, grad)
    assert np.allclose(np.r_[adapter.w, adapter.b[None]], theta, atol=1e-12)
    # the step can fail: uniform weights instead of gamma's give another layer
    flat = np.full(8, 1 / 8)
    grad_flat = z1.T @ ((p - np.eye(4)[2]) * flat[:, None])
    a_flat = one.l2 * np.eye(6) + (z1 * flat[:, None]).T @ z1
    theta_flat = np.r_[w, b[None]] - one.lr * np.linalg.solve(a_flat, grad_flat)
    assert not np.allclose(theta_flat, theta, atol=1e-6)


@pytest.mark.parametrize(
    "arch, extra", [("lstm", {}), ("lstm-noprep", {}), ("lstm-noprep", {"end_point_prior": True})]
)
def test_an_lstm_switched_to_adapt_mid_reach_learns_the_whole_reach(arch, extra):
    """As in the web app, where *Adapt to this worker* is ticked while the hand moves (the
    samples before handed over in one pass, as at onset): the prefixes before the switch are
    replayed, so the layer (and the prior's end points) after the reach are those of a model
    adapting from its start, and the predictor streams on as it did."""
    if extra:
        model = with_prior()
        traj = worker(0.06, np.random.default_rng(7), per_class=1)[0][0]
        fresh = with_prior
    else:
        traj = reach(1, np.random.default_rng(7))

        def fresh():
            return predictor(arch)

        model = fresh()
    model.reset()
    model.catch_up(traj[:10])  # one pass, no head inputs kept
    assert model.enable_adaptation(ACFG)
    late = [model.update(c) for c in traj[10:]]
    whole = fresh()
    assert whole.enable_adaptation(ACFG)
    early = stream(whole, traj)
    assert np.allclose(late, early[10:], atol=1e-6)  # the same p either way
    assert model.learn(1) and whole.learn(1)
    # (to float32 rounding: the one pass over the first samples rounds as 10 updates do not)
    assert np.allclose(model.adapter.w, whole.adapter.w, atol=1e-6)
    assert np.allclose(model.adapter.b, whole.adapter.b, atol=1e-6)
    assert np.allclose(model.adapter.a, whole.adapter.a, atol=1e-6)
    if extra:
        assert np.allclose(model.prior.end_points, whole.prior.end_points, atol=1e-6)
    assert np.allclose(stream(model, traj), stream(whole, traj), atol=1e-6)


# An LSTM with the end-point prior adapts the prior's end points too (prior_end_points).


def with_prior(kind_of_inputs: str = "velocity") -> StreamingPredictor:
    """An untrained LSTM with the end-point prior on the trained worker's reaches: its head is
    zero, so the prior alone decides (the end-point rule's class, tests/test_prior.py)."""
    from hrc_viz.intent.training import class_end_points

    trajs, labels = worker(0.0, np.random.default_rng(1))
    ds = from_trajectories(trajs, labels, list("abcd"), 30.0)
    norm = Normalizer.fit(ds.trajectories(), kind_of_inputs)
    torch.manual_seed(0)
    cfg = ModelConfig(arch="lstm-noprep", n_classes=4, d_model=16, input_dim=6,
                      end_point_prior=True)  # fmt: skip
    model = build_model(cfg).eval()
    model.prior.set_geometry(class_end_points(ds, relative=norm.relative), norm.mean, norm.std, 3.0)
    return StreamingPredictor(model, cfg, norm)


def streamed_end_accuracy(p: StreamingPredictor, trajs, labels) -> float:
    return float(np.mean([np.argmax(stream(p, t)[-1]) == y for t, y in zip(trajs, labels)]))


@pytest.mark.parametrize("inputs", ["velocity", "start-velocity"])
def test_the_lstms_end_point_prior_moves_to_where_a_new_workers_reaches_end(inputs):
    """The new worker's slots end 6 cm beside the trained person's: the prior names the next
    slot.  With a step size too small for the output layer to move, two reaches per slot set
    each slot's end point at the posterior mean of where they ended, and the prior names their
    slots; wrong slots do not; without ``prior_end_points`` nothing moves."""
    from hrc_viz.intent import baselines

    rng = np.random.default_rng(2)
    seen, seen_labels = worker(0.06, rng, per_class=2)
    later, later_labels = worker(0.06, rng, per_class=2)
    still = dataclasses.replace(ACFG, lr=1e-9, prior_end_points=True)

    def adapted(acfg, labels):
        p = with_prior(inputs)
        assert p.enable_adaptation(acfg)
        for t, y in zip(seen, labels):
            stream(p, t)
            assert p.learn(y)
        return p

    trained = with_prior(inputs).prior.trained_end_points
    before = streamed_end_accuracy(with_prior(inputs), later, later_labels)
    assert before <= 0.5, before
    right = adapted(still, seen_labels)
    assert streamed_end_accuracy(right, later, later_labels) >= 0.9
    # each slot's end point: (rule_prior e0 + the sum of its reaches' ends) / (rule_prior + 2)
    ends = np.array([t[-1] - (t[0] if inputs.startswith("start") else 0) for t in seen])
    for c in range(4):
        mine = ends[np.array(seen_labels) == c]
        want = (ACFG.rule_prior * trained[c] + mine.sum(axis=0)) / (ACFG.rule_prior + len(mine))
        assert np.allclose(right.prior.end_points[c], want, atol=1e-5)
    assert np.allclose(
        right.prior.end_points,
        baselines.shrunk_ends(trained, ends, seen_labels, ACFG.rule_prior),
    )
    wrong = adapted(still, [(y + 1) % 4 for y in seen_labels])
    assert streamed_end_accuracy(wrong, later, later_labels) <= before
    off = adapted(dataclasses.replace(still, prior_end_points=False), seen_labels)
    assert np.array_equal(off.prior.end_points, trained)
    assert streamed_end_accuracy(off, later, later_labels) == before
    right.disable_adaptation()  # switched off: the trained end points again
    assert np.array_equal(right.prior.end_points, trained)
    assert streamed_end_accuracy(right, later, later_labels) == before


def test_the_output_layer_learns_on_the_prior_that_will_predict_next():
    """The layer's fixed offsets are the adapted prior's logits of the reach's prefixes, not the
    ones it was streamed with (those of the end points before the reach)."""
    (traj, *_), (label, *_) = worker(0.06, np.random.default_rng(3), per_class=1)
    p = with_prior()
    assert p.enable_adaptation(ACFG)
    streamed = stream(p, traj)
    before = np.array(p._offset)
    seen = {}
    learn = p.adapter.learn
    p.adapter.learn = lambda z, y, offset=None: seen.update(offset=offset) or learn(z, y, offset)
    assert p.learn(label)
    x = p.inputs
    want = np.array([p.prior(x[i], x[0], i) for i in range(len(x))])
    assert np.allclose(seen["offset"], want) and not np.allclose(seen["offset"], before)
    assert len(streamed) == len(traj)
    with pytest.raises(ValueError, match="label 4 is not one of the model's 4 classes"):
        p.learn(4)


def test_the_adapted_prior_is_the_trained_one_with_those_end_points_heading_term_too():
    """Streaming with adapted end points gives the logits the network's own prior gives with
    them set as its geometry (its heading term's class ways included)."""
    from hrc_viz.intent.streaming import NumpyPrior

    trajs, labels = worker(0.0, np.random.default_rng(1))
    ds = from_trajectories(trajs, labels, list("abcd"), 30.0)
    norm = Normalizer.fit(ds.trajectories(), "start-velocity")
    cfg = ModelConfig(arch="lstm-noprep", n_classes=4, d_model=16, input_dim=6,
                      end_point_prior=True, heading_prior=True)  # fmt: skip
    model = build_model(cfg).eval()
    rng = np.random.default_rng(8)
    trained, moved = rng.normal(0, 0.2, (4, 3)), rng.normal(0, 0.2, (4, 3))
    model.prior.set_geometry(trained, norm.mean, norm.std, 3.0)
    with torch.no_grad():  # gains and radii of their own, so that both terms weigh
        model.prior.log_heading_gain.fill_(0.7)
        model.prior.log_radius.fill_(-2.0)
    streamed = NumpyPrior(model.prior)
    streamed.set_end_points(moved)
    model.prior.set_geometry(moved, norm.mean, norm.std, 3.0)
    x = norm.apply(trajs[5])
    with torch.no_grad():
        want = model.prior(torch.as_tensor(x, dtype=torch.float32)).double().numpy()
    got = np.array([streamed(row, x[0], i) for i, row in enumerate(x)])
    assert np.allclose(got, want, atol=1e-4)
    streamed.set_end_points(streamed.trained_end_points)  # and back: no longer the moved prior's
    back = np.array([streamed(row, x[0], i) for i, row in enumerate(x)])
    assert not np.allclose(back, want, atol=1e-2)


@pytest.mark.parametrize("kind", ["lstm", "end-point"])
def test_the_adaptation_curve_goes_on_from_each_k_as_if_adapted_afresh(kind):
    """``adaptation`` adapts on the first 2, then 2 more, then 4 more reaches, scoring the same
    later reaches after each: the figures of each k equal those of a model adapted on its first
    k reaches alone (scoring learns nothing)."""
    from hrc_viz.config import default_config
    from hrc_viz.intent.adapt_eval import subject_curve
    from hrc_viz.intent.streaming import BaselineStream

    trajs, labels = worker(0.06, np.random.default_rng(9), per_class=3)
    reaches = from_trajectories(trajs, labels, list("abcd"), 30.0)
    tell = default_config().supervisor

    def model():
        return with_prior() if kind == "lstm" else BaselineStream(trained_rule(kind), True)

    together = subject_curve(model(), reaches, [0, 2, 4, 8], ACFG, tell)
    for k in (0, 2, 4, 8):
        alone = subject_curve(model(), reaches, [k, 8], ACFG, tell)  # 8: the same later reaches
        assert together[0][k] == alone[0][k] and together[1][k] == alone[1][k], k
    assert together[0][0] != together[0][8]  # and the curve moves: the test can tell
