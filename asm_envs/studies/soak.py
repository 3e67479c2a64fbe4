"""The soak test of the scraping env: run the episodes, count, write ``results.json``.

``asm-envs soak`` calls :func:`run_soak` (under its output lock), then prints
:func:`~asm_envs.studies.soak_summary.format_table` and :func:`format_wall_line`. The
plan of each episode is :mod:`asm_envs.studies.soak_plan`'s, one episode is
:mod:`asm_envs.studies.soak_episode`'s, the processes are
:mod:`asm_envs.studies.soak_workers`' and the counts :mod:`asm_envs.studies.soak_summary`'s.
"""

from __future__ import annotations

import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

from tqdm.auto import tqdm

from asm_envs.atomic import atomic_write_json
from asm_envs.constants import TILT_LIMIT_DEG
from asm_envs.studies.soak_plan import ENV_ID, episode_plan
from asm_envs.studies.soak_summary import jsonable, memory_summary, summarize, warning_kinds
from asm_envs.studies.soak_workers import rss_mb, run_episodes

__all__ = ["RESULTS_FILE", "RESULTS_VERSION", "format_wall_line", "run_soak"]

#: Version of the results.json layout.
RESULTS_VERSION = 1
#: The results' file name, in the output directory.
RESULTS_FILE = "results.json"


def run_soak(out: str | os.PathLike[str], *, episodes: int, seed: int = 0, workers: int = 1,
             env_id: str = ENV_ID, progress: bool = True) -> dict[str, Any]:
    """Run ``episodes`` seeded episodes, count what went wrong, write ``out/results.json``.

    Parameters
    ----------
    out : path-like
        Output directory (``results.json`` is written there atomically, in strict JSON:
        non-finite floats as null).
    episodes : int
        Number of episodes (>= 1), cycling random, nominal, oracle.
    seed : int
        Master seed of the tilts, env seeds and random actions.
    workers : int
        Processes running episodes (1: this process).
    env_id : str
        The env to soak.
    progress : bool
        Show the progress bar.

    Returns
    -------
    dict
        What results.json holds: ``version``, ``env_id``, ``episodes``, ``seed``,
        ``workers``, ``tilt_range_deg``, ``wall_time_s`` [s], ``steps_per_s_wall``,
        ``summary`` (:func:`~asm_envs.studies.soak_summary.summarize`), ``memory``
        (:func:`~asm_envs.studies.soak_summary.memory_summary` plus this process's RSS at
        the start and the end [MiB]), ``warning_kinds``, ``python``, ``machine``,
        ``cpu_count`` and ``records`` (one per episode, by index); not yet made strict
        JSON (non-finite floats stay).
    """
    out = Path(out)
    plans = [episode_plan(seed, i) for i in range(episodes)]
    rss_main_start = rss_mb()
    t0 = time.perf_counter()
    records: list[dict[str, Any]] = []
    with tqdm(total=len(plans), desc="soak", unit="ep", disable=not progress) as bar:
        for rec in run_episodes(env_id, plans, workers):
            records.append(rec)
            bar.update(1)
            bar.set_postfix(exc=sum(r["exception"] is not None for r in records),
                            lost=sum(r["tool_lost"] for r in records),
                            unstable=sum(r["sim_unstable"] for r in records))
    wall = time.perf_counter() - t0
    records.sort(key=lambda r: r["index"])
    summary = summarize(records)
    memory = memory_summary(records)
    memory["main_rss_start_mb"] = rss_main_start
    memory["main_rss_end_mb"] = rss_mb()
    results = {
        "version": RESULTS_VERSION,
        "env_id": env_id,
        "episodes": episodes,
        "seed": seed,
        "workers": workers,
        "tilt_range_deg": {"roll": [-TILT_LIMIT_DEG, TILT_LIMIT_DEG],
                           "pitch": [-TILT_LIMIT_DEG, TILT_LIMIT_DEG]},
        "wall_time_s": wall,
        "steps_per_s_wall": summary["total"]["steps"] / wall if wall > 0 else 0.0,
        "summary": summary,
        "memory": memory,
        "warning_kinds": warning_kinds(records),
        "python": sys.version.split()[0],
        "machine": platform.machine(),
        "cpu_count": os.cpu_count(),
        "records": records,
    }
    atomic_write_json(out / RESULTS_FILE, jsonable(results), allow_nan=False)
    return results


def format_wall_line(results: dict[str, Any], out: str | os.PathLike[str]) -> str:
    """The last line of the soak's report: wall time, overall steps/s, where it wrote."""
    return (f"wall time {results['wall_time_s']:.1f} s, {results['steps_per_s_wall']:.0f} "
            f"steps/s overall ({results['workers']} worker(s)); wrote "
            f"{Path(out) / RESULTS_FILE}")
