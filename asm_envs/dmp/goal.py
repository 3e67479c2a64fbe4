"""The evolving goal: closed forms of the Euler-discretised goal systems.

Position / sensor (eq. goal): ``tau dg = a_g (G - g)``, explicit Euler, so
``g_k = G + (g_0 - G) rho^k`` with ``rho = 1 - a_g dt / tau``.

Orientation (eq. OriDMPGoalEvolSystem): ``tau omega_g = a_g 2 log(QG o Qg^*)``. The goal
rotates about the fixed axis ``n`` of ``e_0 = 2 log(QG o Qg_0^*)`` and only the angle
decays, so ``Qg_k = [cos(th_k / 2), -sin(th_k / 2) n] o QG`` with ``th_k = rho^k |e_0|``.

Neither depends on the DMP's state, so every rollout (single, batched, the skill
stepper) evaluates them once per primitive start.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import lfilter

from .so3 import quat_conj, quat_log, quat_mul

__all__ = ["goal_axis_form", "goal_trajectory", "moving_goal_trajectory",
           "quat_goal_trajectory"]


def goal_trajectory(g0: np.ndarray, goal: np.ndarray, n_steps: int, dt: float,
                    tau: float | np.ndarray, alpha_g: float) -> np.ndarray:
    """Discrete goal evolution ``g_k = G + (g_0 - G) rho^k``, rho = 1 - a_g dt / tau.

    Shapes: g0, goal (..., D) -> (..., n_steps, D); tau [s] may be (...,).
    """
    tau_arr = np.asarray(tau, dtype=np.float64)
    rho = 1.0 - alpha_g * dt / tau_arr
    decay = np.exp(np.log(rho)[..., None] * np.arange(n_steps))  # (..., T)
    return goal[..., None, :] + (g0 - goal)[..., None, :] * decay[..., None]


def moving_goal_trajectory(g0: np.ndarray, goals: np.ndarray, dt: float, tau: float,
                           alpha_g: float) -> np.ndarray:
    """Euler goal evolution ``g_{k+1} = g_k + dt a_g / tau (G_k - g_k)`` for a
    time-varying steady-state goal ``goals`` (T, D); a first-order IIR filter."""
    rho = 1.0 - alpha_g * dt / tau
    g = np.empty_like(goals)
    g[0] = g0
    if goals.shape[0] > 1:
        g[1:], _ = lfilter([1.0 - rho], [1.0, -rho], goals[:-1], axis=0,
                           zi=(rho * np.asarray(g0))[None, :])
    return g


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


def goal_axis_form(Qg0: np.ndarray, QG: np.ndarray, dt: float, taus: np.ndarray,
                   alpha_g: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(QG, K, th0, rho)`` of the closed-form goal ``Qg_k = cos(h_k) QG + sin(h_k) K``.

    ``h_k = th0 rho^k / 2``; the product ``[cos h, -sin h n] o QG`` is linear in
    ``(cos h, sin h)``, with ``K = [0, -n] o QG``. Shapes: Qg0, QG (B, 4), taus (B,) [s];
    the compiled rollouts generate the goal from this form step by step.
    """
    QG = np.ascontiguousarray(QG, dtype=np.float64)
    e0 = 2.0 * quat_log(quat_mul(QG, quat_conj(Qg0)))  # (B, 3)
    th0 = np.linalg.norm(e0, axis=1)
    axis = e0 / np.where(th0 > 0.0, th0, 1.0)[:, None]
    K = quat_mul(np.concatenate([np.zeros((axis.shape[0], 1)), -axis], axis=1), QG)
    return QG, K, th0, 1.0 - alpha_g * dt / taus
