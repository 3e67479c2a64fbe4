"""The scraping simulator's speed: real-time factor and per-step overhead over raw physics.

Measured in one run on one core:

* ``real_time_factor``: simulated time / wall time of full corrected demo episodes
  (simulator + controllers + tactile + paint + scripted teacher + recording), median.
* ``step_us``: one 300 Hz :meth:`ScrapingSim.step` during steady scraping, median over
  blocks of steps.
* ``raw_us``: ``mujoco.mj_step(model, data, n_substeps)`` for the same model, the same
  substeps and the same trajectory (the PD targets the facade computed, replayed from the
  same snapshot), median over interleaved blocks.
* ``overhead_ratio`` = ``step_us / raw_us``.
* ``physics_bound_rtf``: simulated time / time spent inside ``mj_step`` over the same full
  episodes (MuJoCo's own ``mjTIMER_STEP``), median: the real-time factor the episodes
  would reach if every line of Python cost nothing. ``physics_us`` breaks one physics step
  down by MuJoCo's stage timers (collision, constraint solver, ...), episode mean.

``asm-envs bench sim`` calls :func:`bench_sim` and prints :func:`format_sim_table`.
"""

from __future__ import annotations

import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from asm_envs.atomic import atomic_write_json
from asm_envs.demos import nominal_trajectory
from asm_envs.demos.timing import EpisodeTiming, time_corrected_demo
from asm_envs.sim import ScrapingSim

__all__ = ["RESULTS_VERSION", "TARGET_RTF_SHARE", "bench_episodes", "bench_sim",
           "bench_steps", "episode_summary", "format_sim_table"]

RESULTS_VERSION = 2
#: Target of ``real_time_factor / physics_bound_rtf`` (issue 15).
TARGET_RTF_SHARE = 0.9


def episode_summary(runs: list[EpisodeTiming], n_substeps: int) -> dict[str, Any]:
    """Medians over episodes of the RTF, its physics bound, their ratio, Python per step.

    Parameters
    ----------
    runs : list of EpisodeTiming
    n_substeps : int
        Physics steps per control step.

    Returns
    -------
    dict
        ``real_time_factor``, ``physics_bound_rtf``, ``rtf_over_physics_bound``,
        ``python_us_per_control_step`` (wall time outside ``mj_step`` per control step
        [us]), and the per-episode RTFs and bounds.
    """
    rtf = [r.rtf for r in runs]
    phys = [r.physics_bound_rtf for r in runs]
    py_us = [(r.wall_s - r.stage_s["step"]) / (r.n_physics_steps / n_substeps) * 1e6
             for r in runs]
    return {"real_time_factor": float(np.median(rtf)),
            "physics_bound_rtf": float(np.median(phys)),
            "rtf_over_physics_bound": float(np.median([a / b for a, b in zip(rtf, phys,
                                                                             strict=True)])),
            "python_us_per_control_step": float(np.median(py_us)),
            "rtf_per_episode": rtf, "physics_bound_rtf_per_episode": phys}


def bench_episodes(sim: ScrapingSim, n: int, reference: ScrapingSim | None = None
                   ) -> tuple[list[EpisodeTiming], list[EpisodeTiming], dict[str, float]]:
    """Time ``n`` corrected demo episodes at 5 deg, alternating with ``reference``'s.

    Returns
    -------
    runs : list of EpisodeTiming
        The episodes of ``sim``.
    ref_runs : list of EpisodeTiming
        The same episodes on ``reference`` (empty without one), each run right after
        ``sim``'s, so that load changes hit both alike.
    stage_us : dict of str to float
        Mean time per physics step of MuJoCo's stage timers [us], over ``sim``'s episodes.
    """
    runs, ref_runs = [], []
    for seed in range(n):
        runs.append(time_corrected_demo(sim, 5.0, seed))
        if reference is not None:
            ref_runs.append(time_corrected_demo(reference, 5.0, seed))
    n_steps = sum(r.n_physics_steps for r in runs)
    stage_us = {k: sum(r.stage_s[k] for r in runs) / n_steps * 1e6 for k in runs[0].stage_s}
    return runs, ref_runs, stage_us


def bench_steps(sim: ScrapingSim, blocks: int, block: int) -> tuple[list[float], list[float]]:
    """Per-step times [us] of ``ScrapingSim.step`` and raw ``mj_step`` in interleaved blocks.

    Both start each block from the same snapshot in the middle of the stroke, so they see
    the same contacts.
    """
    plan = nominal_trajectory(sim.geometry, sim.dt)
    b1, b2 = plan.boundaries
    sim.reset(roll_deg=5.0, seed=0)
    k_mid = b2 + (plan.n_steps - b2) // 3
    for k in range(k_mid):
        sim.step(plan(k), force_control=k >= b1, roll_compliance=False)
    m, d = sim.model, sim.data
    snap = mujoco.MjData(m)
    mujoco.mj_copyData(snap, m, d)
    poses = [plan(k) for k in range(k_mid, k_mid + block)]
    step_us, raw_us = [], []
    nsub = sim.n_substeps
    # Record the PD targets the facade computes in one block, then replay them through raw
    # mj_step: same model, substeps, trajectory and contacts; only the Python differs.
    mujoco.mj_copyData(d, m, snap)
    ctrls = []
    for p in poses:
        sim.step(p, force_control=True, roll_compliance=False)
        ctrls.append(d.ctrl.copy())
    for _ in range(blocks):
        mujoco.mj_copyData(d, m, snap)
        t0 = time.perf_counter()
        for p in poses:
            sim.step(p, force_control=True, roll_compliance=False)
        step_us.append((time.perf_counter() - t0) / block * 1e6)
        mujoco.mj_copyData(d, m, snap)
        ctrl = d.ctrl
        t0 = time.perf_counter()
        for c in ctrls:
            ctrl[:] = c
            mujoco.mj_step(m, d, nsub)
        raw_us.append((time.perf_counter() - t0) / block * 1e6)
    return step_us, raw_us


