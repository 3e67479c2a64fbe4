"""What the position and the quaternion DMP share: gains, basis, fitting, targets, set-up.

:class:`~asm_envs.dmp.DMP` and :class:`~asm_envs.dmp.QuaternionDMP` differ in their
state (a point in R^D, or a unit quaternion with its angular velocity) and so in their
transformation system; everything around it is the same and lives here once:

* the gains ``a``, ``b = a / 4``, ``a_g = a / 2`` and the canonical system with its basis;
* the forcing term along a time grid (eq. DMPForcingTerm);
* fitting: one forcing target per demo, all regressed together by ridge least squares
  on the phase kernels (:meth:`DMPBase.fit`, :meth:`DMPBase.fit_weights`);
* target extraction: ``f_target`` (eq. OriDMPForcingTermExtraction and its position
  analogue) and ``C_target = f + C - f`` (eq. OriDMPCouplingTermExtraction);
* the rollout preamble: defaults, checks, initial goal (Nemec & Ude), phase and forcing;
* batched rollouts (:func:`asm_envs.dmp.batch.rollout_batch`).

A subclass supplies its state checks, its residual ``tau^2 ddy - a (b e - tau dy)`` and
its Nemec & Ude rule (the hooks below).
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from typing import Any, ClassVar, NamedTuple, TypeVar

import numpy as np

from . import batch
from ._validate import (
    check_step,
    finite_array,
    int_at_least,
    nonneg_float,
    per_demo_dt,
    positive_float,
)
from .canonical import CanonicalSystem
from .records import DMPTrajectory, QuaternionTrajectory

__all__ = ["DMPBase", "RolloutSetup", "StateNames", "ridge_solve"]

_D = TypeVar("_D", bound="DMPBase")


class StateNames(NamedTuple):
    """Argument names of a DMP's state, as its ``rollout`` and its error messages spell them."""

    start: str  # "y0" / "Q0"
    velocity: str  # "dy0" / "omega0"
    acceleration: str  # "ddy0" / "domega0"
    goal0: str  # "g0" / "Qg0": the initial evolving goal


class RolloutSetup(NamedTuple):
    """Checked arguments of a rollout, with its phase and forcing term.

    Attributes
    ----------
    n_steps : int
    dt, tau : float
        Step and time constant [s].
    start, goal, velocity, goal0 : ndarray
        Start state, steady-state goal, initial velocity and initial evolving goal.
    t, p, u : ndarray, shape (n_steps,)
        Time [s], phase and phase velocity.
    f : ndarray, shape (n_steps, n_dims)
        Forcing term.
    """

    n_steps: int
    dt: float
    tau: float
    start: np.ndarray
    goal: np.ndarray
    velocity: np.ndarray
    goal0: np.ndarray
    t: np.ndarray
    p: np.ndarray
    u: np.ndarray
    f: np.ndarray


