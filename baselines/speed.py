"""Training steps per second of SB3 PPO and SAC on our env against Gymnasium's Pendulum-v1.

The same algorithm, network ([64, 64] MLP) and number of steps on both envs, side by side
in one process, so that the ratio is measured under the same machine load.
"""

from __future__ import annotations

import time
from typing import Any

__all__ = ["speed_probe"]


def speed_probe(steps: int = 2048, *, env_id: str = "asm_envs/TiltBoardScrapingPrim3-v2",
                seed: int = 0) -> dict[str, Any]:
    """Steps per second of PPO and SAC training on ``env_id`` and on Pendulum-v1.

    Parameters
    ----------
    steps : int
        Training timesteps per (algorithm, env).
    env_id : str
    seed : int

    Returns
    -------
    dict
        ``{algo: {"ours_steps_per_s", "pendulum_steps_per_s", "ratio"}}`` with ratio =
        Pendulum's rate / ours (1 = the env costs nothing extra).
    """
    import gymnasium as gym
    from stable_baselines3 import PPO, SAC

    import asm_envs  # noqa: F401

    from .common import set_torch_threads

    set_torch_threads(1)
    out: dict[str, Any] = {"steps": int(steps), "env_id": env_id}
    for name, cls, kw in (("ppo", PPO, {"n_steps": 256, "batch_size": 64}),
                          ("sac", SAC, {"learning_starts": 100, "batch_size": 128})):
        rates = {}
        for key, eid in (("ours", env_id), ("pendulum", "Pendulum-v1")):
            env = gym.make(eid)
            model = cls("MlpPolicy", env, policy_kwargs={"net_arch": [64, 64]}, seed=seed,
                        device="cpu", verbose=0, **kw)
            t0 = time.perf_counter()
            model.learn(total_timesteps=int(steps))
            rates[key] = int(steps) / (time.perf_counter() - t0)
            env.close()
        out[name] = {"ours_steps_per_s": rates["ours"],
                     "pendulum_steps_per_s": rates["pendulum"],
                     "ratio": rates["pendulum"] / rates["ours"]}
    return out
