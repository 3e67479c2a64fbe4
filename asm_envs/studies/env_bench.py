"""The env benchmark: every measurement of :mod:`asm_envs.studies.env_speed`, in order,
as one results document and its tables.

Measured in one run:

* ``env_steps_per_s``: ``TiltBoardScraping-v2`` steps per second over whole episodes at
  5 deg, median over the timed episodes (the oracle's actions of a recording episode are
  replayed, so no policy time is counted).
* ``overhead_ratio``: env time / raw ``mujoco.mj_step`` time for the same physics substeps
  over a whole episode, median over the episodes (env, simulator and raw blocks alternate,
  :func:`asm_envs.studies.env_speed.time_interleaved`); ``overhead_ratio_block_median``
  is the median of the per-block ratios; ``sim_only_overhead_ratio`` the same for the
  simulator facade alone.
* ``pusher_v5_steps_per_s``: Gymnasium's ``Pusher-v5`` with random actions.
* ``policies``: the reference ``nominal`` and ``oracle`` policies at the comparison's roll.
* ``async_vec_steps_per_s`` at 1 and 2 workers and their ratio ``async_vec_scaling``.
* ``entry_point_vec_steps_per_s`` of the ids' vector entry point (the envs in this
  process): 1 env, 2 envs in one thread, 2 envs on 2 threads; ``entry_point_vec_scaling``
  is 2 threads against 1 for the 2 envs.
* ``prim3_resets``: Prim3-v2 resets with and without the cached free-air prefix.
* ``reset_costs``: a Prim2-v2 and a Prim3-v2 reset against one of their env steps (ms).
* ``episodic_episodes_per_s``: ``TiltBoardScrapingEpisodic-v2`` episodes per second.
* ``rl_probe``: whatever the ``rl_probe`` callable returns (``asm-envs bench env`` passes
  ``baselines.env_speed.rl_probe``, SB3 PPO and SAC), or None.
"""

from __future__ import annotations

import os
import platform
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from asm_envs.atomic import atomic_write_json
from asm_envs.studies.env_speed import (
    ENV_ID,
    bench_async,
    bench_episodic,
    bench_prim3_resets,
    bench_pusher,
    bench_reset_costs,
    bench_vector_entry_point,
    compare_policies,
    record_episode,
    time_interleaved,
)

__all__ = ["RESULTS_VERSION", "TARGET_OVERHEAD", "TARGET_PPO_RATIO", "TARGET_VEC_SCALING",
           "bench_env", "format_env_tables"]

RESULTS_VERSION = 2
TARGET_OVERHEAD = 1.2
TARGET_PPO_RATIO = 1.5
TARGET_VEC_SCALING = 1.7


