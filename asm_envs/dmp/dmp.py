"""Position / sensor-trace DMP (any number of dimensions).

Transformation system (position analogue of eq. OriDMPTransformationSystem)::

    tau^2 ddy = a (b (g - y) - tau dy) + f + C,     a = 25, b = a / 4
    tau dg    = a_g (G - g),                        a_g = a / 2

with the forcing term f of eq. DMPForcingTerm and the canonical system of
:mod:`asm_envs.dmp.canonical`.

Discretisation (the DMP *is* this discrete system; rollout and target
extraction use it identically, so extraction inverts a rollout exactly):

* the phase (p, u) is the exact closed form sampled at ``t_k = k dt``;
* the transformation system is explicit Euler,
  ``y_{k+1} = y_k + dt dy_k``, ``dy_{k+1} = dy_k + dt ddy_k``;
* the goal is explicit Euler too, which has the closed form
  ``g_k = G + (g_0 - G) (1 - a_g dt / tau)^k`` (state independent);
* targets use the matching forward differences
  ``dy_k = (y_{k+1} - y_k)/dt``, ``ddy_k = (dy_{k+1} - dy_k)/dt``; the last
  samples, which have no future neighbour, repeat the last acceleration.

Goal-evolution initialisation (Nemec & Ude 2012, as the paper adopts): ``g_0``
is chosen so that the transformation system reproduces the initial
acceleration with ``f = 0`` (``u_0 = 0``)::

    g_0 = y_0 + (tau^2 ddy_0 + a tau dy_0) / (a b)

which is ``g_0 = y_0`` for a start at rest and gives continuity of position,
velocity and acceleration when primitives are chained. ``g`` then converges to
``G`` and, since f and C vanish with u, so does ``y``.

Without a state-dependent coupling callable the rollout is a linear
recurrence and is evaluated with :func:`scipy.signal.lfilter` (C loop), with
the whole forcing trajectory precomputed by one basis-matrix product. With one,
each step is :func:`asm_envs.dmp._accel.pos_step_py`, the project's one definition
of the Euler step. What this DMP shares with the quaternion DMP (fitting, target
extraction, the rollout set-up) is in :mod:`asm_envs.dmp.base`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.signal import lfilter

from . import _accel
from ._validate import check_step, demo_list, finite_array, int_at_least
from .base import DMPBase, StateNames, ridge_solve
from .canonical import CanonicalSystem
from .goal import goal_trajectory, moving_goal_trajectory
from .records import DMPState, DMPTrajectory, Phase

# goal_trajectory, moving_goal_trajectory and ridge_solve are re-exported: they were
# defined here before the goal system and the shared base got their own modules.
__all__ = ["DMP", "DMPTrajectory", "DMPState", "Phase", "euler_derivatives",
           "goal_trajectory", "moving_goal_trajectory", "ridge_solve"]


def euler_derivatives(y: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and acceleration consistent with the explicit-Euler rollout.

    ``dy_k = (y_{k+1} - y_k)/dt`` and ``ddy_k = (dy_{k+1} - dy_k)/dt`` where
    defined; the acceleration of the last two samples repeats
    ``ddy_{T-3}`` and the last velocity follows from it, so the returned
    triplet satisfies the Euler recurrences at every sample.

    Parameters
    ----------
    y : ndarray, shape (T, ...)
        Samples, T >= 3, time on axis 0.
    dt : float
        Sample period, s.
    """
    v = np.empty_like(y)
    a = np.empty_like(y)
    v[:-1] = np.diff(y, axis=0) / dt
    a[:-2] = np.diff(v[:-1], axis=0) / dt
    a[-2:] = a[-3]
    v[-1] = v[-2] + dt * a[-2]
    return v, a


