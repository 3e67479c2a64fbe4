"""Where one env step's time goes: cProfile over whole episodes, per piece and per step.

:func:`profile_env_steps` runs episodes of an env id at one tilt with zero action, profiles
only the ``env.step`` calls (resets are outside the profile), and divides each function's
own time (``tottime``) and call count by the number of env steps. It also times the same
episodes without the profiler, since cProfile's per-call cost inflates the small Python
calls it is meant to expose: read the table for where the calls are and how many, and
the unprofiled figure for the cost. The module needs only the standard library,
gymnasium and the registered ids, so the same file profiles an older checkout too.

:func:`format_profile_table` renders the result as Markdown.
"""

from __future__ import annotations

import cProfile
import os
import platform
import pstats
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import asm_envs  # noqa: F401  (registers the ids)
from asm_envs.atomic import atomic_write_json, atomic_write_text

__all__ = ["format_profile_table", "profile_env_steps", "write_profile"]


def _episode_steps(env: gym.Env, seed: int, roll_deg: float,
                   profiler: cProfile.Profile | None) -> tuple[int, float]:
    """One zero-action episode; (env steps, wall time of its steps [s])."""
    env.reset(seed=seed, options={"roll_deg": roll_deg})
    space = env.action_space
    assert space.shape is not None  # a Box
    action = np.zeros(space.shape, dtype=space.dtype)
    n, done, wall = 0, False, 0.0
    while not done:
        t0 = time.perf_counter()
        if profiler is not None:
            profiler.enable()
        _, _, terminated, truncated, _ = env.step(action)
        if profiler is not None:
            profiler.disable()
        wall += time.perf_counter() - t0
        n += 1
        done = terminated or truncated
    return n, wall


def _where(file: str, line: int, name: str) -> str:
    """``asm_envs/sim/simulator.py:638(step)``, or the builtin's name."""
    if file == "~":
        return name
    for root in ("asm_envs", "feedback_models", "site-packages"):
        if f"{os.sep}{root}{os.sep}" in file:
            file = file[file.index(f"{os.sep}{root}{os.sep}") + 1:]
            break
    return f"{file}:{line}({name})"


def profile_env_steps(env_id: str = "asm_envs/TiltBoardScrapingPrim3-v2", *,
                      roll_deg: float = 10.0, episodes: int = 3, seed: int = 0,
                      top: int = 25) -> dict[str, Any]:
    """Profile the env steps of ``episodes`` zero-action episodes at ``roll_deg``.

    Parameters
    ----------
    env_id : str
        A registered id (default: primitive 3, the scrape).
    roll_deg : float
        Board roll [deg].
    episodes : int
        Profiled episodes (>= 1), after one warm-up episode; then as many unprofiled.
    seed : int
        Seed of the first episode; episode ``i`` uses ``seed + i``.
    top : int
        Rows of the table, by own time.

    Returns
    -------
    dict
        ``env_steps``, ``us_per_step`` (unprofiled, median over the episodes),
        ``us_per_step_profiled``, ``calls_per_step`` (every Python-visible call) and
        ``rows``: per function ``where``, ``own_us_per_step``, ``cum_us_per_step``,
        ``calls_per_step``, by own time.
    """
    if episodes < 1 or top < 1:
        raise ValueError(f"episodes={episodes!r}, top={top!r}: both must be >= 1")
    env = gym.make(env_id)
    try:
        _episode_steps(env, seed, roll_deg, None)  # warm-up: numba, caches, the lead-in
        plain = [_episode_steps(env, seed + i, roll_deg, None) for i in range(episodes)]
        profiler = cProfile.Profile()
        steps, wall = 0, 0.0
        for i in range(episodes):
            n, w = _episode_steps(env, seed + i, roll_deg, profiler)
            steps, wall = steps + n, wall + w
    finally:
        env.close()
    stats = pstats.Stats(profiler)
    raw: dict[tuple[str, int, str], tuple[int, int, float, float, Any]]
    raw = stats.stats  # type: ignore[attr-defined]
    rows = [{"where": _where(*key), "own_us_per_step": 1e6 * tt / steps,
             "cum_us_per_step": 1e6 * ct / steps, "calls_per_step": nc / steps}
            for key, (_, nc, tt, ct, _) in raw.items()]
    rows.sort(key=lambda r: -r["own_us_per_step"])
    return {
        "env_id": env_id, "roll_deg": roll_deg, "episodes": episodes, "seed": seed,
        "env_steps": steps,
        "us_per_step": float(np.median([1e6 * w / n for n, w in plain])),
        "us_per_step_profiled": 1e6 * wall / steps,
        "calls_per_step": sum(r["calls_per_step"] for r in rows),
        "rows": rows[:top],
        "machine": {"python": platform.python_version(), "cpu_count": os.cpu_count(),
                    "load_1min": os.getloadavg()[0]},
    }


def format_profile_table(result: dict[str, Any]) -> str:
    """The profile as Markdown: the headline numbers, then the rows."""
    lines = [f"{result['env_id']} at {result['roll_deg']:g} deg, zero action, "
             f"{result['env_steps']} profiled env steps: {result['us_per_step']:.0f} us per "
             f"step unprofiled (median episode), {result['us_per_step_profiled']:.0f} us "
             f"profiled, {result['calls_per_step']:.0f} calls per step "
             f"(load {result['machine']['load_1min']:.2f})", "",
             "| function | own us/step | cum us/step | calls/step |", "|---|---|---|---|"]
    lines += [f"| `{r['where']}` | {r['own_us_per_step']:.1f} | {r['cum_us_per_step']:.1f} | "
              f"{r['calls_per_step']:.2f} |" for r in result["rows"]]
    return "\n".join(lines)


def write_profile(out: str | os.PathLike[str], result: dict[str, Any]) -> tuple[Path, Path]:
    """``out/results.json`` and ``out/table.md``, atomically; their paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_json(out / "results.json", result)
    atomic_write_text(out / "table.md", format_profile_table(result) + "\n")
    return out / "results.json", out / "table.md"
