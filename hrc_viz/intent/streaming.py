"""Streaming intention inference: one motion at a time, ``reset()`` then ``update(c) -> p`` per hand sample.

LSTM models run in numpy (small-batch torch is dominated by per-call
overhead: one 3-layer ``nn.LSTM(256)`` step at batch 1 takes ~0.3-1.5 ms on a
2-core CPU, against tens of microseconds of arithmetic) with the paper's scheme: the LSTM state is kept for
the positions whose features can no longer change (``lookahead`` samples back:
15 for the centred preprocessing), and each update advances that state by one
step and recomputes only the last ``lookahead`` positions from it, 16 LSTM
steps in all.  With causal or no preprocessing, each update is one LSTM step.
Transformer and P&F models re-encode the whole prefix with torch at every
sample, as the seed describes for transformers.  A fitted baseline
(:mod:`hrc_viz.intent.baselines`) streams as :class:`BaselineStream`, one
sample's work per update; :func:`open_model` opens either from its file.

The output equals the network applied to the prefix on its own (tested within
1e-5 at every step).  NaN policy (as in training): a missing sample repeats
the last valid one; before the first valid sample ``p`` is uniform.
"""

from __future__ import annotations

import copy

import numpy as np
import torch

from hrc_viz.data.cell_frame import FRAME_M, frame_offset
from hrc_viz.data.trim import model_start_note, trained_start
from hrc_viz.intent import baselines, checkpoint
from hrc_viz.intent.baselines import minimum_jerk_rows
from hrc_viz.intent.inputs import VELOCITY_WINDOW, Normalizer
from hrc_viz.intent.models import LSTMNet, ModelConfig, Preprocessing
from hrc_viz.workcell import slot_names_note, slot_order_problem


def _np(t: torch.Tensor) -> np.ndarray:
    return t.detach().cpu().numpy().astype(np.float32)


def _softmax(z: np.ndarray) -> np.ndarray:
    e = np.exp(z - z.max())
    return e / e.sum()


class NumpyFrontEnd:
    """The preprocessing module (or the ablations' embedding) in numpy, identical to the torch one."""

    def __init__(self, model: LSTMNet) -> None:
        front, cfg = model.front, model.cfg
        self.is_prep = isinstance(front, Preprocessing)
        if not self.is_prep:
            self.w, self.b = _np(front.fc.weight).T, _np(front.fc.bias)
            self.left_context = 0
            return
        self.causal = front.causal
        self.k = cfg.conv_kernel
        self.convs = [
            (np.ascontiguousarray(_np(c.weight).reshape(c.weight.shape[0], -1).T), _np(c.bias))
            for c in (front.conv1, front.conv2)
        ]
        self.bypass = (np.ascontiguousarray(_np(front.bypass.weight).T), _np(front.bypass.bias))
        self.out = (np.ascontiguousarray(_np(front.out.weight).T), _np(front.out.bias))
        self._out_w = torch.from_numpy(self.out[0])
        kernels = np.array(cfg.pool_kernels)
        self.pool_left = (
            kernels - 1 if self.causal else kernels // 2
        )  # window extent each side, per kernel
        self.pool_right = np.zeros_like(kernels) if self.causal else kernels // 2
        half, biggest = self.k // 2, max(cfg.pool_kernels)
        # Inputs left of a position that its feature depends on, with a margin for the window's own edge.
        self.left_context = (
            2 * (self.k - 1) + biggest - 1 if self.causal else 2 * half + biggest // 2
        ) + 2

    def _conv(self, x: np.ndarray, w: np.ndarray, b: np.ndarray) -> np.ndarray:
        half = self.k // 2
        left, right = (self.k - 1, 0) if self.causal else (half, half)
        xp = np.concatenate([np.repeat(x[:1], left, 0), x, np.repeat(x[-1:], right, 0)])
        cols = np.stack([xp[j : j + len(x)] for j in range(self.k)], axis=2).reshape(
            len(x), -1
        )  # (T, C*k)
        return np.maximum(cols @ w + b, 0.0)

    def _pooled(self, h: np.ndarray, last: int) -> np.ndarray:
        """Every pooling kernel's window means at the last ``last`` positions, concatenated as the
        torch module does (kernel-major channels): one cumulative sum and one gather for all kernels."""
        T, C = h.shape
        cs = np.concatenate([np.zeros((1, C), h.dtype), np.cumsum(h, axis=0)])
        t = np.arange(T - last, T)
        lo = np.maximum(t[None] - self.pool_left[:, None], 0)  # (kernels, last)
        hi = np.minimum(t[None] + self.pool_right[:, None] + 1, T)
        means = (cs[hi] - cs[lo]) / (hi - lo)[..., None].astype(h.dtype)  # (kernels, last, C)
        return means.transpose(1, 0, 2).reshape(last, -1)

    def __call__(self, x: np.ndarray, last: int | None = None) -> np.ndarray:
        """Features of the last ``last`` positions (all by default) of inputs ``(T, 3)`` taken as a sequence."""
        last = len(x) if last is None else last
        if not self.is_prep:
            return np.maximum(x[-last:] @ self.w + self.b, 0.0)
        h = self._conv(self._conv(x, *self.convs[0]), *self.convs[1])
        z = self._pooled(h, last)
        z += np.maximum(x[-last:] @ self.bypass[0] + self.bypass[1], 0.0)
        # torch's GEMM is about twice as fast as numpy's for this (a few rows, 960 x 256).
        out = torch.mm(torch.from_numpy(z), self._out_w).numpy()
        out += self.out[1]
        return np.maximum(out, 0.0, out=out)


