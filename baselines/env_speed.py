"""The SB3 rows of ``asm-envs bench env``: PPO and SAC training steps/s, ours against Pendulum.

:func:`rl_probe` is the env benchmark's ``rl_probe`` (``--rl-steps``, 0 skips it);
:func:`baselines.speed.speed_probe` measures the same pair with ``n_steps=256``, this
probe keeps the issue's ``n_steps=1024`` and also trains PPO on the code path before
issue 15 (:func:`asm_envs.studies.env_speed.make_reference_env`).
"""

from __future__ import annotations

import time
from typing import Any

import gymnasium as gym

from asm_envs.studies.env_speed import PRIM3_ID, make_reference_env

__all__ = ["rl_probe"]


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
        ``reference_steps_per_s`` and ``speedup_over_reference``.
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
            envs.append(("reference", ""))
        for key, eid in envs:
            env = make_reference_env() if key == "reference" else gym.make(eid)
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
    return out
