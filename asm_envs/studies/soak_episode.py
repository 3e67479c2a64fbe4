"""One soak episode: run it whatever happens, and record everything that went wrong."""

from __future__ import annotations

import math
import time
import traceback
import warnings
from typing import Any

import gymnasium as gym
import numpy as np

import asm_envs  # noqa: F401  (registers the ids)
from asm_envs.envs import make_policy

__all__ = ["finite_info", "finite_obs", "run_episode"]


def finite_info(info: dict[str, Any]) -> bool:
    """Whether every numeric value of an ``info`` dict (scalars and float arrays) is finite."""
    for value in info.values():
        if isinstance(value, (bool, np.bool_)):
            continue
        if isinstance(value, (int, float, np.number)) and not math.isfinite(float(value)):
            return False
        if isinstance(value, np.ndarray) and value.dtype.kind == "f" \
                and not np.isfinite(value).all():
            return False
    return True


def finite_obs(obs: Any) -> bool:
    """Whether an observation (an array, or a dict of arrays) is finite everywhere."""
    if isinstance(obs, dict):
        return all(bool(np.isfinite(v).all()) for v in obs.values())
    return bool(np.isfinite(obs).all())


def run_episode(env: gym.Env, plan: dict[str, Any]) -> dict[str, Any]:
    """Run one episode of ``plan`` on ``env``; never raises (exceptions are recorded).

    Parameters
    ----------
    env : gymnasium.Env
        A scraping env (Box action space; ``info`` with ``sim_unstable``, ``tool_lost``,
        ``tool_slip_mm``, ``is_success`` and ``paint_removed``).
    plan : dict
        From :func:`asm_envs.studies.soak_plan.episode_plan`.

    Returns
    -------
    dict
        The plan plus ``steps``, ``wall_s`` [s], ``exception`` (``"Type: message"`` or
        None; with ``traceback`` when not None), ``nonfinite``, ``sim_unstable``,
        ``tool_lost``, ``tool_slip_mm`` [mm], ``terminated``, ``truncated``, ``success``,
        ``paint_removed`` [fraction], ``episode_return`` (None if not finite) and
        ``warnings`` (every one raised, as ``"Category: message"``).
    """
    rec: dict[str, Any] = {**plan, "steps": 0, "wall_s": 0.0, "exception": None,
                           "nonfinite": False, "sim_unstable": False, "tool_lost": False,
                           "tool_slip_mm": 0.0, "terminated": False, "truncated": False,
                           "success": False, "paint_removed": 0.0, "episode_return": 0.0,
                           "warnings": []}
    rng = np.random.default_rng(plan["action_seed"])
    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")  # count every occurrence, not the first per place
        try:
            obs, info = env.reset(seed=plan["env_seed"], options={
                "roll_deg": plan["roll_deg"], "pitch_deg": plan["pitch_deg"]})
            nonfinite = not (finite_obs(obs) and finite_info(info))
            space = env.action_space
            shape = space.shape
            assert shape is not None  # a Box
            policy = None if plan["policy"] == "random" else make_policy(plan["policy"], env)
            total = 0.0
            while True:
                if policy is None:
                    action = rng.uniform(-1.0, 1.0, shape).astype(np.float32)
                else:
                    action = policy(obs, info)
                obs, reward, terminated, truncated, info = env.step(action)
                rec["steps"] += 1
                total += float(reward)
                nonfinite |= not (math.isfinite(float(reward)) and finite_obs(obs)
                                  and finite_info(info))
                if terminated or truncated:
                    break
            rec.update(nonfinite=bool(nonfinite), sim_unstable=bool(info["sim_unstable"]),
                       tool_lost=bool(info["tool_lost"]),
                       tool_slip_mm=float(info["tool_slip_mm"]),
                       terminated=bool(terminated), truncated=bool(truncated),
                       success=bool(info["is_success"]),
                       paint_removed=float(info["paint_removed"]),
                       episode_return=total if math.isfinite(total) else None)
        except Exception as exc:  # a soak counts failures; it must not stop at the first
            rec["exception"] = f"{type(exc).__name__}: {exc}"
            rec["traceback"] = traceback.format_exc(limit=8)
    rec["wall_s"] = time.perf_counter() - t0
    rec["warnings"] = [f"{w.category.__name__}: {w.message}" for w in caught]
    return rec