class DMP(DMPBase):
    """Discrete DMP for positions or sensor traces (any dimension D).

    Parameters
    ----------
    n_dims : int, default 3
        Number of dimensions D.
    n_basis : int, default 25
        Number of basis functions N (>= 2).
    alpha : float, default 25
        Gain a of the transformation system.
    beta : float or None, default None
        Gain b; ``None`` means ``alpha / 4`` (critical damping).
    alpha_g : float or None, default None
        Goal-evolution gain a_g; ``None`` means ``alpha / 2``.
    alpha_u : float, default 25
        Canonical-system gain a_u.
    width_scale : float, default 0.55
        Basis width relative to the centre spacing.
    ridge : float, default 1e-10
        Ridge regularisation of the weight regression, relative to the mean
        diagonal of the normal matrix (keeps near-empty basis columns finite).
    canonical : CanonicalSystem or None
        Share an existing canonical system (e.g. with a QuaternionDMP or a
        PMNN); overrides ``n_basis``, ``alpha_u``, ``width_scale``.

    Attributes
    ----------
    weights : ndarray, shape (N, D)
        Forcing-term weights w_i (eq. DMPForcingTerm).
    y0, goal : ndarray, shape (D,)
        Default start and steady-state goal G (means over the fitted demos).
    tau, dt : float
        Default time constant (mean demo duration, s) and sample period (s).
    """

    seq_name = "y"
    state_names = StateNames("y0", "dy0", "ddy0", "g0")

    def __init__(self, n_dims: int = 3, *, n_basis: int = 25, alpha: float = 25.0,
                 beta: float | None = None, alpha_g: float | None = None,
                 alpha_u: float = 25.0, width_scale: float = 0.55, ridge: float = 1e-10,
                 canonical: CanonicalSystem | None = None) -> None:
        self.n_dims = int_at_least("n_dims", n_dims, 1)
        super().__init__(n_basis=n_basis, alpha=alpha, beta=beta, alpha_g=alpha_g,
                         alpha_u=alpha_u, width_scale=width_scale, ridge=ridge,
                         canonical=canonical)
        self.y0 = np.zeros(self.n_dims)
        self.goal = np.zeros(self.n_dims)

    # ------------------------------------------------------------ helpers
    @property
    def start(self) -> np.ndarray:
        """Default start ``y0``."""
        return self.y0

    def initial_goal(self, y0: np.ndarray, tau: float, dy0: np.ndarray | None = None,
                     ddy0: np.ndarray | None = None) -> np.ndarray:
        """Goal-evolution start g_0 (Nemec & Ude): reproduces the initial acceleration."""
        g0 = np.array(y0, dtype=np.float64)
        if dy0 is not None:
            g0 = g0 + np.asarray(dy0) * (tau / self.beta)
        if ddy0 is not None:
            g0 = g0 + np.asarray(ddy0) * (tau * tau / (self.alpha * self.beta))
        return g0

    def _residual(self, y: np.ndarray, dt: float, tau: float, goal: np.ndarray | None,
                  g0: np.ndarray | None, dy: np.ndarray | None, ddy: np.ndarray | None
                  ) -> np.ndarray:
        """``tau^2 ddy - a (b (g - y) - tau dy)`` along a trajectory: f + C."""
        check_step(dt, tau, self.alpha, self.alpha_g)
        if dy is None or ddy is None:
            v, a = euler_derivatives(y, dt)
            dy = v if dy is None else finite_array("dy", dy, shape=y.shape)
            ddy = a if ddy is None else finite_array("ddy", ddy, shape=y.shape)
        else:
            dy = finite_array("dy", dy, shape=y.shape)
            ddy = finite_array("ddy", ddy, shape=y.shape)
        goal = y[-1] if goal is None else finite_array("goal", goal, shape=(y.shape[1],))
        if g0 is None:
            g0 = self.initial_goal(y[0], tau, dy[0], ddy[0])
        else:
            g0 = finite_array("g0", g0, shape=(y.shape[1],))
        g = goal_trajectory(g0, goal, y.shape[0], dt, tau, self.alpha_g)
        return tau * tau * ddy - self.alpha * (self.beta * (g - y) - tau * dy)

    def _check_seq(self, name: str, y: Any) -> np.ndarray:
        y = finite_array(name, y)
        if y.ndim == 1 and self.n_dims == 1:
            y = y[:, None]
        if y.ndim != 2 or y.shape[1] != self.n_dims:
            raise ValueError(f"{name} must have shape (T, {self.n_dims}), got {y.shape}")
        if y.shape[0] < 3:
            raise ValueError(f"{name} must have at least 3 samples, got {y.shape[0]}")
        return y

    def _check_point(self, name: str, x: Any) -> np.ndarray:
        return finite_array(name, x, shape=(self.n_dims,))

    def _check_goal(self, goal: Any, n_steps: int) -> np.ndarray:
        D = self.n_dims
        goal = self.goal if goal is None else finite_array("goal", goal)
        if goal.shape not in ((D,), (n_steps, D)):
            raise ValueError(f"goal must have shape ({D},) or ({n_steps}, {D}), got {goal.shape}")
        return goal

    def _demos(self, demos: Any) -> list[np.ndarray]:
        return demo_list("demos", demos, width=self.n_dims)

    def _set_endpoints(self, demos: list[np.ndarray]) -> None:
        self.y0 = np.mean([y[0] for y in demos], axis=0)
        self.goal = np.mean([y[-1] for y in demos], axis=0)

    # ------------------------------------------------------------ learning
    def forcing_target(self, y: np.ndarray, dt: float, *, tau: float | None = None,
                       goal: np.ndarray | None = None, g0: np.ndarray | None = None
                       ) -> np.ndarray:
        """Forcing-term target along a nominal demo, shape (T, D).

        ``f_target = tau^2 ddy - a (b (g - y) - tau dy)`` (position analogue of
        eq. OriDMPForcingTermExtraction), with Euler-consistent differences.

        Parameters
        ----------
        y : (T, D) demo, units of y. dt : sample period, s.
        tau : duration, s; default ``(T - 1) dt``. goal : G; default ``y[-1]``.
        g0 : initial evolving goal; default from the Nemec & Ude rule.
        """
        return self._forcing_target(y, dt, tau, goal, g0)

    def coupling_target(self, y: np.ndarray, dt: float, *, tau: float | None = None,
                        goal: np.ndarray | None = None, g0: np.ndarray | None = None,
                        dy: np.ndarray | None = None, ddy: np.ndarray | None = None
                        ) -> np.ndarray:
        """Coupling-term target along a (corrected) demo, shape (T, D).

        ``C_target = -a (b (g - y) - tau dy) + tau^2 ddy - f`` (position
        analogue of eq. OriDMPCouplingTermExtraction). Defaults: ``tau`` and
        ``goal`` are the DMP's (the plan that was being corrected), g_0 by the
        Nemec & Ude rule from the demo's first samples, ``dy``/``ddy`` by
        Euler-consistent differences (pass them to use measured derivatives).
        """
        return self._coupling_target(y, dt, tau, goal, g0, dy, ddy)

    # ------------------------------------------------------------ rollout
    def rollout(self, n_steps: int | None = None, dt: float | None = None, *,
                y0: np.ndarray | None = None, goal: np.ndarray | None = None,
                tau: float | None = None, dy0: np.ndarray | None = None,
                ddy0: np.ndarray | None = None, g0: np.ndarray | None = None,
                coupling: np.ndarray | Callable[[DMPState, Phase], np.ndarray] | None = None
                ) -> DMPTrajectory:
        """Integrate the DMP on ``t_k = k dt``, k = 0..n_steps-1.

        Parameters
        ----------
        n_steps : int, default ``round(tau / dt) + 1``
        dt : float, default the demo sample period, s
        y0, goal, tau : start, steady-state goal G and time constant (s);
            default the fitted ones. ``goal`` may also be an array
            (n_steps, D): a steady-state goal that moves during the rollout
            (the evolving goal g follows it smoothly, eq. goal evolution).
        dy0, ddy0 : initial velocity / acceleration (default 0). ``ddy0`` only
            sets g_0 (Nemec & Ude); the rollout's own first acceleration is
            ``ddy0 + C_0 / tau^2``.
        g0 : explicit initial evolving goal (overrides the rule).
        coupling : None, array (n_steps, D), or callable ``C = coupling(state,
            phase)`` with :class:`DMPState` (y, dy, g at step k) and
            :class:`Phase` (k, p_k, u_k), returning (D,). Called once per step.

        Returns
        -------
        DMPTrajectory
        """
        s = self._setup(n_steps, dt, tau, y0, goal, dy0, ddy0, g0)
        n, dt, tau, f = s.n_steps, s.dt, s.tau, s.f
        if s.goal.ndim == 2:
            g = moving_goal_trajectory(s.goal0, s.goal, dt, tau, self.alpha_g)
        else:
            g = goal_trajectory(s.goal0, s.goal, n, dt, tau, self.alpha_g)
        if callable(coupling):
            y, v, acc, C = self._rollout_loop(s.start, s.velocity, g, f, s.p, s.u, dt, tau,
                                              coupling)
            return DMPTrajectory(t=s.t, y=y, dy=v, ddy=acc, g=g, p=s.p, u=s.u, f=f, C=C)
        a, b = self.alpha, self.beta
        C = np.zeros((n, self.n_dims)) if coupling is None else finite_array(
            "coupling", coupling, shape=(n, self.n_dims))
        y = self._rollout_linear(s.start, s.velocity, g, f + C, dt, tau)
        v = np.empty_like(y)
        v[:-1] = np.diff(y, axis=0) / dt
        # The whole trajectory at once (the linear filter has no per-step acceleration);
        # kept in this form, not pos_step's, because the skill's plan chains primitives
        # through ddy[-1] and its numbers must not move.
        acc = (a * (b * (g - y) - tau * v) + f + C) / (tau * tau)
        # The last velocity has no future sample; it follows from the
        # Euler step out of sample T-2.
        v[-1] = v[-2] + dt * acc[-2]
        acc[-1] = (a * (b * (g[-1] - y[-1]) - tau * v[-1]) + f[-1] + C[-1]) / (tau * tau)
        return DMPTrajectory(t=s.t, y=y, dy=v, ddy=acc, g=g, p=s.p, u=s.u, f=f, C=C)

    def _rollout_linear(self, y0: np.ndarray, v0: np.ndarray, g: np.ndarray,
                        F: np.ndarray, dt: float, tau: float) -> np.ndarray:
        """Positions of the Euler recurrence for a known input, via lfilter.

        Eliminating dy from the Euler steps gives
        ``y_{k+2} = (2 - k) y_{k+1} - (1 - k + d a b) y_k + d (a b g_k + F_k)``
        with ``k = a dt / tau`` and ``d = dt^2 / tau^2``, an IIR filter whose
        initial conditions are y_0 and y_1 = y_0 + dt dy_0.
        """
        a, b = self.alpha, self.beta
        n = g.shape[0]
        kap = a * dt / tau
        d = (dt / tau) ** 2
        c1 = 2.0 - kap
        c2 = 1.0 - kap + d * a * b
        y1 = y0 + dt * v0
        y = np.empty((n, y0.shape[0]))
        y[0] = y0
        y[1] = y1
        if n > 2:
            x = d * (a * b * g[:-2] + F[:-2])
            # Direct-form-II-transposed state holding the two past outputs.
            zi = np.stack([c1 * y1 - c2 * y0, -c2 * y1])
            y[2:], _ = lfilter([1.0], [1.0, -c1, c2], x, axis=0, zi=zi)
        return y

    def _rollout_loop(self, y0: np.ndarray, v0: np.ndarray, g: np.ndarray, f: np.ndarray,
                      p: np.ndarray, u: np.ndarray, dt: float, tau: float,
                      coupling: Callable[[DMPState, Phase], np.ndarray]
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Time-stepped Euler rollout for a state-dependent coupling callable.

        Each step is :func:`asm_envs.dmp._accel.pos_step_py` on (D,) arrays. Returns
        ``y, dy, ddy, C``, each (T, D).
        """
        n, D = g.shape
        y = np.empty((n, D))
        v = np.empty((n, D))
        acc = np.empty((n, D))
        C = np.empty((n, D))
        kab, kat, it2 = _accel.pos_gains_py(self.alpha, self.beta, tau)
        yk, vk = y0.copy(), v0.copy()
        for k in range(n):
            y[k], v[k] = yk, vk
            ck = np.asarray(coupling(DMPState(yk.copy(), vk.copy(), g[k]),
                                     Phase(k, float(p[k]), float(u[k]))), dtype=np.float64)
            if ck.shape != (D,) or not np.all(np.isfinite(ck)):
                raise ValueError(f"coupling must return a finite array of shape ({D},), got "
                                 f"{ck!r} at step {k}")
            C[k] = ck
            yk, vk, acc[k] = _accel.pos_step_py(yk, vk, g[k], f[k] + ck, kab, kat, it2, dt)
        return y, v, acc, C

    def __repr__(self) -> str:
        return (f"DMP(n_dims={self.n_dims}, n_basis={self.cs.n_basis}, alpha={self.alpha}, "
                f"beta={self.beta}, alpha_g={self.alpha_g}, fitted={self.fitted})")