class NumpyLSTM:
    """The stacked LSTM and output layer of :class:`LSTMNet` in numpy.

    Per step, numpy's per-call overhead costs about as much as the arithmetic, so the cell is laid
    out for few calls and no allocations: the gates are reordered from torch's i, f, g, o to
    i, f, o, g, so that one slice holds the three sigmoid gates, and sigmoid(z) = (1 + tanh(z / 2)) / 2
    with those rows pre-scaled by 1/2, so one tanh serves all four gates.  (Folding each position's
    input projection into the recurrent product as an extra one-hot row was tried: slower.)
    """

    def __init__(self, model: LSTMNet) -> None:
        lstm = model.lstm
        H = self.hidden = lstm.hidden_size
        order = np.r_[0 : 2 * H, 3 * H : 4 * H, 2 * H : 3 * H]  # torch's i, f, g, o -> i, f, o, g
        scale = np.ones(4 * H, np.float32)
        scale[: 3 * H] = 0.5
        self.layers = []
        for layer in range(lstm.num_layers):
            # Contiguous (in, 4H) copies: matrix-vector products on transposed views are several times slower.
            w_ih = np.ascontiguousarray(
                _np(getattr(lstm, f"weight_ih_l{layer}")).T[:, order] * scale
            )
            w_hh = np.ascontiguousarray(
                _np(getattr(lstm, f"weight_hh_l{layer}")).T[:, order] * scale
            )
            bias = (
                _np(getattr(lstm, f"bias_ih_l{layer}")) + _np(getattr(lstm, f"bias_hh_l{layer}"))
            )[order] * scale
            self.layers.append((w_ih, w_hh, bias))
        self._w_ih_torch = [torch.from_numpy(w_ih) for w_ih, _, _ in self.layers]
        self.head = (np.ascontiguousarray(_np(model.head.weight).T), _np(model.head.bias))

    def zero_state(self) -> list[tuple[np.ndarray, np.ndarray]]:
        z = np.zeros(self.hidden, np.float32)
        return [(z, z) for _ in self.layers]

    def run(self, feats: np.ndarray, state, keep: int = 0) -> tuple[np.ndarray, list, list]:
        """Run positions ``feats`` ``(T, 256)`` from ``state``.

        Returns the last layer's outputs ``(T, H)``, the state after all ``T`` positions and the
        state after the first ``keep`` of them (both of new arrays; ``state`` is not modified).
        """
        T, H = len(feats), self.hidden
        if not 0 <= keep <= T:
            raise ValueError(f"keep must be within 0..{T}, got {keep}")
        z, ig, tanh_c = (
            np.empty(4 * H, np.float32),
            np.empty(H, np.float32),
            np.empty(H, np.float32),
        )
        sig, i, f, o, g = z[: 3 * H], z[:H], z[H : 2 * H], z[2 * H : 3 * H], z[3 * H :]
        x, end_state, kept_state = feats, [], []
        for layer, ((_, w_hh, bias), (h0, c0)) in enumerate(zip(self.layers, state)):
            # All positions' input projections in one product: torch's GEMM is about twice as fast
            # as numpy's at these shapes (a few rows, 256 x 1024) and shares the arrays' memory.
            pre = torch.mm(torch.from_numpy(x), self._w_ih_torch[layer]).numpy()
            pre += bias
            out = np.empty((T, H), np.float32)
            h, c = h0, c0.copy()
            if keep == 0:
                kept_state.append((h0, c0))
            for t in range(T):
                np.dot(h, w_hh, out=z)
                z += pre[t]
                np.tanh(z, out=z)
                sig *= 0.5
                sig += 0.5  # i, f, o: sigmoid; g: tanh
                c *= f
                np.multiply(i, g, out=ig)
                c += ig
                np.tanh(c, out=tanh_c)
                h = out[t]
                np.multiply(o, tanh_c, out=h)
                if t + 1 == keep:
                    kept_state.append((h.copy(), c.copy()))
            x = out
            end_state.append((h.copy(), c))
        return x, end_state, kept_state

    def logits(self, y: np.ndarray, feat: np.ndarray) -> np.ndarray:
        return (y + feat) @ self.head[0] + self.head[1]


