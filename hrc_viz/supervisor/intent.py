"""The worker's intention as the robot sees it: one protocol for every model, and a hysteresis filter over p(slot).

Every predictor (the streaming networks of ``hrc_viz.intent``, the oracle,
a test's scripted rows) is an :class:`IntentModel`: ``reset()`` at motion
onset, then ``update(c) -> p`` per hand sample; a model may also have
``catch_up(samples) -> p``, the same as updating with each in turn, which
the supervisor then uses for the samples before onset.  ``None`` instead of a model
means no intention recognition (the fixed plan).

:class:`PredictionFilter` turns ``p`` into the slot the robot reacts to
(``human_slot``): it changes only when a new slot leads with
``p >= confidence`` for ``hold_samples`` samples in a row, so a one-sample
flicker changes nothing, and it stays set until the worker's part is placed.

A model that says the rate of the samples it learnt from (``rate_hz``, as the
streaming networks do) is used only where the hand comes at that rate
(:func:`rate_problem`): at another one the filter predicts nothing for the
motion, as without a model, and logs ``model_unfit`` at the first such motion
in a row, so the robot keeps to its plan and its speed scaling rather than
follow a slot read at the wrong speed.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from hrc_viz.sources import HandSource
from hrc_viz.supervisor.events import EventKind, EventLog

RATE_TOLERANCE = 0.01  # a model's rate and the hand's may differ by this share (rounding), no more


def rate_problem(model_hz: float | None, hand_hz: float, name: str = "the model") -> str:
    """Why a model that learnt from samples at ``model_hz`` cannot take a hand sampled at ``hand_hz``
    ("" where it can, or where its rate is not known).

    Its inputs are per sample: the velocity input is the displacement over its last samples, the
    end-point prior looks a number of samples ahead, and the LSTM learnt how a reach unfolds step
    by step.  At another rate each of them means another speed and another time, so what it
    names rests on nothing it learnt (a 60 Hz model drove the 30 Hz cell without a word before
    this check)."""
    if model_hz is None or abs(model_hz - hand_hz) <= RATE_TOLERANCE * hand_hz:
        return ""
    return (
        f"{name} learnt from hand samples at {model_hz:g} Hz, but the hand comes at {hand_hz:g} Hz "
        "(camera.rate_hz, or the replayed recordings' rate): its inputs are per sample, so at "
        "another rate they mean another speed. Train a model on recordings imported at the hand's rate "
        f"(python -m hrc_viz.data import-csv ... --rate {hand_hz:g}), or replay recordings "
        f"imported at its rate (--rate {model_hz:g})"
    )


@runtime_checkable
class IntentModel(Protocol):
    """A streaming intention model: ``update`` takes one hand sample (3,) m (NaN: missing), returns p(slot)."""

    def reset(self) -> None: ...

    def update(self, c: np.ndarray) -> np.ndarray: ...


class OracleIntent:
    """Knows the worker's true slot from onset (``source.target``): the benchmark's upper bound."""

    def __init__(self, source: HandSource, n_slots: int) -> None:
        self.source = source
        self.n_slots = n_slots

    def reset(self) -> None:
        pass

    def update(self, c: np.ndarray) -> np.ndarray:
        p = np.full(self.n_slots, 1.0 / self.n_slots)
        if self.source.target is not None:
            p = np.zeros(self.n_slots)
            p[self.source.target] = 1.0
        return p


class PredictionFilter:
    """p(slot) of the current motion and the worker's slot the robot reacts to (with hysteresis)."""

    def __init__(
        self, model: IntentModel | None, confidence: float, hold_samples: int, log: EventLog
    ) -> None:
        self.model = model
        self.confidence = confidence
        self.hold_samples = hold_samples
        self.log = log
        self.p: np.ndarray | None = None
        self.human_slot: int | None = None
        self._candidate: tuple[int, int] | None = None  # (slot, samples in a row)
        self._next_model: IntentModel | None = None
        self._swap_at_onset = False
        self.hand_hz: float | None = None  # the hand's rate (the supervisor sets it every sample)
        self.refused: IntentModel | None = None  # the model in use, where its rate does not fit
        self._told: IntentModel | None = None  # the unfit model the log last named

    def replace_model(self, model: IntentModel | None) -> None:
        """Use ``model`` (``None``: no intention recognition) from the next motion onset on."""
        self._next_model, self._swap_at_onset = model, True

    @property
    def replacing(self) -> bool:
        """Whether another model waits for the next onset (:meth:`replace_model`)."""
        return self._swap_at_onset

    def start_motion(self, before_onset: np.ndarray) -> None:
        """At onset: take a queued model, reset it and let it catch up on the samples (k, 3) before onset."""
        self._candidate = None
        if self._swap_at_onset:
            self.model, self._next_model, self._swap_at_onset = self._next_model, None, False
        self.refused = None
        model_hz = getattr(self.model, "rate_hz", None)
        if self.hand_hz is not None and rate_problem(model_hz, self.hand_hz):
            self.refused = self.model  # not used for this motion: no prediction, as without a model
            if self._told is not self.model:  # once for motions in a row
                self._told = self.model
                self.log.add(
                    EventKind.MODEL_UNFIT, model_hz=model_hz, hand_hz=round(self.hand_hz, 6)
                )
            return
        self._told = None  # fit now: said again should it become unfit
        if self.model is not None:
            self.model.reset()
            catch_up = getattr(self.model, "catch_up", None)  # one pass where a model has it
            if catch_up is not None:
                catch_up(before_onset)
            else:
                for sample in before_onset:
                    self.model.update(sample)

    def update(self, c: np.ndarray) -> None:
        """One hand sample during the motion: new p(slot), and the hysteresis on its leading slot."""
        if self.model is None or self.refused is not None:
            return
        self.p = p = np.asarray(self.model.update(c), float)
        best = int(np.argmax(p))
        if best == self.human_slot or p[best] < self.confidence:
            self._candidate = None
            return
        count = self._candidate[1] + 1 if self._candidate and self._candidate[0] == best else 1
        self._candidate = (best, count)
        if count >= self.hold_samples:
            self._candidate = None
            self.log.add(EventKind.PREDICTION, slot=best, p=round(float(p[best]), 3))
            self.human_slot = best

    def models(self) -> list:
        """The model in use and one queued for the next onset (those that are set)."""
        return [m for m in (self.model, self._next_model) if m is not None]

    def learn(self, slot: int) -> bool:
        """The finished motion went to ``slot``: let an adapting model learn from it (True if it did)."""
        learn = getattr(self.model, "learn", None)
        if learn is None or self.refused is not None:  # an unfit model saw nothing of this motion
            return False
        return bool(learn(slot))

    def clear(self) -> None:
        """The worker's motion is over (placed or aborted): nothing predicted."""
        self.human_slot = self.p = None