class DMPBase(abc.ABC):
    """Base of the position / sensor and the quaternion DMP (see the module docstring).

    Parameters
    ----------
    n_basis : int
        Number of basis functions N (>= 2).
    alpha : float
        Gain a of the transformation system.
    beta : float or None
        Gain b; ``None`` means ``alpha / 4`` (critical damping).
    alpha_g : float or None
        Goal-evolution gain a_g; ``None`` means ``alpha / 2``.
    alpha_u : float
        Canonical-system gain a_u.
    width_scale : float
        Basis width relative to the centre spacing.
    ridge : float
        Ridge regularisation of the weight regression, relative to the mean diagonal of
        the normal matrix.
    canonical : CanonicalSystem or None
        Share an existing canonical system; overrides ``n_basis``, ``alpha_u``,
        ``width_scale``.

    Attributes
    ----------
    weights : ndarray, shape (N, n_dims)
        Forcing-term weights w_i (eq. DMPForcingTerm).
    goal : ndarray
        Default steady-state goal (mean over the fitted demos).
    tau, dt : float
        Default time constant (mean demo duration, s) and sample period (s).
    fitted : bool
    """

    #: Whether the state is a unit quaternion (the batched rollouts branch on it).
    is_quaternion: ClassVar[bool] = False
    #: Name of a demonstrated sequence in error messages ("y" / "Q").
    seq_name: ClassVar[str]
    state_names: ClassVar[StateNames]
    n_dims: int
    goal: np.ndarray

    def __init__(self, *, n_basis: int, alpha: float, beta: float | None,
                 alpha_g: float | None, alpha_u: float, width_scale: float, ridge: float,
                 canonical: CanonicalSystem | None) -> None:
        self.alpha = positive_float("alpha", alpha)
        self.beta = self.alpha / 4.0 if beta is None else positive_float("beta", beta)
        self.alpha_g = self.alpha / 2.0 if alpha_g is None else positive_float("alpha_g", alpha_g)
        self.ridge = nonneg_float("ridge", ridge)
        self.cs = canonical if canonical is not None else CanonicalSystem(
            n_basis=n_basis, alpha_u=alpha_u, width_scale=width_scale)
        self.weights = np.zeros((self.cs.n_basis, self.n_dims))
        self.tau = 1.0
        self.dt = 0.01
        self.fitted = False

    # ------------------------------------------------------------ subclass hooks
    @property
    @abc.abstractmethod
    def start(self) -> np.ndarray:
        """Default start state (``y0`` / ``Q0``)."""

    @abc.abstractmethod
    def initial_goal(self, x0: np.ndarray, tau: float, v0: np.ndarray | None = None,
                     a0: np.ndarray | None = None) -> np.ndarray:
        """Initial evolving goal by the Nemec & Ude rule (reproduces the start acceleration)."""

    @abc.abstractmethod
    def _residual(self, x: np.ndarray, dt: float, tau: float, goal: np.ndarray | None,
                  g0: np.ndarray | None, v: np.ndarray | None, a: np.ndarray | None
                  ) -> np.ndarray:
        """``tau^2 ddy - a (b e - tau dy)`` along a checked sequence: ``f + C``, (T, n_dims)."""

    @abc.abstractmethod
    def _check_seq(self, name: str, x: Any) -> np.ndarray:
        """A demonstrated sequence (T >= 3 samples) as a checked float64 array."""

    @abc.abstractmethod
    def _check_point(self, name: str, x: Any) -> np.ndarray:
        """One state (a start or an initial goal) as a checked float64 array."""

    @abc.abstractmethod
    def _check_goal(self, goal: Any, n_steps: int) -> np.ndarray:
        """The steady-state goal of a rollout (default: the fitted one), checked."""

    @abc.abstractmethod
    def _demos(self, demos: Any) -> list[np.ndarray]:
        """The demos of :meth:`fit` as a list of checked sequences."""

    @abc.abstractmethod
    def _set_endpoints(self, demos: list[np.ndarray]) -> None:
        """Set the default start and goal from the fitted demos."""

    def check_rows(self, name: str, rows: np.ndarray) -> np.ndarray:
        """Starts or goals of a batched rollout, (B, D), as the state space needs them.

        Positions are used as given; :class:`~asm_envs.dmp.QuaternionDMP` normalises.
        """
        return rows

    # ------------------------------------------------------------ basis
    def forcing(self, n_steps: int, dt: float, tau: float | None = None) -> np.ndarray:
        """Forcing term f along ``t_k = k dt`` (eq. DMPForcingTerm), shape (T, n_dims)."""
        tau = self.tau if tau is None else positive_float("tau", tau)
        _, p, u = self.cs.rollout(n_steps, dt, tau)
        return self.cs.forcing(p, u, self.weights)

    # ------------------------------------------------------------ learning
    def fit_weights(self, targets: Sequence[np.ndarray], dt: float | Sequence[float]) -> None:
        """Fit the weights to given forcing targets, one per demo, by ridge least squares.

        Each target (T_j, n_dims) spans a demo of T_j samples at ``dt_j`` with
        ``tau = (T_j - 1) dt_j``; all are regressed together on the features
        ``psi_i / sum_j psi_j * u`` (eq. DMPForcingTerm). :meth:`fit` is this applied to
        the targets of :meth:`forcing_target`; pass other targets to fit with another
        initial evolving goal, say.

        Parameters
        ----------
        targets : sequence of ndarray, shape (T_j, n_dims)
        dt : float or sequence of floats
            Sample period(s) [s].
        """
        dts = per_demo_dt("dt", dt, len(targets))
        feats = []
        for target, h in zip(targets, dts, strict=True):
            n = target.shape[0]
            _, p, u = self.cs.rollout(n, h, (n - 1) * h)
            feats.append(self.cs.phase_kernels(p, u))
        self.weights = ridge_solve(np.concatenate(feats), np.concatenate(targets), self.ridge)

    def fit(self: _D, demos: np.ndarray | Sequence[np.ndarray],
            dt: float | Sequence[float]) -> _D:
        """Fit the weights to one or several demos (of possibly different durations).

        Each demo gets ``tau = (T - 1) dt``, its own start, its last sample as the goal
        G and g_0 by the Nemec & Ude rule; all forcing targets are regressed together
        (:meth:`fit_weights`). The defaults ``start``, ``goal``, ``tau`` and ``dt``
        become the demos' means (and the first dt).

        Parameters
        ----------
        demos : (T, D) array or sequence of (T_j, D) arrays
        dt : float or sequence of floats, sample period(s), s

        Returns
        -------
        self
        """
        seqs = self._demos(demos)
        dts = per_demo_dt("dt", dt, len(seqs))
        taus = [(x.shape[0] - 1) * h for x, h in zip(seqs, dts, strict=True)]
        self.fit_weights([self._residual(x, h, tau, None, None, None, None)
                          for x, h, tau in zip(seqs, dts, taus, strict=True)], dts)
        self._set_endpoints(seqs)
        self.tau = float(np.mean(taus))
        self.dt = float(dts[0])
        self.fitted = True
        return self

    def _forcing_target(self, x: Any, dt: float, tau: float | None, goal: Any,
                        g0: Any) -> np.ndarray:
        """``f_target`` along a nominal demo; ``tau`` defaults to its duration."""
        x = self._check_seq(self.seq_name, x)
        dt = positive_float("dt", dt)
        tau = (x.shape[0] - 1) * dt if tau is None else positive_float("tau", tau)
        return self._residual(x, dt, tau, goal, g0, None, None)

    def _coupling_target(self, x: Any, dt: float, tau: float | None, goal: Any, g0: Any,
                         v: Any, a: Any) -> np.ndarray:
        """``C_target = f + C - f`` along a corrected demo; ``tau``, ``goal`` default to the
        DMP's (the plan that was being corrected)."""
        x = self._check_seq(self.seq_name, x)
        dt = positive_float("dt", dt)
        tau = self.tau if tau is None else positive_float("tau", tau)
        goal = self.goal if goal is None else goal
        res = self._residual(x, dt, tau, goal, g0, v, a)
        return res - self.forcing(x.shape[0], dt, tau)

    # ------------------------------------------------------------ rollout
    def _setup(self, n_steps: int | None, dt: float | None, tau: float | None, start: Any,
               goal: Any, v0: Any, a0: Any, g0: Any) -> RolloutSetup:
        """Defaults and checks of a rollout, its initial goal, phase and forcing term."""
        names = self.state_names
        tau = self.tau if tau is None else positive_float("tau", tau)
        dt = self.dt if dt is None else positive_float("dt", dt)
        n = int(round(tau / dt)) + 1 if n_steps is None else int_at_least("n_steps", n_steps, 2)
        check_step(dt, tau, self.alpha, self.alpha_g)
        x0 = self.start if start is None else self._check_point(names.start, start)
        goal = self._check_goal(goal, n)
        v = (np.zeros(self.n_dims) if v0 is None
             else finite_array(names.velocity, v0, shape=(self.n_dims,)))
        a = None if a0 is None else finite_array(names.acceleration, a0, shape=(self.n_dims,))
        g = self.initial_goal(x0, tau, v, a) if g0 is None else self._check_point(names.goal0, g0)
        t, p, u = self.cs.rollout(n, dt, tau)
        f = self.cs.forcing(p, u, self.weights)
        return RolloutSetup(n, dt, tau, x0, goal, v, g, t, p, u, f)

    def rollout_batch(self, n_steps: int | None = None, dt: float | None = None, *,
                      starts: np.ndarray | None = None, goals: np.ndarray | None = None,
                      tau: np.ndarray | float | None = None, coupling: Any = None,
                      batch_size: int | None = None,
                      phase_forcing: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
                      ) -> DMPTrajectory | QuaternionTrajectory:
        """Batched rollout; see :func:`asm_envs.dmp.batch.rollout_batch`."""
        return batch.rollout_batch(self, n_steps, dt, starts=starts, goals=goals, tau=tau,
                                   coupling=coupling, batch_size=batch_size,
                                   phase_forcing=phase_forcing)


def ridge_solve(X: np.ndarray, Y: np.ndarray, ridge: float) -> np.ndarray:
    """Ridge least squares ``argmin |X W - Y|^2 + lam |W|^2`` via the normal equations.

    ``lam = ridge * mean(diag(X^T X))`` so the regulariser is scale free.
    """
    A = X.T @ X
    lam = ridge * float(np.mean(np.diag(A))) if A.size else 0.0
    A[np.diag_indices_from(A)] += lam
    return np.linalg.solve(A, X.T @ Y)