class NumpyPrior:
    """:class:`~hrc_viz.intent.models.EndPointPrior` in numpy, for one input row."""

    def __init__(self, prior) -> None:
        def f64(t):
            return t.detach().cpu().numpy().astype(np.float64)

        self.end_points, self.mean, self.pos_std, self.vel_std = (
            f64(prior.end_points),
            f64(prior.pos_mean),
            f64(prior.pos_std),
            f64(prior.vel_std),
        )
        self.trained_end_points = self.end_points.copy()
        self.lead = float(prior.lead)
        self.minimum_jerk = prior.minimum_jerk
        self.gain = float(prior.log_gain.detach().exp())
        self.radius = float(prior.log_radius.detach().exp())
        self.heading = None  # (the class ways, gain, radius) with the heading term
        self.heading_gain = self.heading_radius = None
        if prior.heading:
            self.heading_gain = float(prior.log_heading_gain.detach().exp())
            self.heading_radius = float(prior.log_heading_radius.detach().exp())
        self.set_end_points(self.end_points)

    def set_end_points(self, ends: np.ndarray) -> None:
        """Use the class end points ``ends`` ``(m, 3)`` (in the prior's frame, :meth:`where`)."""
        self.end_points = np.array(ends, dtype=np.float64)
        if self.heading_gain is not None:
            norms = np.maximum(np.linalg.norm(self.end_points, axis=1, keepdims=True), 1e-9)
            self.heading = (self.end_points / norms, self.heading_gain, self.heading_radius)

    def where(self, x: np.ndarray) -> np.ndarray:
        """The hand at input row ``x`` in the end points' frame (world, or the displacement from
        the reach's start on displacement inputs): a reach's end, where its last row is ``x``."""
        return np.asarray(x, np.float64)[:3] * self.pos_std + self.mean

    def __call__(self, x: np.ndarray, first: np.ndarray, index: int) -> np.ndarray:
        """The prior's logits for input row ``x``, ``index`` samples after the reach's first row ``first``."""
        x = np.asarray(x, np.float64)
        c, step = x[:3] * self.pos_std + self.mean, x[3:6] * self.vel_std
        if self.minimum_jerk:
            start = np.asarray(first, np.float64)[:3] * self.pos_std + self.mean
            ahead = minimum_jerk_rows(
                c, step, start, index, VELOCITY_WINDOW, self.lead, self.end_points
            )
        else:
            ahead = c + self.lead * step
        d = np.linalg.norm(ahead - self.end_points, axis=1)
        out = -self.gain * (d - d.min()) / (d.min() + self.radius)
        if self.heading is not None:
            ways, gain, radius = self.heading
            disp = x[:3] * self.pos_std + self.mean
            out = out + gain * (ways @ disp) / (np.linalg.norm(disp) + radius)
        return out


def _take(model, c: np.ndarray) -> bool:
    """Hand sample ``c`` taken into ``model.last_valid`` and ``model.first`` (a missing one,
    all NaN, leaves the last valid one); False before any valid sample.  A clear error for a
    sample that is not ``(3,)`` or only partly missing."""
    c = np.asarray(c, dtype=np.float64)
    if c.shape != (3,):
        raise ValueError(f"hand sample must have shape (3,), got {c.shape}")
    if np.all(np.isfinite(c)):
        model.last_valid = c
        if model.first is None:
            model.first = c
    elif np.any(np.isfinite(c)):
        raise ValueError("a hand sample must be all finite or all NaN (missing)")
    return model.last_valid is not None