def bench_env(out: str | os.PathLike[str], *, episodes: int = 5, block_steps: int = 50,
              pusher_blocks: int = 20, vec_steps: int = 500, resets: int = 8,
              episodic_episodes: int = 3, roll_deg: float = 5.0, seed: int = 0,
              policy_roll_deg: float = 10.0, policy_episodes: int = 3,
              rl_probe: Callable[[], dict[str, Any]] | None = None) -> dict[str, Any]:
    """Run every env timing and write ``out/results.json`` atomically.

    Parameters
    ----------
    out : path-like
        Output directory.
    episodes : int
        Timed env episodes (replays of one recorded oracle episode).
    block_steps : int
        Env steps per timing block.
    pusher_blocks : int
        ``Pusher-v5`` timing blocks (500 steps each).
    vec_steps : int
        Async vector env steps, at 1 and at 2 workers.
    resets : int
        Timed Prim3 resets per lead-in mode.
    episodic_episodes : int
        Timed ``Episodic-v2`` episodes.
    roll_deg : float
        Board roll of the timed episodes [deg].
    seed : int
    policy_roll_deg : float
        Board roll of the nominal-vs-oracle comparison [deg].
    policy_episodes : int
        Episodes per policy in the comparison (seeds ``0 .. n-1``).
    rl_probe : callable, optional
        Called after the other timings; its dict is ``results["rl_probe"]`` (None when
        not given).

    Returns
    -------
    dict
        The results document (``version`` :data:`RESULTS_VERSION`).
    """
    env = gym.make(ENV_ID)
    actions, snaps, ctrl_blocks, calls, sim_seed = record_episode(
        env, seed, roll_deg, block_steps)
    sim_env = gym.make(ENV_ID)  # a second simulator for the facade-only replay
    per_episode = []
    for _ in range(episodes):
        per_episode.append(time_interleaved(env, sim_env, seed, roll_deg, sim_seed,
                                            actions, snaps, ctrl_blocks, calls, block_steps))
    sim_env.close()
    ep = np.array(per_episode)  # (episodes, 3, blocks): env, sim, raw seconds per env step
    step_s, sim_s, raw_s = (ep[:, i].ravel() for i in range(3))
    # whole-episode totals (all blocks weigh by their time), median over the episodes
    tot = ep.sum(axis=2)
    ratio_episodes = tot[:, 0] / tot[:, 2]
    sim_ratio_episodes = tot[:, 1] / tot[:, 2]
    ratio_blocks = step_s / raw_s
    policies = compare_policies(env, policy_roll_deg, range(policy_episodes))
    pusher = bench_pusher(pusher_blocks, 500, seed)
    vec1 = bench_async(vec_steps, seed, 1)
    vec2 = bench_async(vec_steps, seed, 2)
    ep1 = bench_vector_entry_point(vec_steps, seed, 1)
    ep2 = bench_vector_entry_point(vec_steps, seed, 2)
    ep2t = bench_vector_entry_point(vec_steps, seed, 2, threads=2)
    env.close()
    prim3 = bench_prim3_resets(resets, seed)
    reset_costs = bench_reset_costs(max(1, resets // 2), seed)
    episodic = bench_episodic(episodic_episodes, seed)
    rl = rl_probe() if rl_probe is not None else None

    step_med = float(np.median(step_s))
    raw_med = float(np.median(raw_s))
    inner: Any = env.unwrapped  # a TiltBoardScrapingEnv
    nsub = inner.sim.n_substeps * inner.substeps
    results = {
        "version": RESULTS_VERSION,
        "env_id": ENV_ID,
        "env_steps_per_s": float(np.median(ep.shape[2] / tot[:, 0])),
        "overhead_ratio": float(np.median(ratio_episodes)),
        "overhead_ratio_per_episode": ratio_episodes.tolist(),
        "overhead_ratio_block_median": float(np.median(ratio_blocks)),
        "overhead_ratio_block_range": [float(ratio_blocks.min()), float(ratio_blocks.max())],
        "pusher_v5_steps_per_s": float(np.median(pusher)),
        "async_vec2_steps_per_s": vec2,
        "async_vec_steps_per_s": {"1": vec1, "2": vec2},
        "async_vec_scaling": vec2 / vec1,
        "entry_point_vec_steps_per_s": {"1": ep1, "2": ep2, "2_threads": ep2t},
        "entry_point_vec_scaling": ep2t / ep2,
        "prim3_resets": prim3,
        "reset_costs": reset_costs,
        "episodic_episodes_per_s": episodic,
        "rl_probe": rl,
        "sim_only_overhead_ratio": float(np.median(sim_ratio_episodes)),
        "sim_only_overhead_ratio_block_median": float(np.median(sim_s / raw_s)),
        "env_step_us": step_med * 1e6,
        "sim_step_us_per_env_step": float(np.median(sim_s)) * 1e6,
        "raw_mj_step_us_per_env_step": raw_med * 1e6,
        "python_us_per_env_step": (step_med - raw_med) * 1e6,
        "physics_substeps_per_env_step": nsub,
        "policies": {"roll_deg": policy_roll_deg, **policies},
        "blocks": len(step_s),
        "block_steps": block_steps,
        "roll_deg": roll_deg,
        "targets": {"overhead_ratio": f"<= {TARGET_OVERHEAD}",
                    "rl_probe.ppo.ratio": f"<= {TARGET_PPO_RATIO}",
                    "async_vec_scaling": f">= {TARGET_VEC_SCALING}",
                    "entry_point_vec_scaling": f">= {TARGET_VEC_SCALING}"},
        "mujoco": mujoco.__version__,
        "gymnasium": gym.__version__,
        "python": sys.version.split()[0],
        "machine": platform.machine(),
        "cpu_count": os.cpu_count(),
    }
    atomic_write_json(Path(out) / "results.json", results)
    return results


def _rl_rows(rl: dict[str, Any]) -> list[tuple[str, str, str]]:
    rows = []
    for algo in ("ppo", "sac"):
        if algo in rl:
            r = rl[algo]
            rows += [
                (f"{algo.upper()} train steps/s, Prim3-v2", f"{r['ours_steps_per_s']:.0f}", ""),
                (f"{algo.upper()} train steps/s, Pendulum-v1",
                 f"{r['pendulum_steps_per_s']:.0f}", ""),
                (f"  {algo.upper()} ratio Pendulum / ours", f"{r['ratio']:.2f}",
                 f"<= {TARGET_PPO_RATIO}" if algo == "ppo" else ""),
            ]
            if "bound_steps_per_s" in r:
                rows += [
                    (f"{algo.upper()} bound: no-op env steps/s", f"{r['noop_steps_per_s']:.0f}",
                     ""),
                    ("  our physics per env step, resets counted [us]",
                     f"{r['physics_us_per_step']:.0f}", ""),
                    (f"  {algo.upper()} bound steps/s (our Python at zero cost)",
                     f"{r['bound_steps_per_s']:.0f}", ""),
                    (f"  {algo.upper()} share of the bound", f"{r['share_of_bound']:.2f}",
                     ">= 0.8"),
                ]
            if "reference_steps_per_s" in r:
                rows += [
                    (f"{algo.upper()} train steps/s, Prim3-v2 before (numpy sim, full "
                     "lead-in)", f"{r['reference_steps_per_s']:.0f}", ""),
                    (f"  {algo.upper()} speed-up over before",
                     f"{r['speedup_over_reference']:.2f}", ""),
                ]
    return rows


def format_env_tables(results: dict[str, Any]) -> str:
    """The metric / value / target table and the policies' table of :func:`bench_env`."""
    step_us, raw_us = results["env_step_us"], results["raw_mj_step_us_per_env_step"]
    vec = results["async_vec_steps_per_s"]
    vec1, vec2 = vec["1"], vec["2"]
    prim3 = results["prim3_resets"]
    rows = [
        ("env_steps_per_s (median episode)", f"{results['env_steps_per_s']:.0f}", ""),
        ("overhead_ratio (env / raw mj_step, episode)", f"{results['overhead_ratio']:.2f}",
         f"<= {TARGET_OVERHEAD}"),
        ("  ScrapingSim alone (sim / raw, episode)",
         f"{results['sim_only_overhead_ratio']:.2f}", ""),
        ("  median over blocks (env / raw)", f"{results['overhead_ratio_block_median']:.2f}",
         ""),
        ("env step [us] (median block)", f"{step_us:.0f}", ""),
        ("3 x ScrapingSim.step [us] (median block)",
         f"{results['sim_step_us_per_env_step']:.0f}", ""),
        (f"raw mj_step x{results['physics_substeps_per_env_step']} [us] (median block)",
         f"{raw_us:.0f}", ""),
        ("pusher_v5_steps_per_s (median block)", f"{results['pusher_v5_steps_per_s']:.0f}", ""),
        ("async vec steps/s, 1 worker", f"{vec1:.0f}", ""),
        ("async vec steps/s, 2 workers", f"{vec2:.0f}", ""),
        ("  scaling 2 / 1 workers", f"{vec2 / vec1:.2f}", f">= {TARGET_VEC_SCALING}"),
        ("vector entry point steps/s, 1 env",
         f"{results['entry_point_vec_steps_per_s']['1']:.0f}", ""),
        ("vector entry point steps/s, 2 envs, 1 thread",
         f"{results['entry_point_vec_steps_per_s']['2']:.0f}", ""),
        ("vector entry point steps/s, 2 envs, 2 threads",
         f"{results['entry_point_vec_steps_per_s']['2_threads']:.0f}", ""),
        ("  scaling 2 / 1 threads", f"{results['entry_point_vec_scaling']:.2f}",
         f">= {TARGET_VEC_SCALING}"),
        ("Prim3 reset [ms], free-air prefix (median)", f"{prim3['reset_s_fast'] * 1e3:.0f}",
         ""),
        ("Prim3 reset [ms], full lead-in (median)", f"{prim3['reset_s_full'] * 1e3:.0f}", ""),
        ("  reset speed-up", f"{prim3['reset_speedup']:.2f}", ""),
        ("Prim3 episode steps/s, resets counted",
         f"{prim3['episode_steps_per_s_with_resets']:.0f}", ""),
        *((f"{k} reset [ms] / env step [ms] (medians)",
           f"{v['reset_ms']:.0f} / {v['step_ms']:.2f}", f"= {v['reset_in_steps']:.0f} steps")
          for k, v in results["reset_costs"].items()),
        ("Episodic-v2 episodes/s", f"{results['episodic_episodes_per_s']:.2f}", ""),
    ]
    if results["rl_probe"] is not None:
        rows += _rl_rows(results["rl_probe"])
    w = max(len(r[0]) for r in rows)
    lines = [f"{'metric':<{w}}  {'value':>8}  target"]
    lines += [f"{name:<{w}}  {val:>8}  {tgt}" for name, val, tgt in rows]
    policies = results["policies"]
    n = policies["nominal"]["episodes"]
    lines.append(f"\npolicies at {policies['roll_deg']:g} deg ({n} episodes each)")
    lines.append(f"{'policy':<10}{'|mis| prim3 [deg]':>19}{'paint':>8}{'return':>9}"
                 f"{'success':>9}")
    for name in ("nominal", "oracle"):
        r = policies[name]
        lines.append(f"{name:<10}{r['mean_abs_misalignment_prim3_deg']:>19.2f}"
                     f"{r['paint_removed']:>8.3f}{r['return']:>9.2f}{r['success_rate']:>9.2f}")
    return "\n".join(lines)