def bench_sim(out: str | os.PathLike[str], *, episodes: int = 5, blocks: int = 40,
              block_steps: int = 150, compare_numpy: bool = True) -> dict[str, Any]:
    """Time the simulator (episodes, then blocks of steps); write ``out/results.json``.

    Parameters
    ----------
    out : path-like
        Output directory.
    episodes : int
        Full episodes to time, >= 1 (after one warm-up episode).
    blocks, block_steps : int
        Interleaved timing blocks and control steps per block, >= 1.
    compare_numpy : bool
        Also time the episodes on the numpy reference path (when the numba kernels are
        on), alternating with the compiled ones.

    Returns
    -------
    dict
        The results document (``version`` :data:`RESULTS_VERSION`).
    """
    sim = ScrapingSim()
    reference = ScrapingSim(compiled=False) if compare_numpy and sim.compiled else None
    for s in (sim, reference):
        if s is not None:
            s.reset(seed=0)  # settle the grasp once, outside the timings
            time_corrected_demo(s, 5.0, 0)  # warm-up: numba's first calls, caches
    runs, ref_runs, stage_us = bench_episodes(sim, episodes, reference)
    summary = episode_summary(runs, sim.n_substeps)
    step_us, raw_us = bench_steps(sim, blocks, block_steps)
    step_med = float(np.median(step_us))
    raw_med = float(np.median(raw_us))
    numpy_path = None
    if ref_runs:
        numpy_path = episode_summary(ref_runs, sim.n_substeps)
        numpy_path["kernel_speedup_of_python"] = (numpy_path["python_us_per_control_step"]
                                                  / summary["python_us_per_control_step"])
    results = {
        "version": RESULTS_VERSION,
        "compiled": sim.compiled,
        "real_time_factor": summary["real_time_factor"],
        "overhead_ratio": step_med / raw_med,
        "physics_bound_rtf": summary["physics_bound_rtf"],
        "rtf_over_physics_bound": summary["rtf_over_physics_bound"],
        "python_us_per_control_step": summary["python_us_per_control_step"],
        "numpy_path": numpy_path,
        "physics_us": stage_us,
        "contacts_in_stroke": int(sim.data.ncon),
        "constraint_rows_in_stroke": int(sim.data.nefc),
        "step_us": step_med,
        "raw_mj_step_us": raw_med,
        "raw_us_per_physics_step": raw_med / sim.n_substeps,
        "python_us_per_step": step_med - raw_med,
        "n_substeps": sim.n_substeps,
        "timestep_s": float(sim.model.opt.timestep),
        "control_hz": sim.config.control_hz,
        "episodes": episodes,
        "rtf_per_episode": summary["rtf_per_episode"],
        "physics_bound_rtf_per_episode": summary["physics_bound_rtf_per_episode"],
        "targets": {"real_time_factor": ">= 60", "overhead_ratio": "<= 1.5",
                    "rtf_over_physics_bound": f">= {TARGET_RTF_SHARE}"},
        "mujoco": mujoco.__version__,
        "python": sys.version.split()[0],
        "machine": platform.machine(),
    }
    atomic_write_json(Path(out) / "results.json", results)
    return results


def format_sim_table(results: dict[str, Any]) -> str:
    """The metric / value / target table of :func:`bench_sim`'s results."""
    numpy_path = results["numpy_path"]
    step_med, raw_med = results["step_us"], results["raw_mj_step_us"]
    rows = [
        ("real_time_factor (median, full episodes)", f"{results['real_time_factor']:.1f}",
         ">= 60"),
        ("overhead_ratio (step / raw mj_step)", f"{results['overhead_ratio']:.2f}", "<= 1.5"),
        ("physics_bound_rtf (sim time / time in mj_step)",
         f"{results['physics_bound_rtf']:.1f}", ""),
        ("rtf / physics_bound_rtf (median episode)",
         f"{results['rtf_over_physics_bound']:.3f}", f">= {TARGET_RTF_SHARE}"),
        ("  python outside mj_step [us per control step]",
         f"{results['python_us_per_control_step']:.1f}", ""),
        *(() if numpy_path is None else (
            ("numpy path: rtf / physics_bound_rtf", f"{numpy_path['rtf_over_physics_bound']:.3f}",
             ""),
            ("numpy path: python [us per control step]",
             f"{numpy_path['python_us_per_control_step']:.1f}", ""),
            ("numpy path: real_time_factor", f"{numpy_path['real_time_factor']:.1f}", ""),
        )),
        *((f"  mj_step stage {k} [us per physics step]", f"{v:.1f}", "")
          for k, v in results["physics_us"].items()),
        ("ScrapingSim.step [us]", f"{step_med:.1f}", ""),
        (f"raw mj_step x{results['n_substeps']} [us]", f"{raw_med:.1f}", ""),
        ("python per step [us]", f"{step_med - raw_med:.1f}", ""),
    ]
    w = max(len(r[0]) for r in rows)
    lines = [f"{'metric':<{w}}  {'value':>8}  target"]
    lines += [f"{name:<{w}}  {val:>8}  {tgt}" for name, val, tgt in rows]
    return "\n".join(lines)