class StreamingPredictor:
    """Per-motion predictor: ``reset()`` at onset, ``update(c)`` for each hand sample, returns ``p`` (m,)."""

    def __init__(
        self,
        model: torch.nn.Module,
        cfg: ModelConfig,
        normalizer: Normalizer,
        rate_hz: float | None = None,
    ) -> None:
        self.model, self.cfg, self.normalizer = model, cfg, normalizer
        # the rate of the samples it learnt from (None: not known); the supervisor checks it
        self.rate_hz = rate_hz
        self.n_classes = cfg.n_classes
        self.lstm = isinstance(model, LSTMNet)
        if self.lstm:
            self.front = NumpyFrontEnd(model)
            self.rnn = NumpyLSTM(model)
            self.look = cfg.lookahead
            self.prior = None if model.prior is None else NumpyPrior(model.prior)
        self.adapter = (
            None  # a HeadAdapter while adapting to the worker at hand (enable_adaptation)
        )
        self.end_adapter = None  # and one of the prior's end points (EndPointAdapter)
        self.reset()

    def enable_adaptation(self, acfg) -> bool:
        """Adapt the output layer from each reach given to :meth:`learn` (and, with
        ``acfg.prior_end_points``, the end-point prior's end points); False where the model
        cannot (not an LSTM)."""
        if not self.lstm:
            return False
        from hrc_viz.intent.adapt import EndPointAdapter, HeadAdapter

        if self.adapter is None:
            self.adapter = HeadAdapter(self.rnn.head[0], self.rnn.head[1], acfg)
            self.end_adapter = None
            if self.prior is not None and acfg.prior_end_points:
                self.end_adapter = EndPointAdapter(self.prior.trained_end_points, acfg.rule_prior)
        return True

    def disable_adaptation(self) -> None:
        """Back to the trained output layer (and the prior's trained end points)."""
        self.adapter, self.end_adapter = None, None
        if self.lstm and self.prior is not None:
            self.prior.set_end_points(self.prior.trained_end_points)

    def learn(self, label: int) -> bool:
        """The motion since ``reset`` went to ``label``: adapt on it (when adapting); True if it did."""
        if self.adapter is None:
            return False
        label = int(label)
        if not 0 <= label < self.n_classes:
            raise ValueError(f"label {label} is not one of the model's {self.n_classes} classes")
        if not len(self.inputs):  # no valid sample of the motion: nothing to learn
            return False
        missing = len(self.inputs) - len(self._z)
        if missing:  # switched on mid-reach: the prefixes before, replayed
            zs, offsets = self._head_inputs(missing)
            self._z = zs + self._z
            self._offset = (offsets if self.prior is not None else []) + self._offset
        offset = np.array(self._offset) if self.prior is not None else None
        if self.end_adapter is not None:  # the slot's end point moves to where this reach ended,
            ends = self.end_adapter.learn(self.prior.where(self.inputs[-1]), label)
            self.prior.set_end_points(ends)  # and the layer learns on the prior that predicts next
            x = self.inputs
            offset = np.array([self.prior(x[i], x[0], i) for i in range(len(x))])
        self.adapter.learn(np.array(self._z), label, offset)  # a row per prefix
        self._z, self._offset = [], []
        return True

    @classmethod
    def from_checkpoint(cls, path, n_slots: int | None = None, workcell=None) -> StreamingPredictor:
        """The model at ``path``; with ``n_slots``, a ``ValueError`` unless it predicts that many
        classes; with ``workcell``, also unless it learnt from reaches in the workcell's frame
        (:func:`frame_problem`)."""
        model, ckpt = checkpoint.load(path)
        predictor = cls(model, ckpt["model_config"], ckpt["normalizer"], float(ckpt["rate_hz"]))
        frame = "" if workcell is None else frame_problem(ckpt["normalizer"], workcell)
        _refuse_unfit(path, predictor.n_classes, ckpt["class_names"], frame, n_slots, workcell)
        return predictor

    def reset(self) -> None:
        """Start a new motion."""
        self.inputs = np.zeros((0, self.normalizer.channels), np.float32)
        self.last_valid: np.ndarray | None = None
        self.first: np.ndarray | None = None
        self._recent = np.zeros((0, 3))  # the last filled samples, for the velocity input
        self.p = np.full(self.n_classes, 1.0 / self.n_classes)
        self._z: list[np.ndarray] = []  # head inputs of this motion, while adapting
        self._offset: list[
            np.ndarray
        ] = []  # and the end-point prior's logits, where the model has it
        if self.lstm:
            self.stable = 0  # positions folded into the kept state
            self.state = self.rnn.zero_state()

    def update(self, c: np.ndarray) -> np.ndarray:
        """Add one hand sample (metres, world frame; NaN if missing) and return the class probabilities."""
        if self._append(c):
            self.p = self._lstm_update() if self.lstm else self._reencode()
        return self.p.copy()  # before the first valid sample: uniform

    def catch_up(self, samples: np.ndarray) -> np.ndarray:
        """:meth:`update` with each of ``samples`` ``(k, 3)`` in turn, returning the last ``p``, in one
        pass of the network over them: the p of the last, and the state that later updates
        start from, are those of ``k`` updates (to float rounding, tested) at a fraction of the
        cost.  What the supervisor hands over at onset, from where the hand last rested, is 15-25
        samples, each of which would cost an update of its own.  While adapting, it updates
        sample by sample: the adapter learns from every prefix's features."""
        samples = np.asarray(samples, dtype=np.float64).reshape(-1, 3)
        if self.adapter is not None:
            for c in samples:
                self.update(c)
            return self.p.copy()
        if any([self._append(c) for c in samples]):
            self.p = self._lstm_update() if self.lstm else self._reencode()
        return self.p.copy()

    def _append(self, c: np.ndarray) -> bool:
        """One hand sample's inputs appended (a missing one repeats the last valid); False before any valid one."""
        if not _take(self, c):
            return False
        x = self.normalizer.apply(self.last_valid[None], first=self.first, before=self._recent)
        self._recent = np.r_[self._recent, self.last_valid[None]][-VELOCITY_WINDOW:]
        self.inputs = np.concatenate([self.inputs, x])
        return True

    def _lstm_update(self) -> np.ndarray:
        y, feat, offset = self._lstm_step()
        if self.adapter is None:
            return _softmax(self.rnn.logits(y, feat).astype(np.float64) + offset)
        z = (y + feat).astype(np.float64)
        self._z.append(z)
        if self.prior is not None:
            self._offset.append(offset)
        return _softmax(self.adapter.logits(z) + offset)

    def _lstm_step(self):
        """One update's network pass over ``self.inputs``: the last LSTM's output and the head's
        bypass features at the newest position, and the end-point prior's logits (0 without)."""
        n = len(self.inputs)
        stable_now = max(0, n - self.look)
        start = max(0, self.stable - self.front.left_context)
        feats = self.front(self.inputs[start:n], last=n - self.stable)  # positions stable .. n-1
        newly = stable_now - self.stable
        if self.look == 0:
            # Causal: the new position is final at once, and its output is the answer.
            y, self.state, _ = self.rnn.run(feats, self.state)
        else:
            # One pass over positions stable .. n-1: the state after the newly final ones is kept,
            # the last min(n, lookahead) are recomputed from it at every update.
            y, _, self.state = self.rnn.run(feats, self.state, keep=newly)
        self.stable = stable_now
        offset = 0.0 if self.prior is None else self.prior(self.inputs[-1], self.inputs[0], n - 1)
        return y[-1], feats[-1], offset

    def _head_inputs(self, count: int) -> tuple[list, list]:
        """The head inputs and prior logits of the motion's first ``count`` prefixes, as updates
        from its first sample would have given them (a twin of this predictor replays its
        inputs; this one is left as it is): adaptation switched on mid-reach learns the whole
        reach, as a rule does."""
        twin = copy.copy(self)
        twin.stable, twin.state = 0, self.rnn.zero_state()
        zs, offsets = [], []
        for i in range(count):
            twin.inputs = self.inputs[: i + 1]
            y, feat, offset = twin._lstm_step()
            zs.append((y + feat).astype(np.float64))
            offsets.append(offset)
        return zs, offsets

    @torch.no_grad()
    def _reencode(self) -> np.ndarray:
        x = torch.from_numpy(self.inputs)[None]
        logits = self.model(x, torch.tensor([len(self.inputs)]))[0]
        return torch.softmax(logits, dim=0).numpy().astype(np.float64)


