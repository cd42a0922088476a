"""Online adaptation to the worker at hand (beyond the paper): the output layer (and the end-point
prior's end points) learns from each finished reach.

At the end of a reach the supervisor knows which slot the hand went to, so
the reach is a labelled example of this person.  A streaming LSTM's output
is ``softmax(z W + b)`` with ``z`` the head input at each sample
(``hrc_viz.intent.streaming``).  :class:`HeadAdapter` keeps the reach's ``z``
rows and, given its slot, takes ``steps`` preconditioned gradient steps on

    mean_n w_n CE(softmax(z_n W + b), slot) + (l2 / 2) ||[W; b] - [W_0; b_0]||^2

(``w_n`` the training loss's prefix weights ``gamma_n``, normalised; ``W_0``
the trained layer; a model with the end-point prior adds the prior's logits
of each sample to ``z_n W + b``, as a fixed offset).  The preconditioner is
recursive least squares':
``A = l2 I + sum over the reaches so far of sum_n w_n z_n z_n^T`` (``z`` with
a 1 appended for ``b``), and a step is ``lr A^-1 gradient``.  Plain gradient
steps failed here: the head inputs of all slots share a large common part,
so each reach's step pushed every prediction towards that reach's slot; ``A``
shrinks steps along what past reaches already showed and lets the directions
that tell slots apart move, and it grows with every reach, so later reaches
change the layer less, as recursive least squares does.  Only the last layer
changes; the features stay the trained network's.

With the end-point prior and ``prior_end_points`` (the default), the prior's class end
points adapt first, as the end-point rule's do (:class:`EndPointAdapter`): the reach's
slot's end point moves towards where this reach ended, and the layer then learns on the
adapted prior's logits of the reach, the offsets it will predict with next.

A fitted rule (``--arch end-point`` and the others) adapts too: :class:`RuleAdapter` keeps
the worker's finished reaches and gives the rule they make
(:func:`hrc_viz.intent.baselines.adapted`): each slot's end point moves from the trained one
towards the mean of where this person's reaches of it ended, the trained one worth
``rule_prior`` reaches.
"""

from __future__ import annotations

import numpy as np

from hrc_viz.config import AdaptConfig
from hrc_viz.intent import baselines
from hrc_viz.intent.inputs import gamma


class HeadAdapter:
    """The output layer ``(W, b)`` and its adaptation; ``restore()`` returns to the trained one."""

    def __init__(self, w: np.ndarray, b: np.ndarray, cfg: AdaptConfig, alpha: float = 5.0):
        self.w0, self.b0 = np.array(w, np.float64), np.array(b, np.float64)
        self.cfg = cfg
        self.alpha = alpha
        self.restore()

    def restore(self) -> None:
        self.w, self.b = self.w0.copy(), self.b0.copy()
        self.a = self.cfg.l2 * np.eye(len(self.w0) + 1)
        self.reaches = 0

    def logits(self, z: np.ndarray) -> np.ndarray:
        return z @ self.w + self.b

    def learn(self, z: np.ndarray, label: int, offset: np.ndarray | None = None) -> float:
        """Adapt on one reach's head inputs ``z`` (n, d), a row per prefix from its first sample,
        whose slot was ``label``; returns its loss before.

        ``offset`` (n, m): logits added to the layer's at each sample (the end-point prior's), fixed.
        (Switched on mid-reach, the streaming LSTM replays the prefixes before: it gives them all.)"""
        z = np.asarray(z, np.float64)
        if len(z) == 0:
            return float("nan")
        offset = np.zeros((len(z), self.w.shape[1])) if offset is None else np.asarray(offset)
        if offset.shape != (len(z), self.w.shape[1]):
            raise ValueError(
                f"offset must have shape {(len(z), self.w.shape[1])}, got {offset.shape}"
            )
        weights = gamma(len(z), self.alpha)
        weights = weights / weights.sum()
        z1 = np.concatenate([z, np.ones((len(z), 1))], axis=1)
        self.a += (z1 * weights[:, None]).T @ z1
        factor = np.linalg.cholesky(self.a)
        target = np.zeros(self.w.shape[1])
        target[label] = 1.0
        first = None
        for _ in range(self.cfg.steps):
            logits = self.logits(z) + offset
            logits -= logits.max(axis=1, keepdims=True)
            p = np.exp(logits)
            p /= p.sum(axis=1, keepdims=True)
            if first is None:
                first = float(-(weights * np.log(p[:, label] + 1e-12)).sum())
            theta = np.concatenate([self.w, self.b[None]])
            prior = np.concatenate([self.w0, self.b0[None]])
            grad = z1.T @ ((p - target) * weights[:, None]) + self.cfg.l2 * (theta - prior)
            step = np.linalg.solve(factor.T, np.linalg.solve(factor, grad))  # A^-1 grad
            theta = theta - self.cfg.lr * step
            self.w, self.b = theta[:-1], theta[-1]
        self.reaches += 1
        return first


class EndPointAdapter:
    """The end-point prior's class end points adapting to the worker, as a rule's do
    (:func:`~hrc_viz.intent.baselines.shrunk_ends`, the trained ones worth ``prior`` reaches)."""

    def __init__(self, trained: np.ndarray, prior: float) -> None:
        self.trained, self.prior = np.array(trained, dtype=float), float(prior)
        self._ends: list[np.ndarray] = []
        self._labels: list[int] = []

    def learn(self, end: np.ndarray, label: int) -> np.ndarray:
        """Add where one finished reach that went to ``label`` ended; the end points ``(m, 3)`` now."""
        end = np.asarray(end, dtype=float).reshape(3)
        if not np.isfinite(end).all():
            raise ValueError(f"a reach's end must be finite, got {end}")
        self._ends.append(end)
        self._labels.append(int(label))
        return baselines.shrunk_ends(self.trained, np.array(self._ends), self._labels, self.prior)


class RuleAdapter:
    """A fitted rule and the worker's reaches it has learnt from (``reaches``: how many)."""

    def __init__(self, trained: baselines.Baseline, prior: float) -> None:
        self.trained, self.prior = trained, float(prior)
        self._reaches: list[np.ndarray] = []
        self._labels: list[int] = []

    @property
    def reaches(self) -> int:
        return len(self._labels)

    def learn(self, traj: np.ndarray, label: int) -> baselines.Baseline:
        """Add one finished reach ``(n, 3)`` that went to ``label``; the rule adapted on all so far."""
        rule = baselines.adapted(
            self.trained, [*self._reaches, traj], [*self._labels, label], self.prior
        )  # refuses a reach with no valid sample or a label outside the classes, keeping neither
        self._reaches.append(np.asarray(traj, dtype=float))
        self._labels.append(int(label))
        self._rule = rule
        return rule

    def rule(self) -> baselines.Baseline:
        """The rule adapted on every reach so far (the trained one before any)."""
        return self._rule if self._labels else self.trained
