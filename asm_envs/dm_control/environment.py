"""``ScrapingEnvironment``: a Gymnasium scraping env behind the ``dm_env`` interface.

The interface mapping and the seeding rule are described in :mod:`asm_envs.dm_control`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import dm_env
import gymnasium as gym
import numpy as np
from dm_env import specs
from gymnasium import spaces

from asm_envs import ENV_IDS
from asm_envs._checks import check_choice, check_finite
from asm_envs.constants import TILT_LIMIT_DEG

__all__ = ["ScrapingEnvironment", "load", "spec_from_space"]

#: The id :func:`load` uses by default (the whole skill, primitives 1, 2, 3).
DEFAULT_ENV_ID = ENV_IDS[0]


def spec_from_space(space: gym.Space, name: str | None = None) -> Any:
    """The ``dm_env`` spec of a Gymnasium ``Box`` or ``Dict`` of them.

    Parameters
    ----------
    space : gymnasium.spaces.Box or gymnasium.spaces.Dict
        A ``Box`` maps to a ``specs.BoundedArray`` with the same shape, dtype and bounds
        (element-wise; infinite bounds stay infinite), or to a ``specs.Array`` if it is
        unbounded on both sides everywhere; a ``Dict`` maps to a ``dict`` of specs with
        the same keys, each named after its key.
    name : str, optional
        Name of the spec of a ``Box``.

    Returns
    -------
    dm_env.specs.Array, dm_env.specs.BoundedArray or dict
    """
    if isinstance(space, spaces.Dict):
        return {key: spec_from_space(sub, name=key) for key, sub in space.spaces.items()}
    if isinstance(space, spaces.Box):
        if not (space.bounded_below.any() or space.bounded_above.any()):
            return specs.Array(space.shape, space.dtype, name=name)
        return specs.BoundedArray(space.shape, space.dtype, minimum=space.low,
                                  maximum=space.high, name=name)
    raise TypeError(f"space={space!r} is not supported; allowed: gymnasium.spaces.Box or a "
                    "gymnasium.spaces.Dict of them")


class ScrapingEnvironment(dm_env.Environment):
    """A ``dm_env.Environment`` view of one Gymnasium scraping env (see the module doc).

    Usually built by :func:`load`. The observation, action, reward and episode end are
    the Gymnasium env's; one ``step`` is one Gymnasium step (one 100 Hz tactile period,
    0.01 s of simulated time, for the step-wise ids; the whole skill for the episodic
    id).

    Parameters
    ----------
    gym_env : gymnasium.Env
        The env to adapt; this object owns it (:meth:`close` closes it). Its action
        space must be a ``Box`` and its observation space a ``Box`` or ``Dict`` of them.
    seed : int, optional
        Seed of the first episode (Gymnasium ``reset(seed=seed)``); later episodes
        continue the env's RNG stream. None: fresh entropy.
    reset_options : mapping, optional
        ``options`` of every Gymnasium ``reset``, e.g. ``{"roll_deg": 5.0}`` [deg].

    Attributes
    ----------
    gym_env : gymnasium.Env
        The underlying env (e.g. for ``render()`` or ``unwrapped.privileged_state()``).
    gym_info : dict
        The Gymnasium ``info`` of the latest reset or step (empty before the first).
    """

    def __init__(self, gym_env: gym.Env, *, seed: int | None = None,
                 reset_options: Mapping[str, Any] | None = None) -> None:
        if not isinstance(gym_env.action_space, spaces.Box):
            raise TypeError(f"action_space={gym_env.action_space!r} is not supported; "
                            "allowed: gymnasium.spaces.Box")
        self.gym_env = gym_env
        self._observation_spec = spec_from_space(gym_env.observation_space,
                                                 name="observation")
        self._action_spec = spec_from_space(gym_env.action_space, name="action")
        self._seed = seed
        self._reset_options = dict(reset_options or {})
        self._needs_reset = True
        self._closed = False
        self.gym_info: dict[str, Any] = {}

    # ------------------------------------------------------------------ dm_env API
    def reset(self) -> dm_env.TimeStep:
        """Start a new episode.

        Returns
        -------
        dm_env.TimeStep
            ``StepType.FIRST``, reward and discount None, the first observation.
        """
        seed, self._seed = self._seed, None  # only the first episode is reseeded
        options = dict(self._reset_options) or None
        obs, info = self.gym_env.reset(seed=seed, options=options)
        self.gym_info = info
        self._needs_reset = False
        return dm_env.restart(obs)

    def step(self, action: Any) -> dm_env.TimeStep:
        """Advance one Gymnasium step, or start an episode if none is running.

        Parameters
        ----------
        action : array_like
            Conforming to :meth:`action_spec` (values outside [-1, 1] are clipped and
            counted by the Gymnasium env; NaN or inf raise its ``ValueError``). Ignored
            when the call starts a new episode.

        Returns
        -------
        dm_env.TimeStep
            FIRST (new episode), MID (discount 1.0) or LAST: discount 0.0 when the task
            terminated, 1.0 when it was truncated.
        """
        if self._needs_reset:
            return self.reset()
        obs, reward, terminated, truncated, info = self.gym_env.step(action)
        self.gym_info = info
        reward = float(reward)
        if terminated:
            self._needs_reset = True
            return dm_env.termination(reward, obs)
        if truncated:
            self._needs_reset = True
            return dm_env.truncation(reward, obs, discount=1.0)
        return dm_env.transition(reward, obs, discount=1.0)

    def observation_spec(self) -> Any:
        """``BoundedArray`` of the Gymnasium ``Box`` (flat, shape (43,), float32), or a
        ``dict`` of them for ``obs_mode="dict"`` (see ``TiltBoardScrapingEnv``)."""
        return self._observation_spec

    def action_spec(self) -> specs.BoundedArray:
        """``BoundedArray`` of shape (n,), float32, in [-1, 1] (n = 1, 3 or 6 by coupling)."""
        return self._action_spec

    def reward_spec(self) -> specs.Array:
        """Scalar float64 reward (the Gymnasium reward, dimensionless)."""
        return specs.Array(shape=(), dtype=np.float64, name="reward")

    def discount_spec(self) -> specs.BoundedArray:
        """Scalar float64 discount in [0, 1]."""
        return specs.BoundedArray(shape=(), dtype=np.float64, minimum=0.0, maximum=1.0,
                                  name="discount")

    def close(self) -> None:
        """Close the Gymnasium env (idempotent)."""
        if not self._closed:
            self._closed = True
            self.gym_env.close()


def load(env_id: str = DEFAULT_ENV_ID, *, seed: int | None = None,
         roll_deg: float | None = None, pitch_deg: float | None = None,
         **task_kwargs: Any) -> ScrapingEnvironment:
    """The scraping task as a ``dm_env.Environment``.

    Parameters
    ----------
    env_id : str, default "asm_envs/TiltBoardScraping-v2"
        One of :data:`asm_envs.ENV_IDS`, e.g. ``"asm_envs/TiltBoardScrapingPrim3-v2"`` for
        primitive-3-only episodes (equivalently ``episode_primitives=(3,)``).
    seed : int, optional
        Non-negative seed of the first episode; later episodes continue the env's RNG
        (see the module doc). None: not reproducible.
    roll_deg, pitch_deg : float, optional
        Fixed board roll / pitch of every episode [deg], within [-20, 20]; passed as the
        Gymnasium ``reset(options=...)`` (the env still draws, then overrides, its
        random tilt, so seeding is unchanged). None: drawn from the env's tilt
        distribution (``roll_range_deg``, ``settings_deg``, ``pitch_range_deg``).
    **task_kwargs
        Keyword arguments of ``gymnasium.make(env_id, ...)``: the env's own (e.g.
        ``obs_mode="dict"``, ``coupling="orientation"``, ``roll_range_deg=(0, 5)``; see
        ``asm_envs.envs.TiltBoardScrapingEnv``) and ``gymnasium.make``'s (e.g.
        ``max_episode_steps``). Unknown names raise the ``TypeError`` of
        ``gymnasium.make``; bad values the env's ``ValueError``.

    Returns
    -------
    ScrapingEnvironment
        Owns the Gymnasium env; call ``close()`` (or use it as a context manager).
    """
    check_choice("env_id", env_id, ENV_IDS)
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))
                             or seed < 0):
        raise ValueError(f"seed={seed!r} is out of range; allowed: None or an integer >= 0")
    options: dict[str, float] = {}
    for name, value in (("roll_deg", roll_deg), ("pitch_deg", pitch_deg)):
        if value is not None:
            options[name] = check_finite(name, value, low=-TILT_LIMIT_DEG, high=TILT_LIMIT_DEG)
    env = gym.make(env_id, **task_kwargs)
    try:
        return ScrapingEnvironment(env, seed=None if seed is None else int(seed),
                                   reset_options=options)
    except BaseException:
        env.close()
        raise