class BaselineStream:
    """A fitted baseline as the supervisor's intention model: ``reset()``, then ``update(c) -> p``.

    By default ``p`` is 1 for the class the rule names after the samples so far and 0 for the
    others (uniform before the first valid sample): the rule is always sure, so the supervisor's
    confidence threshold holds none of its slots back, and only the filter's
    ``prediction_hold_samples`` does (the README's collaboration benchmark measures what that
    costs).  With ``probabilities``, ``p`` is :meth:`Baseline.probabilities`' (the softmax of
    the rule's scores, surer the farther the hand has come, at the scale fit on its training
    file, across its people where it names two or more), so the threshold, the ``confidence``
    policy's risk and Bayes' rule with the worker's habits weigh it as they weigh a network's.
    Each update costs one sample's work, not the prefix's: the nearest-neighbour and class-mean
    rules keep each reference curve's running sum of squared distances, and the others need the
    hand now, its first valid sample and where it was
    ``HORIZON`` s ago.  The class named after every sample is
    :meth:`Baseline.predict_sequence`'s of the whole prefix, and ``p`` its ``probabilities``
    (tested, every kind).  Missing samples (NaN) repeat the last valid one, as there.

    With :meth:`enable_adaptation` the rule learns the worker at hand from each reach given to
    :meth:`learn` (:func:`baselines.adapted`: the end points move to where this person's
    reaches end; nearest-neighbour takes them as curves); :meth:`disable_adaptation` returns to
    the trained rule."""

    def __init__(self, baseline: baselines.Baseline, probabilities: bool = False) -> None:
        if probabilities and baseline.scale is None:
            raise ValueError(baselines.unscaled(baseline.kind))
        self.trained = baseline
        self.kind = baseline.kind
        self.probabilities = probabilities
        self.n_classes = len(baseline.class_names)
        self.rate_hz = float(baseline.rate_hz)  # the supervisor checks it against the hand's
        self.k = baselines.horizon_samples(self.rate_hz)
        self.adapter = None  # a RuleAdapter while adapting to the worker at hand
        self._use(baseline)

    def _use(self, baseline: baselines.Baseline) -> None:
        """Predict with ``baseline`` (the trained rule or an adapted one) from a fresh motion."""
        self.baseline = baseline
        self._adapted_on = 0 if self.adapter is None else self.adapter.reaches
        ends = np.asarray(baseline.end_points, dtype=float)
        self.ends = ends
        self.shares = baseline.shares
        self.common = int(np.argmax(self.shares))
        if self.kind == "heading":
            self.unit_ends = ends / np.linalg.norm(ends, axis=1, keepdims=True)
        # the curve rules' classes: their curves in class order, and where each class begins
        labels = np.asarray(baseline.curve_labels)
        self.order = np.argsort(labels, kind="stable")
        self.classes, self.starts = np.unique(labels[self.order], return_index=True)
        self.reset()

    def enable_adaptation(self, acfg) -> bool:
        """Learn this worker from each reach given to :meth:`learn` (``acfg.rule_prior``: how many
        of the worker's reaches of a slot its trained end point weighs); True (every rule can)."""
        from hrc_viz.intent.adapt import RuleAdapter

        if self.adapter is None:
            self.adapter = RuleAdapter(self.trained, acfg.rule_prior)
        return True

    def disable_adaptation(self) -> None:
        """Back to the trained rule (from a fresh motion)."""
        if self.adapter is not None:
            self.adapter = None
            self._use(self.trained)

    def learn(self, label: int) -> bool:
        """The motion since ``reset`` went to ``label``: learn from it (when adapting); True if it
        did (not for a motion with no valid sample).  The next motion starts afresh."""
        if self.adapter is None or self.first is None or not self._reach:
            return False
        self._use(self.adapter.learn(np.array(self._reach), int(label)))
        return True

    def take_adaptation(self, other: BaselineStream) -> None:
        """Go on from what ``other``, the same rule told another way (the web app's *Rules'
        probabilities* switch makes the rule again), has learnt of this worker: the two share
        its reaches, so one that ``other`` learns after this (the reach under way at the switch)
        is this stream's too from its next motion.  Nothing where ``other`` is not adapting."""
        if other.adapter is None:
            return
        same = other.kind == self.kind and all(
            np.array_equal(getattr(other.trained, f), getattr(self.trained, f))
            for f in ("end_points", "curves", "curve_labels")
        )
        if not same:
            raise ValueError(
                f"the {self.kind} rule cannot take over the adaptation of another rule "
                f"({other.kind}, fit on other reaches)"
            )
        self.adapter = other.adapter
        self._use(self.adapter.rule())

    def reset(self) -> None:
        """Start a new motion (with the rule adapted on every reach learnt so far)."""
        if self.adapter is not None and self.adapter.reaches != self._adapted_on:
            self._use(self.adapter.rule())  # learnt by the stream this one took over from
            return  # (_use reset)
        self._reach: list[np.ndarray] = []  # its samples, for learn
        self.first: np.ndarray | None = None
        self.last_valid: np.ndarray | None = None
        self.n = 0  # samples since the first valid one
        self.window: list[np.ndarray] = []  # the last k + 1 positions the rule reads
        self.sums = np.zeros(len(self.baseline.curves))
        self.p = np.full(self.n_classes, 1.0 / self.n_classes)

    def update(self, c: np.ndarray) -> np.ndarray:
        """Add one hand sample (metres, world frame; NaN if missing) and return p."""
        taken = _take(self, c)
        self._reach.append(
            np.array(c, dtype=float)
        )  # the whole motion, should adaptation start in it
        if not taken:
            return self.p.copy()
        label, scores = self._label(self.last_valid)
        self.n += 1
        if not self.probabilities:
            self.p = np.zeros(self.n_classes)
            self.p[label] = 1.0
        elif scores is None:  # heading before the hand has moved
            self.p = self.shares.copy()
        else:
            far = float(np.linalg.norm(self.last_valid - self.first))
            self.p = baselines.softmax_rows(self.baseline.factor(far) * scores)
        return self.p.copy()

    def _label(self, x: np.ndarray) -> tuple[int, np.ndarray | None]:
        """The class after sample ``self.n`` (0: the first valid), as ``predict_sequence`` names
        it, and the rule's scores of the classes (:meth:`Baseline.scores`; None where it has
        nothing to go on)."""
        kind, n, k = self.kind, self.n, self.k
        rel = x - self.first
        if kind == "heading":
            far = float(np.linalg.norm(rel))
            if not far > 0:
                return self.common, None
            scores = self.unit_ends @ rel / max(far, 1e-300)
            return int(np.argmax(scores)), scores
        if kind in ("nearest-neighbour", "class-mean"):
            curves = self.baseline.curves
            ref = curves[:, min(n, curves.shape[1] - 1)]  # a curve ended repeats its last sample
            self.sums += np.sum((ref - rel[None]) ** 2, axis=1)
            mean_sq = self.sums / (n + 1)
            label = int(self.baseline.curve_labels[np.argmin(mean_sq)])
            if not self.probabilities:
                return label, None
            scores = np.full(self.n_classes, -np.inf)
            scores[self.classes] = -np.minimum.reduceat(mean_sq[self.order], self.starts)
            return label, scores
        pos = x if kind in ("end-point", "minimum-jerk") else rel
        self.window = [*self.window[-k:], pos]  # positions n - k .. n (fewer near the start)
        then = self.window[0]
        steps = max(n - max(n - k, 0), 1)
        if kind.startswith("end-point"):
            ahead = pos + (pos - then) / steps * k
        else:  # minimum-jerk: the reach's first valid sample is its start
            start = self.first if kind == "minimum-jerk" else np.zeros(3)
            step = (pos - then) / steps
            ahead = minimum_jerk_rows(pos, step, start, n, k, k, self.ends)
        scores = -np.sum((ahead[None] - self.ends) ** 2, axis=1)
        return int(np.argmax(scores)), scores

    def catch_up(self, samples: np.ndarray) -> np.ndarray:
        """:meth:`update` with each of ``samples`` ``(k, 3)`` in turn; the last ``p``."""
        for c in np.asarray(samples, dtype=np.float64).reshape(-1, 3):
            self.update(c)
        return self.p.copy()


