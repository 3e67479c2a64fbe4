"""Quaternion DMP (eqs. OriDMPTransformationSystem, QuatIntegration, OriDMPGoalEvolSystem).

::

    tau^2 domega = a (b 2 log(Qg o Q^*) - tau omega) + f + C
    Q_{k+1}      = exp(omega_k dt / 2) o Q_k,   then renormalised
    omega_{k+1}  = omega_k + dt domega_k
    tau omega_g  = a_g 2 log(QG o Qg^*)

Discretisation mirrors :mod:`asm_envs.dmp.dmp`: exact phase samples,
explicit Euler for (Q, omega) exactly as eq. QuatIntegration, and target
extraction with the forward differences ``omega_k = 2 log(Q_{k+1} o Q_k^*)/dt``
and ``domega_k = (omega_{k+1} - omega_k)/dt`` that invert it. The discrete
goal system rotates Qg along the fixed geodesic to QG, so it has the closed
form ``Qg_k = exp(-e_k / 2) o QG`` with ``e_k = rho^k e_0``,
``rho = 1 - a_g dt / tau``, ``e_0 = 2 log(QG o Qg_0^*)``.

Goal initialisation (Nemec & Ude): ``2 log(Qg_0 o Q_0^*) = (tau^2 domega_0
+ a tau omega_0) / (a b)``, i.e. ``Qg_0 = Q_0`` for a start at rest.

Speed: the single rollout runs in plain Python complex arithmetic. A unit
quaternion ``w + x i + y j + z k`` is held as the complex pair
``(w + x i, y + z i)`` (Cayley-Dickson), for which
``(a1, b1) o (a2, b2) = (a1 a2 - b1 conj(b2), a1 b2 + b1 conj(a2))``: a
quaternion product costs 6 complex operations instead of 28 float ones.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from . import _accel
from ._validate import (
    check_step,
    demo_list,
    finite_array,
    int_at_least,
    nonneg_float,
    per_demo_dt,
    positive_float,
    unit_quaternions,
)
from .canonical import CanonicalSystem
from .dmp import Phase, ridge_solve
from .so3 import quat_conj, quat_exp, quat_fix_sign_flips, quat_log, quat_mul

__all__ = ["QuaternionDMP", "QuaternionTrajectory", "QuaternionState"]


class QuaternionState(NamedTuple):
    """State passed to a coupling callable: Q (4,), omega (3,), Qg (4,)."""

    Q: np.ndarray
    omega: np.ndarray
    Qg: np.ndarray


@dataclass(frozen=True)
class QuaternionTrajectory:
    """Result of :meth:`QuaternionDMP.rollout`.

    Attributes
    ----------
    t : (T,) time, s
    Q : (T, 4) orientation (w, x, y, z), w >= 0 not enforced (continuous sequence)
    omega, domega : (T, 3) world-frame angular velocity (rad/s) and acceleration (rad/s^2)
    Qg : (T, 4) evolving goal
    p, u : (T,) phase and phase velocity
    f, C : (T, 3) forcing and applied coupling terms
    """

    t: np.ndarray
    Q: np.ndarray
    omega: np.ndarray
    domega: np.ndarray
    Qg: np.ndarray
    p: np.ndarray
    u: np.ndarray
    f: np.ndarray
    C: np.ndarray


def quat_euler_derivatives(Q: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Angular velocity / acceleration consistent with eq. QuatIntegration (Euler).

    ``omega_k = 2 log(Q_{k+1} o Q_k^*)/dt``, ``domega_k = (omega_{k+1} - omega_k)/dt``;
    the last two accelerations repeat ``domega_{T-3}`` and the last velocity
    follows from it (as in :func:`asm_envs.dmp.dmp.euler_derivatives`).
    """
    w = np.empty(Q.shape[:-1] + (3,))
    w[:-1] = 2.0 * quat_log(quat_mul(Q[1:], quat_conj(Q[:-1]))) / dt
    a = np.empty_like(w)
    a[:-2] = np.diff(w[:-1], axis=0) / dt
    a[-2:] = a[-3]
    w[-1] = w[-2] + dt * a[-2]
    return w, a


