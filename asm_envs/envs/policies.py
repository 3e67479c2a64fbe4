"""Policies of the scraping envs: ``nominal``, ``oracle`` and open-loop kernel weights.

All are callables ``policy(obs, info=None) -> action``. The oracle is bound to one env: it
reads the env's privileged state (true tilt and misalignment), so it is an upper reference
for the learned feedback models, not a deployable policy. The others only convert units,
so they take the env's :class:`~asm_envs.envs.task.ScrapingTask` (or the env, whose task
they use).
:class:`KernelWeightsPolicy` is the open-loop coupling ``a = sum_i K_i(p) w_i`` that
the episodic env applies inside its one step; both compute it through this one class,
so that weights found on the episodic env score the same in the step-wise env.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from asm_envs.envs.task import task_of

__all__ = ["KernelWeightsPolicy", "NominalPolicy", "OraclePolicy", "make_policy"]


class NominalPolicy:
    """Zero coupling: the nominal skill, unadapted (the paper's baseline)."""

    def __init__(self, env: Any) -> None:
        # any env (the episodic one too: zero weights) or a ScrapingTask: only the space
        self.env = getattr(env, "unwrapped", env)
        self._zero = np.zeros(self.env.action_space.shape, dtype=np.float32)

    def __call__(self, obs: Any = None, info: Any = None) -> np.ndarray:
        return self._zero.copy()


class OraclePolicy:
    """Roll correction from the true tilt: feedforward plus PI on the true misalignment.

    In the coupled primitives the roll coupling term is ::

        C = a b (roll_board - g_off) + a b (kp e + ki int e dt),

    with ``e`` the true roll misalignment of the blade [rad] and ``g_off`` the
    roll of the DMP's evolving goal relative to its steady-state goal. The first
    term is what holds the DMP's orientation ``roll_board`` off the nominal one in
    steady state (``C = a b delta``, less what the goal still holds after a
    primitive hand-over); the feedback removes the residual from tracking and
    contact compliance. The feedforward ramps in over ``ramp_s`` after the skill's
    first coupled primitive starts (in skill time, so a Prim3 episode that starts
    after a corrected lead-in does not ramp again), so the grasp is not jerked.
    Other coupled dims stay 0.

    Parameters
    ----------
    env : TiltBoardScrapingEnv (or a wrapper of it)
    kp : float, default 1.0
        Proportional gain, relative to ``a b`` (dimensionless).
    ki : float, default 2.0
        Integral gain, relative to ``a b`` [1/s].
    ramp_s : float, default 0.3
        Feedforward ramp-in time [s].
    """

    def __init__(self, env: Any, *, kp: float = 1.0, ki: float = 2.0, ramp_s: float = 0.3
                 ) -> None:
        self.env = env.unwrapped
        self.task = task_of(env)
        for name, v in (("kp", kp), ("ki", ki), ("ramp_s", ramp_s)):
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name}={v!r} is out of range; allowed: finite >= 0")
        self.kp, self.ki, self.ramp_s = float(kp), float(ki), float(ramp_s)
        self._episode = -1
        self._zero = np.zeros(self.task.action_space.shape, dtype=np.float32)

    def reset(self) -> None:
        """Forget the integral (done automatically on a new episode)."""
        self._integral = 0.0

    def __call__(self, obs: Any = None, info: Any = None) -> np.ndarray:
        env, task = self.env, self.task
        if env.episode_id != self._episode:
            self._episode = env.episode_id
            self.reset()
        s = env.privileged_state()
        if not s["coupled"]:
            return self._zero.copy()
        quat = task.skill.primitives[s["primitive"] - 1].quat
        ab = quat.alpha * quat.beta
        e = s["misalignment"]
        ramp = 1.0 if self.ramp_s == 0 else min(1.0, s["time_coupled"] / self.ramp_s)
        c = np.zeros(6)
        c[4] = ab * (ramp * s["roll"] - s["goal_offset"][1]
                     + self.kp * e + self.ki * self._integral)
        self._integral += e * task.dt
        return np.clip(task.action_from_coupling(c), -1.0, 1.0)


