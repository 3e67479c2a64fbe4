"""The soak's episodes: which policy, tilt and seeds each one gets, from the master seed alone."""

from __future__ import annotations

from typing import Any

import numpy as np

from asm_envs.constants import TILT_LIMIT_DEG

__all__ = ["ENV_ID", "POLICIES", "episode_plan"]

#: The env the soak runs by default.
ENV_ID = "asm_envs/TiltBoardScraping-v2"
#: The policies the episodes cycle through, in this order.
POLICIES = ("random", "nominal", "oracle")


def episode_plan(seed: int, index: int) -> dict[str, Any]:
    """Policy, tilt [deg] and env seed of episode ``index`` (from ``SeedSequence``).

    Parameters
    ----------
    seed : int
        The soak's master seed.
    index : int
        The episode's number, from 0.

    Returns
    -------
    dict
        ``index``, ``policy`` (``POLICIES[index % 3]``), ``roll_deg`` and ``pitch_deg``
        (uniform in [-20, 20] deg), ``env_seed`` and ``action_seed`` (the random policy's
        actions), all drawn from ``SeedSequence([seed, index])``: an episode does not
        depend on how many run at once or in which order they finish.
    """
    ss = np.random.SeedSequence([int(seed), int(index)])
    rng = np.random.default_rng(ss)
    roll, pitch = rng.uniform(-TILT_LIMIT_DEG, TILT_LIMIT_DEG, 2).tolist()
    return {"index": int(index), "policy": POLICIES[index % len(POLICIES)],
            "roll_deg": float(roll), "pitch_deg": float(pitch),
            "env_seed": int(rng.integers(2**31)), "action_seed": int(rng.integers(2**31))}
