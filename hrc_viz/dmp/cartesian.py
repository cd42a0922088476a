"""Third-order Cartesian DMP: position (eqs. 2-6) and unit-quaternion orientation (eqs. 7-9).

Equations, with ``tau~ = tau / k_tau`` the temporally scaled tau (section 3.4)::

    tau~ v'   = K_p (r - y) - D_p v - x K_p (r - y0) + K_p f_p(x)        (2)
    tau~ y'   = v                                                         (3)
    tau~ r'   = H_p (g - r)                                               (4)
    tau~ x'   = -alpha_x x                                                (5)
    tau~ eta' = K_o 2 log(o * q_bar) - D_o eta + K_o f_o(x)               (7)
    tau~ q'   = 1/2 eta * q                                               (8)
    tau~ w_o  = H_o 2 log(g_o * o_bar),   o' = 1/2 w_o * o                (9)

with ``D = 2 sqrt(K)`` and ``H = sqrt(K)`` (critical damping), ``r(0) = g``,
``o(0) = g_o``, ``v(0) = eta(0) = 0``, ``x(0) = 1``.

Integration (:meth:`CartesianDMP.step`): explicit Euler for ``y, v, q, eta``
(``q`` through the exponential map, so it stays a unit quaternion), the exact
exponential solution for the linear filters ``r``, ``o`` and ``x``.  Because
``y`` advances with the *old* ``v``, the finite-difference acceleration of
the discrete trajectory is exactly eq. 2's ``v'/tau~`` of the previous step;
this is what makes the discrete switch of ``hrc_viz.dmp.switching`` exact.

Temporal scaling: ``step(..., tau_scale=k)`` integrates with ``tau~ = tau/k``;
that is the same as a step of ``k dt`` at nominal speed, so the path's geometry
is kept and the velocity ``dy/dt = k v / tau`` changes only as fast as ``k``
does.  ``k -> epsilon`` freezes the motion; raising ``k`` again resumes it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from hrc_viz import quaternion as quat
from hrc_viz.config import DMPConfig, default_config
from hrc_viz.dmp.basis import basis_centres, forcing_features, phase


@dataclass(frozen=True, slots=True)
class DMPState:
    """Integration state of a Cartesian DMP.

    ``y`` (3,) position, m; ``v`` (3,) scaled velocity ``tau y'``, m; ``r`` (3,) goal
    filter, m; ``q`` (4,) orientation, wxyz; ``eta`` (3,) scaled angular velocity
    ``tau omega``, rad; ``o`` (4,) orientation goal filter, wxyz; ``x`` phase in (0, 1].
    ``y0`` (3,) is eq. 2's start position; it equals the DMP's ``y0_`` except after
    a very early switch (see ``hrc_viz.dmp.switching``).
    """

    y: np.ndarray
    v: np.ndarray
    r: np.ndarray
    q: np.ndarray
    eta: np.ndarray
    o: np.ndarray
    x: float
    y0: np.ndarray

    def is_finite(self) -> bool:
        """Whether every field is finite."""
        return all(np.all(np.isfinite(getattr(self, f.name))) for f in dataclasses.fields(self))


class CartesianDMP:
    """A third-order Cartesian DMP fitted from one demonstration.

    Learned attributes end in ``_``: ``tau_`` (s), ``y0_``, ``g_`` (3,) m,
    ``q0_``, ``go_`` (4,) wxyz, ``weights_`` (M, 6) (position then orientation).
    """

    def __init__(
        self,
        tau: float,
        y0: np.ndarray,
        g: np.ndarray,
        q0: np.ndarray,
        go: np.ndarray,
        weights: np.ndarray,
        params: DMPConfig,
    ) -> None:
        if not (math.isfinite(tau) and tau > 0.0):
            raise ValueError(f"tau must be a positive finite duration in seconds, got {tau}")
        self.params = params
        self.tau_ = float(tau)
        self.y0_ = _vec3(y0, "y0")
        self.g_ = _vec3(g, "g")
        self.q0_ = quat.normalize(quat.check_unit(q0, "q0"))
        self.go_ = quat.normalize(quat.check_unit(go, "go"))
        self.weights_ = np.asarray(weights, dtype=float)
        if self.weights_.shape != (params.n_basis, 6) or not np.all(np.isfinite(self.weights_)):
            raise ValueError(
                f"weights must be finite with shape ({params.n_basis}, 6), got {self.weights_.shape}"
            )
        self.centres_, self.widths_ = basis_centres(
            params.n_basis, params.alpha_x, params.basis_width
        )
        self.K_p = params.K_p
        self.D_p = 2.0 * math.sqrt(params.K_p)
        self.H_p = math.sqrt(params.K_p)
        self.K_o = params.K_o
        self.D_o = 2.0 * math.sqrt(params.K_o)
        self.H_o = math.sqrt(params.K_o)

    # ------------------------------------------------------------------ fitting

    @classmethod
    def fit(
        cls,
        times: np.ndarray,
        positions: np.ndarray,
        quaternions: np.ndarray,
        config: DMPConfig | None = None,
        **params: float,
    ) -> CartesianDMP:
        """Fit the weights from one demonstration by least squares.

        Parameters
        ----------
        times : array, shape (n,), seconds, strictly increasing; ``tau`` is their span.
        positions : array, shape (n, 3), metres.
        quaternions : array, shape (n, 4), wxyz unit quaternions; sign flips
            (``q`` vs ``-q``) between samples are removed before differentiation.
        config : DMP parameters (the shipped ``config.yaml``'s ``dmp`` section by default);
            keyword ``params`` override single fields (``K_p=200.0``).

        The goal filter: eq. 4 starts at ``r(0) = g`` (the paper's initial value),
        so during the demonstration ``r(t) = g`` exactly (likewise ``o(t) = g_o``),
        and the target forcing terms solve eqs. 2 and 7 with that ``r(t)``:
        ``f_p = (tau^2 y'' + D tau y')/K - (g - y) + x (g - y0)`` and
        ``f_o = (tau^2 omega' + D tau omega)/K - 2 log(g_o * q_bar)``.
        Derivatives are second-order finite differences of the samples; the
        demonstration should start and end at rest.
        """
        cfg = dataclasses.replace(config or default_config().dmp, **params)
        t, y, q = _check_demo(times, positions, quaternions)
        t = t - t[0]
        tau = float(t[-1])
        dy = np.gradient(y, t, axis=0, edge_order=2)
        ddy = np.gradient(dy, t, axis=0, edge_order=2)
        dq = np.gradient(q, t, axis=0, edge_order=2)
        omega = 2.0 * quat.multiply(dq, quat.conjugate(q))[:, 1:]
        domega = np.gradient(omega, t, axis=0, edge_order=2)

        y0, g, go = y[0], y[-1], q[-1]
        K_p, K_o = cfg.K_p, cfg.K_o
        D_p, D_o = 2.0 * math.sqrt(K_p), 2.0 * math.sqrt(K_o)
        x = phase(t, tau, cfg.alpha_x)
        f_p = (tau**2 * ddy + D_p * tau * dy) / K_p - (g - y) + x[:, None] * (g - y0)
        f_o = (tau**2 * domega + D_o * tau * omega) / K_o - quat.rotation_vector(go, q)

        centres, widths = basis_centres(cfg.n_basis, cfg.alpha_x, cfg.basis_width)
        features = forcing_features(x, centres, widths)  # (n, M)
        targets = np.concatenate([f_p, f_o], axis=1)  # (n, 6)
        gram = features.T @ features + cfg.ridge * np.eye(cfg.n_basis)
        weights = np.linalg.solve(gram, features.T @ targets)  # (M, 6)
        return cls(tau, y0, g, q[0], go, weights, cfg)

    # ------------------------------------------------------------------ integration

    def initial_state(self) -> DMPState:
        """The start of the motion: ``y = y0, v = 0, r = g, q = q0, eta = 0, o = g_o, x = 1``."""
        return DMPState(
            y=self.y0_.copy(),
            v=np.zeros(3),
            r=self.g_.copy(),
            q=self.q0_.copy(),
            eta=np.zeros(3),
            o=self.go_.copy(),
            x=1.0,
            y0=self.y0_.copy(),
        )

    def forcing(self, x: float) -> tuple[np.ndarray, np.ndarray]:
        """Forcing terms ``(f_p, f_o)`` (eq. 6) at phase ``x``, each (3,)."""
        psi = np.exp(-self.widths_ * (x - self.centres_) ** 2)
        f = (x / max(psi.sum(), 1e-300)) * (psi @ self.weights_)
        return f[:3], f[3:]

    def accelerations(self, state: DMPState) -> tuple[np.ndarray, np.ndarray]:
        """Right-hand sides ``(tau v', tau eta')`` of eqs. 2 and 7 at ``state`` (independent of tau)."""
        f_p, f_o = self.forcing(state.x)
        acc_p = (
            self.K_p * (state.r - state.y)
            - self.D_p * state.v
            - state.x * self.K_p * (state.r - state.y0)
            + self.K_p * f_p
        )
        acc_o = (
            self.K_o * quat.rotation_vector(state.o, state.q)
            - self.D_o * state.eta
            + self.K_o * f_o
        )
        return acc_p, acc_o

    def step(self, state: DMPState, dt: float, tau_scale: float = 1.0) -> DMPState:
        """Advance ``state`` by ``dt`` seconds with ``tau~ = tau / tau_scale``.

        ``tau_scale`` is ``k_tau`` of section 3.4, in (0, 1] in normal use: 1 is
        the taught speed, values towards 0 slow the motion down to a stop.
        """
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"dt must be a positive finite time step in seconds, got {dt}")
        if not (tau_scale > 0.0 and math.isfinite(tau_scale)):
            raise ValueError(f"tau_scale (k_tau) must be positive and finite, got {tau_scale}")
        tau = self.tau_ / tau_scale
        acc_p, acc_o = self.accelerations(state)
        h = dt / tau
        return DMPState(
            y=state.y + h * state.v,
            v=state.v + h * acc_p,
            r=self.g_ + (state.r - self.g_) * math.exp(-self.H_p * h),
            q=quat.normalize(quat.multiply(quat.exp((0.5 * h) * state.eta), state.q)),
            eta=state.eta + h * acc_o,
            o=quat.multiply(
                quat.exp(
                    (1.0 - math.exp(-self.H_o * h))
                    * quat.log(quat.multiply(self.go_, quat.conjugate(state.o)))
                ),
                state.o,
            ),
            x=state.x * math.exp(-self.params.alpha_x * h),
            y0=state.y0,
        )

    def advance(
        self, state: DMPState, dt: float, n_steps: int, tau_scale: float = 1.0
    ) -> tuple[DMPState, np.ndarray, np.ndarray]:
        """``n_steps`` calls of :meth:`step` with one ``dt`` and ``tau_scale``, in one go.

        Returns the final state and the positions ``(n_steps, 3)`` m and
        orientations ``(n_steps, 4)`` wxyz after each step.  The same
        equations as ``step`` (tested equal within 1e-12), arranged for speed:
        the phase, the goal filters ``r`` and ``o`` (each step moves a fixed
        share of the remaining way, so ``r_i = g + (r_0 - g) e^{-H h i}`` and
        ``o_i = exp((1 - e^{-H h i}) log(g_o o_bar_0)) o_0`` along one
        geodesic) and the forcing terms of all steps are computed with numpy
        up front; the coupled ``y, v, q, eta`` recurrence runs on floats.
        The supervisor calls this once per hand sample (``k_tau`` is constant
        between hand samples).
        """
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"dt must be a positive finite time step in seconds, got {dt}")
        if not (tau_scale > 0.0 and math.isfinite(tau_scale)):
            raise ValueError(f"tau_scale (k_tau) must be positive and finite, got {tau_scale}")
        if n_steps < 1:
            raise ValueError(f"n_steps must be >= 1, got {n_steps}")
        h = dt / (self.tau_ / tau_scale)
        i = np.arange(n_steps + 1, dtype=float)
        x = state.x * np.exp(-self.params.alpha_x * h * i)
        forcing = forcing_features(x[:-1], self.centres_, self.widths_) @ self.weights_
        r = self.g_ + (state.r - self.g_) * np.exp(-self.H_p * h * i)[:, None]
        turn = quat.log(quat.multiply(self.go_, quat.conjugate(state.o)))
        o = quat.multiply(quat.exp((1.0 - np.exp(-self.H_o * h * i))[:, None] * turn), state.o)

        K_p, D_p, K_o, D_o = self.K_p, self.D_p, self.K_o, self.D_o
        y1, y2, y3 = state.y.tolist()
        v1, v2, v3 = state.v.tolist()
        e1, e2, e3 = state.eta.tolist()
        q = tuple(state.q.tolist())
        b1, b2, b3 = state.y0.tolist()
        ys, qs = np.empty((n_steps, 3)), np.empty((n_steps, 4))
        mul, log, exp, sqrt = quat.mul_floats, quat.log_floats, quat.exp_floats, math.sqrt
        rows = zip(x[:-1].tolist(), forcing.tolist(), r[:-1].tolist(), o[:-1].tolist())
        for k, (xk, (f1, f2, f3, f4, f5, f6), (r1, r2, r3), ok) in enumerate(rows):
            # eq. 2 (tau~ v') and eq. 7 (tau~ eta') at the old state, then explicit Euler as in step()
            a1 = K_p * (r1 - y1) - D_p * v1 - xk * K_p * (r1 - b1) + K_p * f1
            a2 = K_p * (r2 - y2) - D_p * v2 - xk * K_p * (r2 - b2) + K_p * f2
            a3 = K_p * (r3 - y3) - D_p * v3 - xk * K_p * (r3 - b3) + K_p * f3
            w1, w2, w3 = log(mul(ok, (q[0], -q[1], -q[2], -q[3])))  # log(o * q_bar)
            y1, y2, y3 = y1 + h * v1, y2 + h * v2, y3 + h * v3
            v1, v2, v3 = v1 + h * a1, v2 + h * a2, v3 + h * a3
            q = mul(exp((0.5 * h * e1, 0.5 * h * e2, 0.5 * h * e3)), q)
            n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
            q = (q[0] / n, q[1] / n, q[2] / n, q[3] / n)
            e1 += h * (K_o * 2.0 * w1 - D_o * e1 + K_o * f4)
            e2 += h * (K_o * 2.0 * w2 - D_o * e2 + K_o * f5)
            e3 += h * (K_o * 2.0 * w3 - D_o * e3 + K_o * f6)
            ys[k] = (y1, y2, y3)
            qs[k] = q
        v, eta = (v1, v2, v3), (e1, e2, e3)
        final = DMPState(
            y=ys[-1].copy(),
            v=np.array(v),
            r=r[-1],
            q=qs[-1].copy(),
            eta=np.array(eta),
            o=o[-1],
            x=float(x[-1]),
            y0=state.y0,
        )
        return final, ys, qs

    def rollout(
        self, dt: float, duration: float | None = None, state: DMPState | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Integrate from ``state`` (the initial state by default) for ``duration`` s (``tau_`` by default).

        Returns ``t`` (n,) s, ``y`` (n, 3) m and ``q`` (n, 4) wxyz, samples ``0, dt, ..., duration``.
        """
        duration = self.tau_ if duration is None else float(duration)
        if not (duration >= 0.0 and math.isfinite(duration)):
            raise ValueError(f"duration must be a non-negative number of seconds, got {duration}")
        n = int(round(duration / dt)) + 1
        state = self.initial_state() if state is None else state
        ys, qs = np.empty((n, 3)), np.empty((n, 4))
        for i in range(n):
            ys[i], qs[i] = state.y, state.q
            state = self.step(state, dt)
        return np.arange(n) * dt, ys, qs


def _vec3(v: np.ndarray, name: str) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be a finite (3,) position in metres, got {v!r}")
    return v.copy()


def _check_demo(
    times: np.ndarray, positions: np.ndarray, quaternions: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.asarray(times, dtype=float)
    y = np.asarray(positions, dtype=float)
    q = np.asarray(quaternions, dtype=float)
    if t.ndim != 1 or t.size < 5:
        raise ValueError(f"a demonstration needs at least 5 samples; times has shape {t.shape}")
    if y.shape != (t.size, 3):
        raise ValueError(f"positions must have shape ({t.size}, 3) to match times, got {y.shape}")
    if q.shape != (t.size, 4):
        raise ValueError(
            f"quaternions must have shape ({t.size}, 4) (wxyz) to match times, got {q.shape}"
        )
    for name, a in (("times", t), ("positions", y), ("quaternions", q)):
        if not np.all(np.isfinite(a)):
            bad = int(np.flatnonzero(~np.all(np.isfinite(a.reshape(t.size, -1)), axis=1))[0])
            raise ValueError(f"{name} has NaN or inf at sample {bad}")
    if np.any(np.diff(t) <= 0.0):
        bad = int(np.flatnonzero(np.diff(t) <= 0.0)[0]) + 1
        raise ValueError(f"times must be strictly increasing; sample {bad} is not")
    # Recorded orientations are rarely exactly unit: accept small drift, refuse garbage.
    quat.check_unit(q, "quaternions", atol=1e-3)
    q = quat.make_continuous(quat.normalize(q))
    return t, y, q