class KernelWeightsPolicy:
    """Open-loop coupling from phase-kernel weights: ``a(p) = sum_i K_i(p) w_i``.

    ``K_i = psi_i(p) / sum_j psi_j(p)`` are the skill's normalised phase kernels, or,
    with ``phase_velocity_modulated=True``, the PMNN's ``G_i = K_i u`` divided by
    ``|u_min|`` (so that still ``|a| <= 1``). The phase ``p`` and its velocity ``u``
    are read from the observation, as any step-wise policy must: the episodic env
    (:class:`~asm_envs.envs.episodic.TiltBoardScrapingEpisodicEnv`) runs this same
    class inside its step, so both envs apply bit-identical actions for the same
    weights on any machine (issue 20: the episodic env once used the float64 phase
    grid where the observation carries float32, and contact amplified the difference
    to 0.7 % of the paint).

    Parameters
    ----------
    weights : array_like, shape (n_prim * n_basis * n_dims,), or None
        Ordered (primitive, kernel, dim), as the episodic env's action; clipped to
        [-1, 1]. None is all zeros (the nominal plan).
    env : ScrapingTask, or a TiltBoardScrapingEnv (or a wrapper of it)
        Whose task supplies the kernels, the phase decoding and the coupled primitives.
    phase_velocity_modulated : bool, default False
        Use the PMNN kernels ``G_i / |u_min|`` instead of ``K_i``.
    primitives : sequence of int, optional
        The primitives the weights cover, in order (default: the env's coupled
        primitives; the episodic env passes those its episode runs).

    Attributes
    ----------
    prims : tuple of int
        The coupled primitives, in the order of the weights.
    n_basis, n_dims : int
        Kernels per primitive, coupled dims of the action.
    w : dict of int to ndarray, shape (n_basis, n_dims)
        The clipped weights per primitive.
    """

    def __init__(self, weights: Any, env: Any, *, phase_velocity_modulated: bool = False,
                 primitives: Any = None) -> None:
        base = self.task = task_of(env)
        if not isinstance(phase_velocity_modulated, bool):
            raise ValueError(f"phase_velocity_modulated={phase_velocity_modulated!r} is not "
                             "supported; allowed: True, False")
        self.env = getattr(env, "unwrapped", env)
        self.phase_velocity_modulated = phase_velocity_modulated
        self.prims = tuple(p for p in (1, 2, 3) if p in base.coupled_primitives) \
            if primitives is None else tuple(int(p) for p in primitives)
        if any(p not in base.coupled_primitives for p in self.prims):
            raise ValueError(f"primitives={primitives!r} is out of range; allowed: a subset "
                             f"of the coupled primitives {tuple(base.coupled_primitives)}")
        self.n_basis = base.skill.primitives[0].canonical.n_basis
        self.n_dims = int(base.action_space.shape[0])
        n_w = len(self.prims) * self.n_basis * self.n_dims
        w = np.zeros(n_w) if weights is None else np.asarray(weights, np.float64).reshape(-1)
        if w.size != n_w:
            raise ValueError(f"weights has {w.size} entries; allowed: {n_w} "
                             f"({len(self.prims)} primitives x {self.n_basis} kernels x "
                             f"{self.n_dims} dims)")
        w3 = np.clip(w, -1.0, 1.0).reshape(len(self.prims), self.n_basis, self.n_dims)
        self.w = {p: np.ascontiguousarray(w3[i]) for i, p in enumerate(self.prims)}
        self._inv_u = 1.0 / abs(base.u_min)
        self._zero = np.zeros(self.n_dims, dtype=np.float32)

    def kernels(self, primitive: int, p: float, u: float) -> np.ndarray:
        """The kernel activations (n_basis,) at phase ``p`` and phase velocity ``u``."""
        canon = self.task.skill.primitives[primitive - 1].canonical
        k = canon.normalized_basis(np.array([p], dtype=np.float64))[0]
        return k * (u * self._inv_u) if self.phase_velocity_modulated else k

    def basis(self, obs: Any) -> tuple[int, np.ndarray]:
        """The primitive and its kernel activations (n_basis,) for an observation."""
        _, p, u, prim = self.task.decode_observation(obs)
        return prim, self.kernels(prim, p, u)

    def action_at(self, primitive: int, p: float, u: float) -> np.ndarray:
        """The action (n_dims,) float32 at a point of the skill (0 if not coupled)."""
        if primitive not in self.w:
            return self._zero.copy()
        a = self.kernels(primitive, p, u) @ self.w[primitive]
        return np.clip(a, -1.0, 1.0).astype(np.float32)

    def __call__(self, obs: Any, info: Any = None) -> np.ndarray:
        """The action ``sum_i K_i(p) w_i`` for the observation (0 outside coupled prims)."""
        _, p, u, prim = self.task.decode_observation(obs)
        return self.action_at(prim, p, u)


def make_policy(name: str, env: Any, **kwargs: Any) -> NominalPolicy | OraclePolicy:
    """``"nominal"`` or ``"oracle"`` reference policy for ``env``."""
    if name == "nominal":
        return NominalPolicy(env, **kwargs)
    if name == "oracle":
        return OraclePolicy(env, **kwargs)
    raise ValueError(f"name={name!r} is not a reference policy; allowed: ('nominal', 'oracle')")