def open_model(path, n_slots: int | None = None, workcell=None, probabilities: bool = False):
    """The streaming model in the file at ``path``: a network's :class:`StreamingPredictor` or a
    fitted baseline's :class:`BaselineStream` (with ``probabilities``, the rule's p; else always
    sure), refused as ``StreamingPredictor.from_checkpoint`` refuses a network (another class
    count, another frame, slots in another order)."""
    ckpt = checkpoint.read(path)
    if ckpt["format"] != baselines.FORMAT:
        return StreamingPredictor.from_checkpoint(path, n_slots, workcell)
    try:
        stream = BaselineStream(baselines.from_dict(ckpt), probabilities)
    except ValueError as exc:  # a file fit before the rules had probabilities
        raise ValueError(f"{path}: {exc} (or set intent.rule_probabilities: false)") from exc
    frame = "" if workcell is None else baseline_frame_problem(stream.baseline, workcell)
    _refuse_unfit(path, stream.n_classes, ckpt["class_names"], frame, n_slots, workcell)
    return stream


def _refuse_unfit(path, n_classes: int, class_names, frame: str, n_slots, workcell) -> None:
    """A ``ValueError`` for the model file at ``path`` where it does not fit the cell: another
    class count than ``n_slots``, ``frame`` (its frame problem, "" if none), or ``workcell``'s
    slots as its classes in another order (each check only where ``n_slots`` or ``workcell``
    is given)."""
    if n_slots is not None and n_classes != n_slots:
        raise ValueError(
            f"{path} predicts {n_classes} classes but the workcell has {n_slots} slots"
        )
    if frame:
        raise ValueError(f"{path}: {frame}")
    if workcell is not None and (
        problem := slot_order_problem(class_names, workcell.slot_names, str(path), True)
    ):
        raise ValueError(problem)


