"""The SB3 rows of ``asm-envs bench env``: PPO and SAC training steps/s, ours against Pendulum.

:func:`rl_probe` is the env benchmark's ``rl_probe`` (``--rl-steps``, 0 skips it);
:func:`baselines.speed.speed_probe` measures the same pair with ``n_steps=256``, this
probe keeps the issue's ``n_steps=1024`` and also trains PPO on the code path before
issue 15 (:func:`asm_envs.studies.env_speed.make_reference_env`), and the PPO bound of
issue 32: PPO's steps/s on a no-op env with our spaces and episode length
(:class:`NoOpScrapingEnv`), combined with our physics time per env step, resets included
(:func:`physics_s_per_step`): the rate PPO would reach if our Python cost nothing.
"""

from __future__ import annotations

import time
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from asm_envs.studies.env_speed import PRIM3_ID, make_reference_env, timed_zero_action_episode

__all__ = ["NoOpScrapingEnv", "physics_s_per_step", "rl_probe"]


class NoOpScrapingEnv(gym.Env):
    """An env with Prim3-v2's spaces and episode length that computes nothing.

    Parameters
    ----------
    like : gym.Env
        The env whose observation and action spaces it copies.
    episode_steps : int
        Steps per episode (then ``terminated``).
    """

    def __init__(self, like: gym.Env, episode_steps: int) -> None:
        self.observation_space = like.observation_space
        self.action_space = like.action_space
        self.episode_steps = int(episode_steps)
        self._obs = np.zeros(self.observation_space.shape, self.observation_space.dtype)
        self._t = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self._t = 0
        return self._obs.copy(), {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        self._t += 1
        return self._obs.copy(), 0.0, self._t >= self.episode_steps, False, {}


def physics_s_per_step(episodes: int, seed: int) -> tuple[float, int]:
    """Time inside ``mj_step`` per Prim3-v2 env step, resets (and their lead-in) included.

    MuJoCo's step timer (cleared by every simulator reset, so read at each episode's end)
    over ``episodes`` zero-action episodes at env-drawn tilts.

    Returns
    -------
    (float, int)
        Seconds of physics per env step, and the mean episode length [env steps].
    """
    env = gym.make(PRIM3_ID)
    inner: Any = env.unwrapped
    env.reset(seed=seed)  # the free-air probe and numba's first calls, not counted
    physics, steps = 0.0, 0
    for i in range(episodes):
        steps += len(timed_zero_action_episode(env, seed + 1 + i)[1])
        physics += float(inner.sim.data.timer[mujoco.mjtTimer.mjTIMER_STEP].duration)
    env.close()
    return physics / steps, round(steps / episodes)


def rl_probe(steps: int, sac_steps: int, seed: int) -> dict[str, Any]:
    """SB3 PPO and SAC training steps/s on Prim3-v2 and Pendulum-v1, side by side.

    PPO: ``MlpPolicy``, ``n_steps=1024``; SAC: ``MlpPolicy``, 100 warm-up steps; both
    with a ``[64, 64]`` network, on CPU, ``torch.set_num_threads(1)``. Per algorithm the
    envs train back to back, so the ratios see the same load. PPO also trains on
    :func:`~asm_envs.studies.env_speed.make_reference_env` (``reference_steps_per_s``):
    the speed-up of issue 15's changes, measured in the same run.

    Parameters
    ----------
    steps : int
        PPO training steps per env (< 1 skips PPO).
    sac_steps : int
        SAC training steps per env (< 1 skips SAC).
    seed : int

    Returns
    -------
    dict
        ``env_id``, ``peer`` and per algorithm run ``{"steps", "ours_steps_per_s",
        "pendulum_steps_per_s", "ratio"}`` (ratio = Pendulum's rate / ours), PPO also
        ``reference_steps_per_s``, ``speedup_over_reference`` and the bound:
        ``noop_steps_per_s``, ``physics_us_per_step``, ``bound_steps_per_s`` =
        ``1 / (1 / noop + physics)`` and ``share_of_bound`` = ours / bound.
    """
    from stable_baselines3 import PPO, SAC

    from baselines.common import set_torch_threads

    set_torch_threads(1)
    out: dict[str, Any] = {"env_id": PRIM3_ID, "peer": "Pendulum-v1"}
    algos: tuple[tuple[str, Any, int, dict[str, Any]], ...] = (
        ("ppo", PPO, steps, {"n_steps": 1024, "batch_size": 64}),
        ("sac", SAC, sac_steps, {"learning_starts": 100, "batch_size": 128}))
    for name, cls, n, kw in algos:
        if n < 1:
            continue
        rates = {}
        envs = [("ours", PRIM3_ID), ("pendulum", "Pendulum-v1")]
        if name == "ppo":
            envs += [("reference", ""), ("noop", "")]
            physics, episode_steps = physics_s_per_step(3, seed)
        for key, eid in envs:
            if key == "reference":
                env = make_reference_env()
            elif key == "noop":
                like = gym.make(PRIM3_ID)
                env = NoOpScrapingEnv(like, episode_steps)
                like.close()
            else:
                env = gym.make(eid)
            model = cls("MlpPolicy", env, policy_kwargs={"net_arch": [64, 64]}, seed=seed,
                        device="cpu", verbose=0, **kw)
            t0 = time.perf_counter()
            model.learn(total_timesteps=int(n))
            rates[key] = int(n) / (time.perf_counter() - t0)
            env.close()
        out[name] = {"steps": int(n), "ours_steps_per_s": rates["ours"],
                     "pendulum_steps_per_s": rates["pendulum"],
                     "ratio": rates["pendulum"] / rates["ours"]}
        if "reference" in rates:
            out[name]["reference_steps_per_s"] = rates["reference"]
            out[name]["speedup_over_reference"] = rates["ours"] / rates["reference"]
        if "noop" in rates:
            bound = 1.0 / (1.0 / rates["noop"] + physics)
            out[name].update(noop_steps_per_s=rates["noop"], physics_us_per_step=1e6 * physics,
                             bound_steps_per_s=bound, share_of_bound=rates["ours"] / bound)
    return out
