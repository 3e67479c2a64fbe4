"""The soak's processes: each builds one env, runs episodes in it and records its memory.

With one worker the episodes run in this process; with more, in a pool of spawned
processes (a clean interpreter each: no forked MuJoCo or GL state). Each process keeps its
resident set size after its env is built, after its first episode (one-time caches: the
settled grasp, JIT kernels) and after its latest one; the growth from the first episode
to the end is what a leak would show.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import resource
import sys
from collections.abc import Iterator
from typing import Any

import gymnasium as gym

from asm_envs.studies.soak_episode import run_episode

__all__ = ["rss_mb", "run_episodes"]


def rss_mb() -> float:
    """Resident set size of this process [MiB] (peak RSS where /proc is missing)."""
    try:
        with open("/proc/self/statm") as f:
            pages = int(f.read().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError, IndexError):
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        # kilobytes on Linux, bytes on macOS
        return peak / (2**20 if sys.platform == "darwin" else 2**10)


_ENV: gym.Env | None = None
_MEMORY: dict[str, float] = {}


def _worker_init(env_id: str) -> None:
    global _ENV
    _ENV = gym.make(env_id)
    _MEMORY.clear()
    _MEMORY["rss_start_mb"] = rss_mb()


def _worker_run(task: tuple[str, dict[str, Any]]) -> dict[str, Any]:
    """Run one episode in this process's env (rebuilt after an exception)."""
    global _ENV
    env_id, plan = task
    if _ENV is None:
        _worker_init(env_id)
    assert _ENV is not None
    rec = run_episode(_ENV, plan)
    if rec["exception"] is not None:  # the env may be in any state: start afresh
        _ENV.close()
        _ENV = gym.make(env_id)
    now = rss_mb()
    _MEMORY.setdefault("rss_after_first_mb", now)
    _MEMORY["rss_end_mb"] = now
    rec["pid"] = os.getpid()
    rec["memory"] = dict(_MEMORY)
    return rec


def run_episodes(env_id: str, plans: list[dict[str, Any]], workers: int
                 ) -> Iterator[dict[str, Any]]:
    """Run every plan's episode; yield the records as they finish.

    Parameters
    ----------
    env_id : str
        The env to run (``gym.make``).
    plans : list of dict
        From :func:`asm_envs.studies.soak_plan.episode_plan`.
    workers : int
        Processes running episodes: 1 runs them in this process, in order; more run them
        in a pool of spawned processes, in the order they finish.

    Yields
    ------
    dict
        :func:`~asm_envs.studies.soak_episode.run_episode`'s record plus ``pid`` and
        ``memory`` (its process's ``rss_start_mb``, ``rss_after_first_mb`` and
        ``rss_end_mb`` so far [MiB]).
    """
    tasks = [(env_id, p) for p in plans]
    if workers == 1:
        _worker_init(env_id)
        try:
            for task in tasks:
                yield _worker_run(task)
        finally:
            if _ENV is not None:
                _ENV.close()
        return
    # spawn: a clean interpreter per worker (no forked MuJoCo or GL state)
    ctx = mp.get_context("spawn")
    with ctx.Pool(workers, initializer=_worker_init, initargs=(env_id,)) as pool:
        yield from pool.imap_unordered(_worker_run, tasks, chunksize=1)