def baseline_note(*names: str) -> str:
    """What a user is told where the baselines ``names`` drive the cell: they are always sure."""
    if len(names) == 1:
        head = f"{names[0]} is a rule, not a network: it names one slot after every sample"
    else:
        head = f"{', '.join(names)} are rules, not networks: each names one slot after every sample"
    return (
        f"note: {head} with p = 1, so the prediction threshold "
        "(supervisor.prediction_confidence) holds none of those slots back; only "
        "prediction_hold_samples does (a slot named that many samples in a row)"
    )


def probabilities_note(name: str, people: int = 0) -> str:
    """What a user is told where the baseline ``name`` drives the cell with probabilities, its
    scale fit across ``people`` people (0: on its training reaches themselves)."""
    fit = (
        f"fit across {people} people of its training file, each held out in turn (scored by "
        "the rule fit on the others, as a new worker will be)"
        if people
        else "fit on its training file's own reaches (a file of one person, or without "
        "subject: on a new worker it may be surer than it is right)"
    )
    return (
        f"note: {name} is a rule, not a network: its p is the softmax of its scores at the "
        f"scale {fit} (intent.rule_probabilities: true), so the prediction threshold and the "
        "worker's habits weigh it as a network's"
    )


def file_baseline_note(path, name: str | None = None, probabilities: bool = False) -> str:
    """:func:`baseline_note` (with ``probabilities``, :func:`probabilities_note`) where the file
    at ``path`` (called ``name``) holds a fitted baseline ("" for a network, or where the file
    cannot be read: loading it says why)."""
    try:
        ckpt = checkpoint.read(path)
    except checkpoint.CheckpointError:
        return ""
    if ckpt["format"] != baselines.FORMAT:
        return ""
    name, kind = str(name or path), str(ckpt.get("kind"))
    told = name if name == kind else f"{name} ({kind})"
    if not probabilities:
        return baseline_note(told)
    return probabilities_note(told, int(ckpt.get("scale_people", 0)))


