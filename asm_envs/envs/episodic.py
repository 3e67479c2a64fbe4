"""``TiltBoardScrapingEpisodic``: one-step episodes for black-box / PI2-style RL."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from asm_envs._checks import check_all_finite
from asm_envs.envs.scraping import TiltBoardScrapingEnv

__all__ = ["TiltBoardScrapingEpisodicEnv"]


class TiltBoardScrapingEpisodicEnv(gym.Env):
    """The whole scraping episode as one step; the action parametrises the coupling term.

    The action holds, for every coupled primitive that the episode runs and every
    coupled dimension, one weight per phase kernel (25 by default). During the
    episode the step-wise :class:`TiltBoardScrapingEnv` receives, at every 100 Hz
    step, the normalised coupling action

    ``a(t) = sum_i K_i(p(t)) w_i`` with ``K_i = psi_i(p) / sum_j psi_j(p)``

    (a smooth blend of the weights along the phase; each weight is the coupling
    level near its kernel's centre, in the inner env's action units, so ``|a| <=
    1``). With ``phase_velocity_modulated=True`` the kernels are the PMNN's
    ``G_i = psi_i / sum_j psi_j * u``, divided by ``|u_min| = a_u / (2 e)`` so
    that still ``|a| <= 1``; the coupling then vanishes where ``u`` does, at the
    start and end of each primitive, as a PMNN's.

    Spaces
    ------
    * action: ``Box(-1, 1, (n_prim * n_basis * n_dims,), float32)``, ordered
      (primitive, kernel, dim); ``n_prim`` coupled primitives in the episode (2 by
      default), ``n_dims`` from ``coupling`` (1 for ``"roll"``): 50 by default.
    * observation: the inner env's observation at reset (before contact, so it
      carries no tilt information) and at the end.

    Reward, termination, info
    -------------------------
    The reward is the inner episode's return (sum of the dense rewards). The
    episode always terminates after one step (truncated instead if the physics
    diverged). ``info`` is the inner env's final info plus ``episode_return``,
    ``episode_length`` (inner steps) and the per-term sums ``return_paint``,
    ``return_flat_contact``, ``return_misalignment``, ``return_action``.

    Parameters
    ----------
    phase_velocity_modulated : bool, default False
        Use the PMNN kernels ``G_i`` (see above) instead of the normalised ones.
    **kwargs
        Every keyword of :class:`TiltBoardScrapingEnv` (tilt distribution, coupling,
        scales, reward weights, render mode, ...).

    Version history
    ---------------
    * v0: initial release (asm-envs 0.1).
    """

    metadata = TiltBoardScrapingEnv.metadata

    def __init__(self, *, phase_velocity_modulated: bool = False, **kwargs) -> None:
        if not isinstance(phase_velocity_modulated, bool):
            raise ValueError(f"phase_velocity_modulated={phase_velocity_modulated!r} is not "
                             "supported; allowed: True, False")
        self.inner = TiltBoardScrapingEnv(**kwargs)
        self.phase_velocity_modulated = phase_velocity_modulated
        self.render_mode = self.inner.render_mode
        inner = self.inner
        self.metadata = {**inner.metadata, "render_fps": 1}
        self.prims = tuple(p for p in inner.episode_primitives if p in inner.coupled_primitives)
        if not self.prims:
            raise ValueError(f"coupled_primitives={inner.coupled_primitives!r} has none of "
                             f"episode_primitives={inner.episode_primitives!r}; the action "
                             "would have no effect")
        self.n_basis = inner.skill.primitives[0].canonical.n_basis
        self.n_dims = inner.action_space.shape[0]
        n = len(self.prims) * self.n_basis * self.n_dims
        self.action_space = spaces.Box(-1.0, 1.0, (n,), dtype=np.float32)
        self.observation_space = inner.observation_space
        # Kernels on each primitive's 100 Hz grid (m_i, N), normalised (and u-modulated).
        self._kernels = {}
        for p in self.prims:
            prim = inner.skill.primitives[p - 1]
            m = prim.n_steps // inner.substeps + 1
            ph, u = inner.skill.phase(p, np.arange(m) * inner.dt)
            k = prim.canonical.normalized_basis(ph)
            if phase_velocity_modulated:
                k = k * (u / abs(inner.u_min))[:, None]
            self._kernels[p] = k

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        return self.inner.reset(seed=seed, options=options)

    def coupling_actions(self, action: np.ndarray) -> dict[int, np.ndarray]:
        """Per coupled primitive, the inner env's action on its 100 Hz grid (m_i, n_dims)."""
        w = np.asarray(action, dtype=np.float64).reshape(len(self.prims), self.n_basis,
                                                         self.n_dims)
        return {p: self._kernels[p] @ w[i] for i, p in enumerate(self.prims)}

    def step(self, action):
        a = np.asarray(action, dtype=np.float64)
        if a.size != self.action_space.shape[0]:
            raise ValueError(f"action.shape={np.shape(action)!r} is out of range; allowed: "
                             f"{self.action_space.shape}")
        check_all_finite("action", a)
        clipped = np.clip(a.reshape(-1), -1.0, 1.0)
        n_clipped = int(np.count_nonzero(clipped != a.reshape(-1)))
        acts = self.coupling_actions(clipped)
        inner = self.inner
        zero = np.zeros(self.n_dims)
        total = 0.0
        sums = dict.fromkeys(("paint", "flat_contact", "misalignment", "action"), 0.0)
        n = 0
        while True:
            prim, j = inner._obs_index()
            step_action = acts[prim][j] if prim in acts else zero
            obs, r, terminated, truncated, info = inner.step(step_action)
            total += r
            n += 1
            for key in sums:
                sums[key] += info[f"reward_{key}"]
            if terminated or truncated:
                break
        info = dict(info)
        info.update({f"return_{k}": v for k, v in sums.items()})
        info["episode_return"] = total
        info["episode_length"] = n
        info["action_clipped"] = n_clipped
        if not math.isfinite(total):
            total, truncated = 0.0, True
        return obs, float(total), not truncated, bool(truncated), info

    def render(self):
        return self.inner.render()

    def close(self) -> None:
        self.inner.close()
