"""Pipeline step 3 as ``asm-envs collect`` runs it: collect, report, export, summarise.

:func:`collect_step` collects (or resumes) a dataset with
:func:`~asm_envs.datasets.collection.collect_dataset`, then optionally reports it
(:func:`~asm_envs.datasets.report.report_dataset`: the statistics and the data card) and
exports it as a Minari dataset (:func:`~asm_envs.datasets.minari_export.export_minari`),
and writes what it did to ``OUT/collect_summary.json``.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from asm_envs.atomic import atomic_write_json
from asm_envs.datasets.collection import collect_dataset
from asm_envs.datasets.minari_export import export_minari
from asm_envs.datasets.report import report_dataset
from asm_envs.parallel import DEFAULT_BACKEND
from asm_envs.skills import SkillMemory, load_default_skill

__all__ = ["CORRECTED_SETTINGS_DEG", "NOMINAL_SETTINGS_DEG", "SUMMARY_FILE", "collect_step",
           "default_settings_deg"]

#: The paper's tilted settings [deg] of a corrected collection.
CORRECTED_SETTINGS_DEG: tuple[float, ...] = (2.5, 5.0, 7.5, 10.0)
#: The one setting [deg] of a nominal collection (the demos a skill is fitted to).
NOMINAL_SETTINGS_DEG: tuple[float, ...] = (0.0,)
#: The summary's file name, in the output directory.
SUMMARY_FILE = "collect_summary.json"


def default_settings_deg(nominal: bool) -> list[float]:
    """The settings [deg] collected when none are given: 0 for nominal demos, else the
    paper's 2.5, 5, 7.5 and 10."""
    return list(NOMINAL_SETTINGS_DEG if nominal else CORRECTED_SETTINGS_DEG)


def _silent(text: str) -> None:
    """Print nothing (the default ``echo``)."""


def collect_step(
    out: str | os.PathLike[str],
    *,
    settings_deg: Sequence[float] | None = None,
    demos_per_setting: int = 15,
    seed: int = 0,
    nominal: bool = False,
    skill_path: str | os.PathLike[str] | None = None,
    report: bool = False,
    minari: str | None = None,
    randomize_sessions: bool = False,
    session_expected_unrolls: int | None = None,
    backend: str = DEFAULT_BACKEND,
    workers: int = 2,
    ray_address: str | None = None,
    progress: bool = True,
    echo: Callable[[str], object] | None = None,
) -> dict[str, Any]:
    """Collect a dataset into ``out``, optionally report and export it, write its summary.

    Parameters
    ----------
    out : path-like
        Output directory: ``parts/`` (one file per finished demo, so that a rerun
        resumes), ``dataset.h5``, ``datacard/`` (with ``report``) and
        ``collect_summary.json``.
    settings_deg : sequence of float, optional
        Board roll of each setting [deg], each in [-20, 20] (default
        :func:`default_settings_deg`: 0 for nominal demos, else 2.5, 5, 7.5 and 10).
    demos_per_setting : int
        Demos per setting (>= 1; the K of leave-one-demo-out).
    seed : int
        Master seed.
    nominal : bool
        Collect the teacher's nominal demos (for fitting a skill) instead of corrected ones;
        ``report`` and ``minari`` need corrected demos.
    skill_path : path-like, optional
        Skill file the corrected demos execute (default: the skill shipped with asm_envs).
    report : bool
        Report the dataset (:func:`~asm_envs.datasets.report.report_dataset`; figures in
        ``out/datacard``).
    minari : str, optional
        Also export the corrected demos as the Minari dataset of this name (the ``data``
        extra).
    randomize_sessions : bool
        Run each demo in its own session (the default ranges of
        :class:`asm_envs.sim.SessionRandomization`).
    session_expected_unrolls : int, optional
        With ``randomize_sessions``, unrolls of each demo's session's own ``S_expected``
        (>= 1; default :func:`~asm_envs.datasets.collection.collect_dataset`'s, 3).
    backend, workers, ray_address
        Where the demos run (:func:`asm_envs.parallel.run_jobs`); the dataset does not
        depend on them.
    progress : bool
        Show the progress bar.
    echo : callable, optional
        Called with each line of text to show (``print`` for a terminal); by default
        nothing is printed.

    Returns
    -------
    dict
        The summary written to ``out/collect_summary.json``: ``dataset``, ``demos``,
        ``wall_time_s`` [s] (the collection's), ``settings_deg``, ``seed``, ``backend``,
        ``workers``, ``randomize_sessions`` (when on), the report's entries (with
        ``report``) and ``minari_dataset`` (with ``minari``).

    Raises
    ------
    asm_envs.parallel.JobsFailedError
        Some demos failed (the others are stored; a rerun retries only the failed ones).
    asm_envs.errors.OutputLockedError
        Another process writes into ``out``.
    ValueError
        Bad arguments, or ``out`` holds parts of a different collection.
    """
    say = _silent if echo is None else echo
    out = Path(out)
    if nominal and (minari or report):
        raise ValueError("minari and report need a corrected dataset; nominal=True has none")
    settings = default_settings_deg(nominal) if settings_deg is None else list(settings_deg)
    # None: collect_dataset's own default (DEFAULT_SESSION_UNROLLS)
    unrolls: dict[str, Any] = ({} if session_expected_unrolls is None
                               else {"session_expected_unrolls": session_expected_unrolls})
    skill = None
    if not nominal:
        skill = SkillMemory.load(skill_path) if skill_path else load_default_skill()
    t0 = time.perf_counter()
    path = collect_dataset(
        out,
        settings_deg=settings,
        demos_per_setting=demos_per_setting,
        seed=seed,
        mode="nominal" if nominal else "corrected",
        skill=skill,
        progress=progress,
        backend=backend,
        workers=workers,
        ray_address=ray_address,
        randomize_sessions=randomize_sessions,
        **unrolls,
    )
    wall = time.perf_counter() - t0
    n = len(settings) * demos_per_setting
    say(f"wrote {path} ({n} demos) in {wall:.1f} s")
    summary: dict[str, Any] = {"dataset": str(path), "demos": n, "wall_time_s": wall,
                               "settings_deg": settings, "seed": seed,
                               "backend": backend, "workers": workers}
    if randomize_sessions:
        summary["randomize_sessions"] = True
    if report:
        summary.update(report_dataset(path, out / "datacard", echo=say))
    if minari:
        name = export_minari(path, minari, skill=skill)
        summary["minari_dataset"] = name
        say(f"exported Minari dataset {name}")
    atomic_write_json(out / SUMMARY_FILE, summary)
    return summary