def quat_goal_trajectory(Qg0: np.ndarray, QG: np.ndarray, n_steps: int, dt: float,
                         tau: np.ndarray | float, alpha_g: float) -> np.ndarray:
    """Closed form of the Euler-discretised eq. OriDMPGoalEvolSystem, (..., T, 4).

    The goal rotates about the fixed axis n of ``e_0 = 2 log(QG o Qg_0^*)``,
    so only the angle decays: ``Qg_k = [cos(th_k/2), -sin(th_k/2) n] o QG``
    with ``th_k = rho^k |e_0|``.
    """
    tau = np.asarray(tau, dtype=np.float64)
    rho = 1.0 - alpha_g * dt / tau
    e0 = 2.0 * quat_log(quat_mul(QG, quat_conj(Qg0)))  # (..., 3)
    th0 = np.linalg.norm(e0, axis=-1)
    axis = e0 / np.where(th0 > 0.0, th0, 1.0)[..., None]
    half = (0.5 * th0)[..., None] * np.exp(np.log(rho)[..., None] * np.arange(n_steps))
    s = -np.sin(half)
    E = np.concatenate([np.cos(half)[..., None], s[..., None] * axis[..., None, :]], axis=-1)
    return quat_mul(E, QG[..., None, :])


class QuaternionDMP:
    """Quaternion DMP for orientations (w, x, y, z).

    Parameters are those of :class:`asm_envs.dmp.DMP` (without ``n_dims``):
    ``n_basis=25, alpha=25, beta=alpha/4, alpha_g=alpha/2, alpha_u=25,
    width_scale=0.55, ridge=1e-10, canonical=None``, plus
    ``quat_tol=1e-3``: input quaternions with ``|norm - 1| > quat_tol`` are
    rejected, smaller deviations are normalised.

    Attributes
    ----------
    weights : (N, 3)
    Q0, goal : (4,) default start and steady-state goal QG
    tau, dt : default time constant and sample period, s
    """

    n_dims = 3

    def __init__(self, *, n_basis: int = 25, alpha: float = 25.0, beta: float | None = None,
                 alpha_g: float | None = None, alpha_u: float = 25.0,
                 width_scale: float = 0.55, ridge: float = 1e-10,
                 canonical: CanonicalSystem | None = None, quat_tol: float = 1e-3) -> None:
        self.alpha = positive_float("alpha", alpha)
        self.beta = self.alpha / 4.0 if beta is None else positive_float("beta", beta)
        self.alpha_g = self.alpha / 2.0 if alpha_g is None else positive_float("alpha_g", alpha_g)
        self.ridge = nonneg_float("ridge", ridge)
        self.quat_tol = positive_float("quat_tol", quat_tol)
        self.cs = canonical if canonical is not None else CanonicalSystem(
            n_basis=n_basis, alpha_u=alpha_u, width_scale=width_scale)
        self.weights = np.zeros((self.cs.n_basis, 3))
        self.Q0 = np.array([1.0, 0.0, 0.0, 0.0])
        self.goal = np.array([1.0, 0.0, 0.0, 0.0])
        self.tau = 1.0
        self.dt = 0.01
        self.fitted = False

    # ------------------------------------------------------------ helpers
    def _quats(self, name: str, Q: Any, *, seq: bool) -> np.ndarray:
        Q = unit_quaternions(name, Q, tol=self.quat_tol)
        if seq:
            if Q.ndim != 2:
                raise ValueError(f"{name} must have shape (T, 4), got {Q.shape}")
            if Q.shape[0] < 3:
                raise ValueError(f"{name} must have at least 3 samples, got {Q.shape[0]}")
            Q = quat_fix_sign_flips(Q)
        elif Q.shape != (4,):
            raise ValueError(f"{name} must have shape (4,), got {Q.shape}")
        return Q

    def initial_goal(self, Q0: np.ndarray, tau: float, omega0: np.ndarray | None = None,
                     domega0: np.ndarray | None = None) -> np.ndarray:
        """Qg_0 reproducing the initial angular acceleration with f = 0 (Nemec & Ude)."""
        e = np.zeros(3)
        if omega0 is not None:
            e = e + np.asarray(omega0) * (tau / self.beta)
        if domega0 is not None:
            e = e + np.asarray(domega0) * (tau * tau / (self.alpha * self.beta))
        return quat_mul(quat_exp(0.5 * e), Q0)

    def forcing(self, n_steps: int, dt: float, tau: float | None = None) -> np.ndarray:
        """Forcing term f along ``t_k = k dt``, shape (T, 3)."""
        tau = self.tau if tau is None else positive_float("tau", tau)
        _, p, u = self.cs.rollout(n_steps, dt, tau)
        return self.cs.forcing(p, u, self.weights)

    def _residual(self, Q: np.ndarray, dt: float, tau: float, goal: np.ndarray | None,
                  Qg0: np.ndarray | None, omega: np.ndarray | None,
                  domega: np.ndarray | None) -> np.ndarray:
        """``tau^2 domega - a (b 2 log(Qg o Q^*) - tau omega)``: f + C."""
        check_step(dt, tau, self.alpha, self.alpha_g)
        if omega is None or domega is None:
            w, a = quat_euler_derivatives(Q, dt)
            omega = w if omega is None else omega
            domega = a if domega is None else domega
        omega = finite_array("omega", omega, shape=(Q.shape[0], 3))
        domega = finite_array("domega", domega, shape=(Q.shape[0], 3))
        goal = Q[-1] if goal is None else self._quats("goal", goal, seq=False)
        Qg0 = (self.initial_goal(Q[0], tau, omega[0], domega[0]) if Qg0 is None
               else self._quats("Qg0", Qg0, seq=False))
        Qg = quat_goal_trajectory(Qg0, goal, Q.shape[0], dt, tau, self.alpha_g)
        e = 2.0 * quat_log(quat_mul(Qg, quat_conj(Q)))
        return tau * tau * domega - self.alpha * (self.beta * e - tau * omega)

    # ------------------------------------------------------------ learning
    def forcing_target(self, Q: np.ndarray, dt: float, *, tau: float | None = None,
                       goal: np.ndarray | None = None, Qg0: np.ndarray | None = None
                       ) -> np.ndarray:
        """f_target along a nominal demo (eq. OriDMPForcingTermExtraction), (T, 3).

        Sign flips in ``Q`` are repaired first. Defaults: ``tau = (T-1) dt``,
        ``goal = Q[-1]``, Qg_0 by the Nemec & Ude rule.
        """
        Q = self._quats("Q", Q, seq=True)
        dt = positive_float("dt", dt)
        tau = (Q.shape[0] - 1) * dt if tau is None else positive_float("tau", tau)
        return self._residual(Q, dt, tau, goal, Qg0, None, None)

    def fit(self, demos: np.ndarray | Sequence[np.ndarray], dt: float | Sequence[float]
            ) -> QuaternionDMP:
        """Fit to one or several orientation demos (T_j, 4), possibly of different
        durations; ``tau = (T_j - 1) dt`` each; all targets regressed together."""
        qs = demo_list("demos", demos, width=4)
        qs = [self._quats(f"demos[{i}]", q, seq=True) for i, q in enumerate(qs)]
        dts = per_demo_dt("dt", dt, len(qs))
        feats, targets, taus = [], [], []
        for q, h in zip(qs, dts, strict=True):
            tau = (q.shape[0] - 1) * h
            taus.append(tau)
            targets.append(self._residual(q, h, tau, None, None, None, None))
            _, p, u = self.cs.rollout(q.shape[0], h, tau)
            feats.append(self.cs.phase_kernels(p, u))
        self.weights = ridge_solve(np.concatenate(feats), np.concatenate(targets), self.ridge)
        self.Q0 = _quat_mean([q[0] for q in qs])
        self.goal = _quat_mean([q[-1] for q in qs])
        self.tau = float(np.mean(taus))
        self.dt = float(dts[0])
        self.fitted = True
        return self

    def coupling_target(self, Q: np.ndarray, dt: float, *, tau: float | None = None,
                        goal: np.ndarray | None = None, Qg0: np.ndarray | None = None,
                        omega: np.ndarray | None = None, domega: np.ndarray | None = None
                        ) -> np.ndarray:
        """C_target along a corrected demo (eq. OriDMPCouplingTermExtraction), (T, 3).

        ``C = -a (b 2 log(Qg o Q^*) - tau omega) + tau^2 domega - f``. Defaults:
        the DMP's tau and goal, Qg_0 by the Nemec & Ude rule, Euler-consistent
        omega/domega from ``Q`` (pass measured ones to override).
        """
        Q = self._quats("Q", Q, seq=True)
        dt = positive_float("dt", dt)
        tau = self.tau if tau is None else positive_float("tau", tau)
        goal = self.goal if goal is None else goal
        res = self._residual(Q, dt, tau, goal, Qg0, omega, domega)
        return res - self.forcing(Q.shape[0], dt, tau)

    # ------------------------------------------------------------ rollout
    def rollout(self, n_steps: int | None = None, dt: float | None = None, *,
                Q0: np.ndarray | None = None, goal: np.ndarray | None = None,
                tau: float | None = None, omega0: np.ndarray | None = None,
                domega0: np.ndarray | None = None, Qg0: np.ndarray | None = None,
                coupling: np.ndarray | Callable[[QuaternionState, Phase], np.ndarray]
                | None = None) -> QuaternionTrajectory:
        """Integrate the quaternion DMP on ``t_k = k dt``, k = 0..n_steps-1.

        Arguments mirror :meth:`asm_envs.dmp.DMP.rollout` (``Q0``, ``goal`` = QG,
        ``omega0`` rad/s, ``domega0`` rad/s^2, ``Qg0``); ``coupling`` is None, an
        array (n_steps, 3) or a callable ``(QuaternionState, Phase) -> (3,)``.
        """
        tau = self.tau if tau is None else positive_float("tau", tau)
        dt = self.dt if dt is None else positive_float("dt", dt)
        n_steps = int(round(tau / dt)) + 1 if n_steps is None else int_at_least(
            "n_steps", n_steps, 2)
        check_step(dt, tau, self.alpha, self.alpha_g)
        Q0 = self.Q0 if Q0 is None else self._quats("Q0", Q0, seq=False)
        goal = self.goal if goal is None else self._quats("goal", goal, seq=False)
        w0 = np.zeros(3) if omega0 is None else finite_array("omega0", omega0, shape=(3,))
        if domega0 is not None:
            domega0 = finite_array("domega0", domega0, shape=(3,))
        Qg0 = (self.initial_goal(Q0, tau, w0, domega0) if Qg0 is None
               else self._quats("Qg0", Qg0, seq=False))
        t, p, u = self.cs.rollout(n_steps, dt, tau)
        f = self.cs.forcing(p, u, self.weights)
        Qg = quat_goal_trajectory(Qg0, goal, n_steps, dt, tau, self.alpha_g)
        if callable(coupling):
            C = None
        else:
            C = np.zeros((n_steps, 3)) if coupling is None else finite_array(
                "coupling", coupling, shape=(n_steps, 3))
        if C is not None and _accel.enabled():
            from .batch import _goal_axis_form

            QG, K, th0, rho = _goal_axis_form(Qg0[None], goal[None], dt, np.array([tau]),
                                              self.alpha_g)
            Qb, wb, dwb, _ = _accel.quat_rollout(Q0[None], w0[None], QG, K, th0, np.log(rho),
                                                 f[None], C[None], np.array([tau]), dt,
                                                 self.alpha, self.beta)
            Q, w, dw = Qb[0], wb[0], dwb[0]
        else:
            Q, w, dw, C = _integrate_scalar(Q0, w0, Qg, f, C, coupling, p, u, dt, tau,
                                            self.alpha, self.beta)
        return QuaternionTrajectory(t=t, Q=Q, omega=w, domega=dw, Qg=Qg, p=p, u=u, f=f, C=C)

    def rollout_batch(self, *args: Any, **kwargs: Any):  # noqa: ANN201 - see batch.py
        """Batched rollout; see :func:`asm_envs.dmp.batch.rollout_batch`."""
        from .batch import rollout_batch

        return rollout_batch(self, *args, **kwargs)

    def __repr__(self) -> str:
        return (f"QuaternionDMP(n_basis={self.cs.n_basis}, alpha={self.alpha}, "
                f"beta={self.beta}, alpha_g={self.alpha_g}, fitted={self.fitted})")


