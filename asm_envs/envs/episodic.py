"""``TiltBoardScrapingEpisodic``: one-step episodes for black-box / PI2-style RL."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from asm_envs._checks import check_all_finite
from asm_envs.envs.policies import KernelWeightsPolicy
from asm_envs.envs.scraping import (
    Action,
    EzPickleWithSpec,
    Observation,
    RenderFrame,
    TiltBoardScrapingEnv,
)

__all__ = ["TiltBoardScrapingEpisodicEnv"]


class TiltBoardScrapingEpisodicEnv(gym.Env[Observation, Action], EzPickleWithSpec):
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

    The step computes these actions from the phase that each observation carries
    (float32), through :class:`~asm_envs.envs.policies.KernelWeightsPolicy` (see
    :meth:`policy`): that policy in the step-wise env, with the same seed and tilt,
    replays this env's episode bit for bit, so weights found here score the same
    there.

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
    diverged or the tool was lost: ``info["sim_unstable"]``, ``info["tool_lost"]``).
    ``info`` is the inner env's final info plus ``episode_return``, ``episode_length``
    (inner steps) and the per-term sums ``return_paint``, ``return_flat_contact``,
    ``return_misalignment``, ``return_action``.

    Parameters
    ----------
    phase_velocity_modulated : bool, default False
        Use the PMNN kernels ``G_i`` (see above) instead of the normalised ones.
    **kwargs
        Every keyword of :class:`TiltBoardScrapingEnv` (tilt distribution, coupling,
        scales, reward weights, render mode, ``randomize_sessions``, ...). With
        ``randomize_sessions`` each reset draws a session for the inner episode (the
        inner env's :attr:`~TiltBoardScrapingEnv.session`), so one set of weights meets a
        new sensor and grasp at every episode, as a policy search across sessions does.
        The inner env then also fits each session's own ``S_expected`` for the ``dS`` of
        its observations (``session_expected_unrolls``, default 3, about 1.45 s per
        reset); this env's actions read only the phase, so where its two observations'
        ``dS`` is not used, ``session_expected_unrolls=0`` saves that time and changes
        no reward.

    Pickling and :func:`copy.deepcopy` rebuild the env from these arguments (see
    :class:`~asm_envs.envs.scraping.EzPickleWithSpec`).

    Version history
    ---------------
    * v0: initial release (asm-envs 0.1). Since issue 20 the actions are computed
      from the observation's float32 phase, as a step-wise policy sees it, instead of
      the float64 phase grid; contact amplifies the difference (measured: the paint
      removed by one set of weights at 7.5 deg, seed 5, moved from 0.780 to 0.786).
    * v1 (unreleased): the physics and sensor of issue 21's recalibration (see
      :class:`~asm_envs.envs.scraping.TiltBoardScrapingEnv`); rewards change with the
      grasp and the edge friction.
    """

    metadata = TiltBoardScrapingEnv.metadata

    def __init__(self, *, phase_velocity_modulated: bool = False, **kwargs: Any) -> None:
        EzPickleWithSpec.__init__(self, phase_velocity_modulated=phase_velocity_modulated,
                                  **kwargs)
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
        inner_shape = inner.action_space.shape
        assert inner_shape is not None  # a Box
        self.n_dims = inner_shape[0]
        n = self._n_weights = len(self.prims) * self.n_basis * self.n_dims
        self.action_space = spaces.Box(-1.0, 1.0, (n,), dtype=np.float32)
        self.observation_space = inner.observation_space
        self._obs: Observation | None = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[Observation, dict[str, Any]]:
        """Reset the inner env (see :meth:`TiltBoardScrapingEnv.reset`).

        Parameters
        ----------
        seed : int, optional
            Seeds the inner env's random generator.
        options : dict, optional
            ``roll_deg``, ``pitch_deg``: the board tilt [deg] instead of drawing it.

        Returns
        -------
        observation : ndarray of float32, shape (n + 5,), or dict of ndarray
            The inner env's first observation (before contact).
        info : dict
            The inner env's reset info.
        """
        super().reset(seed=seed)
        self._obs, info = self.inner.reset(seed=seed, options=options)
        return self._obs, info

    def policy(self, action: npt.ArrayLike) -> KernelWeightsPolicy:
        """The step-wise policy the weights ``action`` stand for (weights clipped to [-1, 1]).

        Running it in ``TiltBoardScraping-v2`` with the same seed and tilt reproduces
        this env's episode bit for bit.
        """
        return KernelWeightsPolicy(action, self.inner, primitives=self.prims,
                                   phase_velocity_modulated=self.phase_velocity_modulated)

    def coupling_actions(self, action: np.ndarray) -> dict[int, np.ndarray]:
        """Per coupled primitive, the inner env's action on its 100 Hz grid (m_i, n_dims).

        The actions :meth:`step` applies, at the phases the observations carry
        (float32), computed by the same :class:`KernelWeightsPolicy`.
        """
        pol = self.policy(action)  # the policy clips the weights, as step() does
        f32 = np.float32
        return {p: np.stack([pol.action_at(p, float(f32(ph)), float(f32(u)))
                             for ph, u in zip(*self.inner.task.phase[p - 1], strict=True)])
                for p in self.prims}

    def step(self, action: npt.ArrayLike
             ) -> tuple[Observation, float, bool, bool, dict[str, Any]]:
        """Run the whole inner episode with the coupling the weights parametrise.

        Parameters
        ----------
        action : array_like of float, shape (n_prim * n_basis * n_dims,)
            Kernel weights, ordered (primitive, kernel, dim); clipped to [-1, 1].

        Returns
        -------
        observation : ndarray of float32, shape (n + 5,), or dict of ndarray
            The inner env's final observation.
        reward : float
            The inner episode's return (0 if it is not finite).
        terminated : bool
            True unless the physics diverged.
        truncated : bool
            The physics diverged, the tool was lost, or the return is not finite.
        info : dict
            The inner env's final info, the per-term returns, ``episode_return``,
            ``episode_length`` and ``action_clipped``.

        Raises
        ------
        ValueError
            If ``action`` has the wrong size or holds NaN or inf.
        """
        a = np.asarray(action, dtype=np.float64)
        if a.size != self._n_weights:
            raise ValueError(f"action.shape={np.shape(action)!r} is out of range; allowed: "
                             f"{self.action_space.shape}")
        check_all_finite("action", a)
        clipped = np.clip(a.reshape(-1), -1.0, 1.0)
        n_clipped = int(np.count_nonzero(clipped != a.reshape(-1)))
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        policy = self.policy(clipped)
        inner = self.inner
        obs = self._obs
        total = 0.0
        sums = dict.fromkeys(("paint", "flat_contact", "misalignment", "action"), 0.0)
        n = 0
        while True:
            obs, r, terminated, truncated, info = inner.step(policy(obs))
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
        self._obs = None  # the episode has ended: the next step needs a reset
        if not math.isfinite(total):
            total, truncated = 0.0, True
        return obs, float(total), not truncated, bool(truncated), info

    def render(self) -> RenderFrame | None:
        """The inner env's :meth:`~TiltBoardScrapingEnv.render` (the current frame or None).

        Returns
        -------
        ndarray of uint8, shape (height, width, 3), or None
        """
        return self.inner.render()

    def close(self) -> None:
        """Close the inner env."""
        self.inner.close()