def baseline_frame_problem(baseline: baselines.Baseline, workcell) -> str:
    """Why a baseline's end points do not fit ``workcell``'s frame ("" where they may).

    The ``end-point`` and ``minimum-jerk`` rules name the class whose mean end point, in the
    frame the reaches were recorded in, is nearest where the hand is going: fit on a lab's
    recordings in its own frame, every hand in the cell is far from all of them.  The others
    read displacements from the reach's start (and so cannot be checked)."""
    if baseline.kind not in ("end-point", "minimum-jerk"):
        return ""
    found = frame_offset(np.asarray(baseline.end_points).mean(axis=0), workcell)
    if found is None:
        return ""
    where, off = found
    return (
        f"its classes' end points lie around ({where}) m, {off:.2f} m from the workcell's "
        f"middle (more than {FRAME_M:g} m): the reaches it was fit on were recorded in another "
        f"frame, so the {baseline.kind} rule's world end points mean nothing in this cell. Fit "
        "it on reaches in the workcell's frame (python -m hrc_viz.data to-cell moves a lab's "
        "recordings at the cell's layout into it), or use its -start kind, which reads "
        "displacements"
    )


def file_slot_note(path, workcell, name: str | None = None) -> str:
    """A note where the model file at ``path`` (called ``name``) has classes not named after
    ``workcell``'s slots (:func:`~hrc_viz.workcell.slot_names_note`; "" if not, or where the
    file cannot be read: loading it says why).  Read without building the model."""
    try:
        ckpt = checkpoint.read(path)
    except checkpoint.CheckpointError:
        return ""
    return slot_names_note(ckpt.get("class_names", []), workcell.slot_names, name or str(path))


def file_start_note(path, rest_lookback: float, name: str | None = None) -> str:
    """A note where the model file at ``path`` (called ``name``, by default its path) learnt from
    reaches that began in mid-motion and the cell, with ``rest_lookback``
    (``onset.rest_lookback``), hands it reaches from the rest
    (:func:`hrc_viz.data.trim.model_start_note`; "" if not, if its checkpoint does not say, or
    where the file cannot be read: loading it says why).  Read without building the model."""
    try:
        ckpt = checkpoint.read(path)
    except checkpoint.CheckpointError:
        return ""
    return model_start_note(trained_start(ckpt), name or str(path), rest_lookback)


def frame_problem(normalizer, workcell) -> str:
    """Why a model's inputs do not fit ``workcell``'s frame ("" where they may).

    A network with world positions among its inputs (``world``, ``velocity``, ``both``,
    ``goals``, ``start-velocity-world``) learnt where the hand is in the frame its reaches were
    recorded in.  Trained on a lab's recordings in its own frame (a motion-capture origin a metre
    away, y up), it sees every hand in the cell far outside all it learnt, so what it names there
    rests on nothing it learnt.  The training reaches' mean position, stored with the model, tells: in the cell it
    lies between the start and the goal area (the shipped models' 0.05 m from their midpoint).
    Models on displacements alone (``start``, ``start-velocity``) cannot be checked so.
    """
    mean = normalizer.world_mean
    if mean is None or (found := frame_offset(mean, workcell)) is None:
        return ""
    where, off = found
    return (
        f"its training reaches lie around ({where}) m, {off:.2f} m from the workcell's middle "
        f"(between its start and goal areas; more than {FRAME_M:g} m): they were recorded in "
        f"another frame, so its {normalizer.mode} inputs mean nothing in this cell. Train it on "
        "reaches in the workcell's frame (python -m hrc_viz.perception track or capture), or on "
        "a lab's recordings at the cell's layout moved into it (python -m hrc_viz.data to-cell)"
    )