def _quat_mean(qs: list[np.ndarray]) -> np.ndarray:
    """Chordal mean of nearby unit quaternions (signs aligned to the first)."""
    q = np.asarray(qs)
    q = q * np.where(q @ q[0] < 0.0, -1.0, 1.0)[:, None]
    m = q.sum(axis=0)
    return m / np.linalg.norm(m)


def _integrate_scalar(Q0: np.ndarray, w0: np.ndarray, Qg: np.ndarray, f: np.ndarray,
                      C: np.ndarray | None, coupling: Any, p: np.ndarray, u: np.ndarray,
                      dt: float, tau: float, alpha: float, beta: float
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Euler loop of the quaternion transformation system in Python complex scalars.

    Per step: e = 2 log(Qg o Q^*) (shortest arc), domega from the
    transformation system, Q <- exp(omega dt/2) o Q, renormalise,
    omega <- omega + dt domega. omega is held as (wx, wy + i wz). Measured
    ~2 us per step, several times faster than numpy calls on 3/4-vectors.
    """
    if callable(coupling):
        return _integrate_scalar_cb(Q0, w0, Qg, f, coupling, p, u, dt, tau, alpha, beta)
    assert C is not None  # a non-callable coupling was materialised by the caller
    atan2, sin, cos, hypot = math.atan2, math.sin, math.cos, math.hypot
    it2 = 1.0 / (tau * tau)
    F = f + C
    steps = zip((Qg[:, 0] + 1j * Qg[:, 1]).tolist(), (Qg[:, 2] + 1j * Qg[:, 3]).tolist(),
                (F[:, 0] * it2).tolist(), ((F[:, 1] + 1j * F[:, 2]) * it2).tolist(),
                strict=True)
    kab2 = 2.0 * alpha * beta * it2  # includes the 2 of 2 log(.)
    kat = alpha / tau
    h = 0.5 * dt
    qa = complex(Q0[0], Q0[1])
    qb = complex(Q0[2], Q0[3])
    wx = float(w0[0])
    wb = complex(w0[1], w0[2])
    out: list[tuple] = []
    app = out.append
    for g_a, g_b, fx, fb in steps:
        # R = Qg o Q^*, with Q^* = (conj(qa), -qb)
        cqa = qa.conjugate()
        cqb = qb.conjugate()
        ra = g_a * cqa + g_b * cqb
        rb = g_b * qa - g_a * qb
        rw = ra.real
        rx = ra.imag
        nv = hypot(rx, abs(rb))
        if nv < 1e-6:  # theta/sin(theta) series near the identity
            fac = kab2 * (1.0 + nv * nv / 6.0)
        else:
            fac = kab2 * atan2(nv, abs(rw)) / nv
        if rw < 0.0:  # shortest arc
            fac = -fac
        ax = fac * rx - kat * wx + fx
        abv = fac * rb - kat * wb + fb
        app((qa, qb, wx, wb, ax, abv))
        # Q <- exp(omega dt / 2) o Q (eq. QuatIntegration), renormalised
        nw = hypot(wx, abs(wb))
        phi = nw * h
        if phi < 1e-6:
            s = h * (1.0 - phi * phi / 6.0)
        else:
            s = sin(phi) / nw
        ea = complex(cos(phi), s * wx)
        eb = s * wb
        qa, qb = ea * qa - eb * cqb, ea * qb + eb * cqa
        inv = 1.0 / hypot(abs(qa), abs(qb))
        qa *= inv
        qb *= inv
        wx += dt * ax
        wb += dt * abv
    arr = np.array(out)  # (T, 6) complex
    Q = np.stack([arr[:, 0].real, arr[:, 0].imag, arr[:, 1].real, arr[:, 1].imag], axis=1)
    w = np.stack([arr[:, 2].real, arr[:, 3].real, arr[:, 3].imag], axis=1)
    dw = np.stack([arr[:, 4].real, arr[:, 5].real, arr[:, 5].imag], axis=1)
    return Q, w, dw, C


def _integrate_scalar_cb(Q0: np.ndarray, w0: np.ndarray, Qg: np.ndarray, f: np.ndarray,
                         coupling: Callable[[QuaternionState, Phase], np.ndarray],
                         p: np.ndarray, u: np.ndarray, dt: float, tau: float, alpha: float,
                         beta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The Euler loop with a coupling callable, evaluated on the state before each step.

    Each step is :func:`asm_envs.dmp._accel.quat_step_py`, the project's one definition
    of eqs. OriDMPTransformationSystem and QuatIntegration (its compiled twin runs the
    numba rollout). The array-coupling loop, :func:`_integrate_scalar`, keeps its own
    complex-pair arithmetic because it is ~20 % faster without numba.
    """
    step = _accel.quat_step_py
    n = Qg.shape[0]
    it2 = 1.0 / (tau * tau)
    kab2 = 2.0 * alpha * beta * it2  # includes the 2 of 2 log(.)
    kat = alpha / tau
    qw, qx, qy, qz = (float(v) for v in Q0)
    wx, wy, wz = (float(v) for v in w0)
    goals = Qg.tolist()
    forcing = f.tolist()
    Cl = np.empty((n, 3))
    rec: list[tuple[float, ...]] = []
    app = rec.append
    for k in range(n):
        ck = np.asarray(coupling(
            QuaternionState(np.array([qw, qx, qy, qz]), np.array([wx, wy, wz]), Qg[k].copy()),
            Phase(k, float(p[k]), float(u[k]))), dtype=np.float64)
        if ck.shape != (3,) or not np.all(np.isfinite(ck)):
            raise ValueError(f"coupling must return a finite array of shape (3,), got "
                             f"{ck!r} at step {k}")
        Cl[k] = ck
        fx, fy, fz = forcing[k]
        fx, fy, fz = fx + float(ck[0]), fy + float(ck[1]), fz + float(ck[2])
        gw, gx, gy, gz = goals[k]
        nxt = step(qw, qx, qy, qz, wx, wy, wz, gw, gx, gy, gz, fx, fy, fz, kab2, kat, it2, dt)
        # record the state before the step and the step's angular acceleration
        app((qw, qx, qy, qz, wx, wy, wz, nxt[7], nxt[8], nxt[9]))
        qw, qx, qy, qz, wx, wy, wz = nxt[:7]
    out = np.array(rec)
    return out[:, :4], out[:, 4:7], out[:, 7:], Cl
