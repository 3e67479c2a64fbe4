"""The whole RL benchmark of a preset: demo PMNN, units, statistics, table, figures, record.

What ``asm-envs rl benchmark`` runs: :func:`run_rl_benchmark` resolves the demo PMNN
(:func:`baselines.pmnn.resolve_demo_pmnn`) when a method needs it, runs (or resumes) every
unit (:func:`baselines.benchmark.run_benchmark`), aggregates them with rliable
(:func:`baselines.stats.aggregate`) and writes ``OUT/results.json``, ``OUT/table.md``,
``OUT/curves.png`` and ``OUT/profiles.png``.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from asm_envs.atomic import atomic_write_json, atomic_write_text
from asm_envs.parallel import DEFAULT_BACKEND

from .benchmark import budgets_for, run_benchmark
from .common import set_torch_threads
from .config import get_preset
from .pmnn import resolve_demo_pmnn
from .registry import METHODS, get_method
from .stats import aggregate, format_table, plot_curves, plot_profiles

__all__ = ["default_reps", "run_rl_benchmark"]


def default_reps(preset_name: str) -> int:
    """Bootstrap replications of the statistics: 200 for ``smoke``, 2000 otherwise."""
    return 200 if preset_name == "smoke" else 2000


def run_rl_benchmark(preset_name: str, out: Path, *, methods: Sequence[str] | None = None,
                     pmnn: Path | None = None, dataset: Path | None = None,
                     cache: Path = Path("runs/baselines_cache"),
                     hyperparams: Path | None = None, backend: str = DEFAULT_BACKEND,
                     workers: int = 2, ray_address: str | None = None,
                     reps: int | None = None, curve_reps: int = 500, speed: bool = True,
                     progress: bool = True) -> dict[str, Any]:
    """Run (or resume) the benchmark of a preset and write its results.

    Parameters
    ----------
    preset_name : str
        A preset of :data:`baselines.config.PRESETS` (``smoke``, ``standard``, ``full``).
    out : Path
        Output directory: ``units/.../result.json`` (one per finished unit; a rerun
        skips them), then ``results.json``, ``table.md``, ``curves.png`` and
        ``profiles.png``.
    methods : sequence of str, optional
        Subset of :data:`baselines.registry.METHODS` (default: all, in their order).
    pmnn : Path, optional
        The demo PMNN CouplingPolicy bundle (default: trained into ``cache``).
    dataset : Path, optional
        The corrected demo dataset (default: ``runs/dataset/dataset.h5`` if it holds the
        default skill's demos and the preset is not ``smoke``, else one collected into
        ``cache``).
    cache : Path
        Cache of the demo dataset and PMNN.
    hyperparams : Path, optional
        RL-Zoo-format hyperparameter overrides (default: ``baselines/hyperparams.yml``).
    backend : {"serial", "process", "ray"}
        Where the units run; the numbers do not depend on it.
    workers : int
        Units at once (serial: evaluation processes of each unit).
    ray_address : str, optional
        A running Ray cluster (``backend="ray"``).
    reps : int, optional
        Bootstrap replications (default: :func:`default_reps`).
    curve_reps : int
        Bootstrap replications of each learning-curve point (at most ``reps``).
    speed : bool
        Run the steps-per-second probe against Pendulum-v1 (False: the preset's
        ``speed_steps`` set to 0).
    progress : bool

    Returns
    -------
    dict
        The ``results.json`` document: the preset's settings, ``budgets``, the PMNN
        bundle and dataset used, ``bootstrap_reps``, ``statistics``, ``table``,
        ``figures``, ``backend``, ``workers`` and ``wall_time_s`` [s].

    Raises
    ------
    asm_envs.parallel.JobsFailedError
        If some units raised; the finished ones are stored.
    """
    set_torch_threads(1)
    preset = get_preset(preset_name)
    if not speed:
        preset = dataclasses.replace(preset, speed_steps=0)
    names = list(methods) if methods else list(METHODS)
    t0 = time.perf_counter()
    bundle, data = (None, dataset)
    if any(get_method(m).needs_pmnn for m in names):
        bundle, data = resolve_demo_pmnn(preset, cache=cache, pmnn=pmnn, dataset=dataset,
                                         progress=progress)
    docs = run_benchmark(preset, out, methods=names, pmnn=bundle, dataset=data,
                         workers=workers, progress=progress, hyperparams=hyperparams,
                         backend=backend, ray_address=ray_address)
    n_reps = reps or default_reps(preset.name)
    stats = aggregate(docs, trained=list(preset.trained_tilts),
                      unseen=list(preset.unseen_tilts), reps=n_reps, curve_reps=curve_reps)
    budgets = budgets_for(preset, names, hyperparams)
    table = format_table(stats, budgets=budgets)
    figures = [str(plot_curves(stats, out / "curves.png")),
               str(plot_profiles(stats, out / "profiles.png"))]
    doc = {"preset": preset.name, "methods": names, "seeds": preset.seeds,
           "trained_tilts_deg": list(preset.trained_tilts),
           "unseen_tilts_deg": list(preset.unseen_tilts),
           "finetune_tilts_deg": list(preset.finetune_tilts),
           "episodic_tilts_deg": list(preset.episodic_tilts),
           "eval_seeds": preset.eval_seeds, "curve_seeds": preset.curve_seeds,
           "budgets": budgets,
           "pmnn_bundle": None if bundle is None else str(bundle),
           "dataset": None if data is None else str(data),
           "bootstrap_reps": n_reps, "statistics": stats, "table": table,
           "figures": figures, "backend": backend, "workers": workers,
           "wall_time_s": time.perf_counter() - t0}
    atomic_write_json(out / "results.json", doc)
    atomic_write_text(out / "table.md", table + "\n")
    return doc
