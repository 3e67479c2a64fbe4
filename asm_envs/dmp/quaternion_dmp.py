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

What this DMP shares with the position DMP (fitting, target extraction, the rollout
set-up) is in :mod:`asm_envs.dmp.base`; the goal system's closed form in
:mod:`asm_envs.dmp.goal`.

Speed: the single rollout runs in plain Python complex arithmetic. A unit
quaternion ``w + x i + y j + z k`` is held as the complex pair
``(w + x i, y + z i)`` (Cayley-Dickson), for which
``(a1, b1) o (a2, b2) = (a1 a2 - b1 conj(b2), a1 b2 + b1 conj(a2))``: a
quaternion product costs 6 complex operations instead of 28 float ones.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from . import _accel
from ._validate import check_step, demo_list, finite_array, positive_float, unit_quaternions
from .base import DMPBase, StateNames
from .canonical import CanonicalSystem
from .goal import goal_axis_form, quat_goal_trajectory
from .records import Phase, QuaternionState, QuaternionTrajectory
from .so3 import quat_conj, quat_exp, quat_fix_sign_flips, quat_log, quat_mul

# quat_goal_trajectory is re-exported: it was defined here before the goal system got its
# own module.
__all__ = ["QuaternionDMP", "QuaternionTrajectory", "QuaternionState", "quat_euler_derivatives",
           "quat_goal_trajectory"]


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


class QuaternionDMP(DMPBase):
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
    is_quaternion = True
    seq_name = "Q"
    state_names = StateNames("Q0", "omega0", "domega0", "Qg0")

    def __init__(self, *, n_basis: int = 25, alpha: float = 25.0, beta: float | None = None,
                 alpha_g: float | None = None, alpha_u: float = 25.0,
                 width_scale: float = 0.55, ridge: float = 1e-10,
                 canonical: CanonicalSystem | None = None, quat_tol: float = 1e-3) -> None:
        super().__init__(n_basis=n_basis, alpha=alpha, beta=beta, alpha_g=alpha_g,
                         alpha_u=alpha_u, width_scale=width_scale, ridge=ridge,
                         canonical=canonical)
        self.quat_tol = positive_float("quat_tol", quat_tol)
        self.Q0 = np.array([1.0, 0.0, 0.0, 0.0])
        self.goal = np.array([1.0, 0.0, 0.0, 0.0])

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

    @property
    def start(self) -> np.ndarray:
        """Default start ``Q0``."""
        return self.Q0

    def initial_goal(self, Q0: np.ndarray, tau: float, omega0: np.ndarray | None = None,
                     domega0: np.ndarray | None = None) -> np.ndarray:
        """Qg_0 reproducing the initial angular acceleration with f = 0 (Nemec & Ude)."""
        e = np.zeros(3)
        if omega0 is not None:
            e = e + np.asarray(omega0) * (tau / self.beta)
        if domega0 is not None:
            e = e + np.asarray(domega0) * (tau * tau / (self.alpha * self.beta))
        return quat_mul(quat_exp(0.5 * e), Q0)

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

    def _check_seq(self, name: str, Q: Any) -> np.ndarray:
        return self._quats(name, Q, seq=True)

    def _check_point(self, name: str, Q: Any) -> np.ndarray:
        return self._quats(name, Q, seq=False)

    def _check_goal(self, goal: Any, n_steps: int) -> np.ndarray:
        return self.goal if goal is None else self._quats("goal", goal, seq=False)

    def _demos(self, demos: Any) -> list[np.ndarray]:
        qs = demo_list("demos", demos, width=4)
        return [self._quats(f"demos[{i}]", q, seq=True) for i, q in enumerate(qs)]

    def _set_endpoints(self, demos: list[np.ndarray]) -> None:
        self.Q0 = _quat_mean([q[0] for q in demos])
        self.goal = _quat_mean([q[-1] for q in demos])

    def check_rows(self, name: str, rows: np.ndarray) -> np.ndarray:
        """Unit quaternions (B, 4), normalised (within ``quat_tol``)."""
        return unit_quaternions(name, rows, tol=self.quat_tol)

    # ------------------------------------------------------------ learning
    def forcing_target(self, Q: np.ndarray, dt: float, *, tau: float | None = None,
                       goal: np.ndarray | None = None, Qg0: np.ndarray | None = None
                       ) -> np.ndarray:
        """f_target along a nominal demo (eq. OriDMPForcingTermExtraction), (T, 3).

        Sign flips in ``Q`` are repaired first. Defaults: ``tau = (T-1) dt``,
        ``goal = Q[-1]``, Qg_0 by the Nemec & Ude rule.
        """
        return self._forcing_target(Q, dt, tau, goal, Qg0)

    def coupling_target(self, Q: np.ndarray, dt: float, *, tau: float | None = None,
                        goal: np.ndarray | None = None, Qg0: np.ndarray | None = None,
                        omega: np.ndarray | None = None, domega: np.ndarray | None = None
                        ) -> np.ndarray:
        """C_target along a corrected demo (eq. OriDMPCouplingTermExtraction), (T, 3).

        ``C = -a (b 2 log(Qg o Q^*) - tau omega) + tau^2 domega - f``. Defaults:
        the DMP's tau and goal, Qg_0 by the Nemec & Ude rule, Euler-consistent
        omega/domega from ``Q`` (pass measured ones to override).
        """
        return self._coupling_target(Q, dt, tau, goal, Qg0, omega, domega)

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
        s = self._setup(n_steps, dt, tau, Q0, goal, omega0, domega0, Qg0)
        n, dt, tau, f, p, u = s.n_steps, s.dt, s.tau, s.f, s.p, s.u
        Qg = quat_goal_trajectory(s.goal0, s.goal, n, dt, tau, self.alpha_g)
        if callable(coupling):
            C = None
        else:
            C = np.zeros((n, 3)) if coupling is None else finite_array(
                "coupling", coupling, shape=(n, 3))
        if C is not None and _accel.enabled():
            QG, K, th0, rho = goal_axis_form(s.goal0[None], s.goal[None], dt, np.array([tau]),
                                             self.alpha_g)
            Qb, wb, dwb, _ = _accel.quat_rollout(s.start[None], s.velocity[None], QG, K, th0,
                                                 np.log(rho), f[None], C[None], np.array([tau]),
                                                 dt, self.alpha, self.beta)
            Q, w, dw = Qb[0], wb[0], dwb[0]
        else:
            Q, w, dw, C = _integrate_scalar(s.start, s.velocity, Qg, f, C, coupling, p, u, dt,
                                            tau, self.alpha, self.beta)
        return QuaternionTrajectory(t=s.t, Q=Q, omega=w, domega=dw, Qg=Qg, p=p, u=u, f=f, C=C)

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
    kab2, kat, it2 = _accel.quat_gains_py(alpha, beta, tau)  # the 2 of 2 log(.) in kab2
    F = f + C
    steps = zip((Qg[:, 0] + 1j * Qg[:, 1]).tolist(), (Qg[:, 2] + 1j * Qg[:, 3]).tolist(),
                (F[:, 0] * it2).tolist(), ((F[:, 1] + 1j * F[:, 2]) * it2).tolist(),
                strict=True)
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
    kab2, kat, it2 = _accel.quat_gains_py(alpha, beta, tau)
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
