"""The simulated touch against the authors' real robot trials: tables, pattern rows, figure.

:func:`run_calibration` is ``asm-envs calibrate``: the real trial (setting 2, +2.5 deg)
and a dataset's simulated corrected demos at 2.5 deg go through the same statistics
(:mod:`asm_envs.calibration.dataset_stats`, printed as one table with the calibration
bands), then every real trial meets the simulated demos at its tilt in the pattern rows
(:mod:`asm_envs.studies.calibration_pattern`), and the figure
(:mod:`asm_envs.studies.calibration_figure`) and ``results.json`` are written.

Settings the pattern rows need and no given dataset holds are collected first
(:func:`collect_missing_settings`) with the default skill, into ``OUT/pattern_demos``.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from pathlib import Path

from asm_envs._checks import fail
from asm_envs.atomic import atomic_write_json
from asm_envs.calibration import CHANNEL_NAMES
from asm_envs.calibration.dataset_stats import (
    REAL_ROLL_DEG,
    SIM_CHANNEL_NAMES,
    compare,
    format_comparison,
    real_recording,
    real_statistics,
    recordings_from_demo_records,
    simulated_statistics,
)
from asm_envs.datasets.collection import collect_dataset
from asm_envs.datasets.hdf5 import DatasetError, load_dataset
from asm_envs.output_lock import run_locked
from asm_envs.skills import load_default_skill
from asm_envs.studies.calibration_figure import plot_calibration
from asm_envs.studies.calibration_inputs import (
    TILT_TOL_DEG,
    load_pattern_inputs,
    resolve_trials,
)
from asm_envs.studies.calibration_pattern import pattern_section

__all__ = [
    "DEFAULT_DATASET",
    "DEFAULT_PATTERN_DEMOS",
    "DEFAULT_PATTERN_SETTINGS",
    "collect_missing_settings",
    "run_calibration",
]

#: The simulated dataset compared by default (``asm-envs collect``'s default output),
#: relative to the working directory.
DEFAULT_DATASET = Path("runs/dataset/dataset.h5")
#: Board rolls [deg] the pattern and pinning rows need besides the real trials' own: the
#: second real trial's 6.25 deg, and the negative tilts of the pinning target and of RF6
#: rising at negative tilts (issue 30).
DEFAULT_PATTERN_SETTINGS: tuple[float, ...] = (6.25, -2.5, -5.0, -10.0)
#: Corrected demos per collected pattern setting.
DEFAULT_PATTERN_DEMOS = 5


def collect_missing_settings(out: Path, held: Sequence[float],
                             trial_tilts: Sequence[float] = (),
                             pattern_settings: Sequence[float] = DEFAULT_PATTERN_SETTINGS,
                             pattern_demos: int = DEFAULT_PATTERN_DEMOS,
                             collect: bool = True) -> Path | None:
    """Collect the real trials' tilts and the pattern settings that no dataset holds.

    Parameters
    ----------
    out : Path
        The calibration's output directory; the demos go to ``out / "pattern_demos"``.
    held : sequence of float
        Board rolls the given datasets hold [deg].
    trial_tilts : sequence of float
        The real trials' tilts [deg].
    pattern_settings : sequence of float
        Further board rolls the pattern rows need [deg].
    pattern_demos : int
        Corrected demos per collected setting (seed 0, the default skill).
    collect : bool
        False collects nothing.

    Returns
    -------
    Path or None
        The collected dataset's path, or None when nothing was missing or ``collect`` is
        False.
    """
    wanted: list[float] = []
    for v in [*trial_tilts, *pattern_settings]:
        if not any(abs(float(v) - w) < 1e-9 for w in wanted):
            wanted.append(float(v))
    missing = [v for v in wanted if not any(abs(v - float(h)) < 1e-9 for h in held)]
    if not missing or not collect:
        return None
    print(f"collecting {pattern_demos} corrected demos at {missing} deg for the pattern "
          f"rows into {out / 'pattern_demos'}")
    return Path(collect_dataset(out / "pattern_demos", settings_deg=missing,
                                demos_per_setting=pattern_demos, seed=0,
                                skill=load_default_skill()))


def run_calibration(out: str | os.PathLike[str],
                    dataset: str | os.PathLike[str] | None = None, *,
                    strict: bool = False, trial: Sequence[str] | None = None,
                    sim_dataset: Sequence[str | os.PathLike[str]] = (),
                    pattern_settings: Sequence[float] = DEFAULT_PATTERN_SETTINGS,
                    pattern_demos: int = DEFAULT_PATTERN_DEMOS, collect: bool = True,
                    strict_pattern: bool = False) -> int:
    """Compare the simulated touch with the real trials; print the tables, write the files.

    Writes ``out/results.json`` (``real``, ``simulated``, ``rows``, ``all_inside``;
    ``pattern``, ``pattern_all_inside``; ``figure``) and ``out/calibration.png``, with
    ``out`` locked for the whole run (:func:`asm_envs.output_lock.run_locked`).

    Parameters
    ----------
    out : path-like
        Output directory.
    dataset : path-like, optional
        The simulated corrected dataset; default :data:`DEFAULT_DATASET`. It must hold
        demos at 2.5 deg (the first real trial's tilt).
    strict : bool
        Return 1 if any simulated statistic of the first table is outside its band.
    trial : sequence of str, optional
        Real trials for the pattern rows, ``PATH`` or ``PATH@DEG`` each
        (:func:`asm_envs.studies.calibration_inputs.resolve_trials`); default both shipped.
    sim_dataset : sequence of path-like
        Further simulated datasets, searched in order for demos at a trial's tilt.
    pattern_settings : sequence of float
        Board rolls [deg], each in [-20, 20], the pattern and pinning rows need; those no
        dataset holds are collected into ``out/pattern_demos``.
    pattern_demos : int
        Corrected demos per collected setting, >= 1.
    collect : bool
        False collects nothing: settings no dataset holds get no simulated rows.
    strict_pattern : bool
        Return 1 if any pattern target is missed (a trial without simulated demos at its
        tilt counts as missed).

    Returns
    -------
    int
        0 when the comparison ran (bands and targets are reported, not enforced, unless
        ``strict`` or ``strict_pattern``); 1 for a missed band or target under those; 2
        for a missing or unreadable dataset or trial, or an output directory another
        process holds (the message, on stderr, says which).

    Raises
    ------
    ConfigError
        ``pattern_demos`` or ``pattern_settings`` out of range.
    """
    if pattern_demos < 1:
        raise fail("pattern_demos", pattern_demos, ">= 1")
    bad = [v for v in pattern_settings if not -20.0 <= v <= 20.0]
    if bad:
        raise fail("pattern_settings", bad, "each in [-20, 20] deg")
    out = Path(out)
    path = DEFAULT_DATASET if dataset is None else Path(dataset)
    return run_locked(out, lambda: _calibrate(
        out, path, strict=strict, trial=trial, sim_dataset=[Path(p) for p in sim_dataset],
        pattern_settings=pattern_settings, pattern_demos=pattern_demos, collect=collect,
        strict_pattern=strict_pattern))


def _calibrate(out: Path, dataset: Path, *, strict: bool, trial: Sequence[str] | None,
               sim_dataset: list[Path], pattern_settings: Sequence[float],
               pattern_demos: int, collect: bool, strict_pattern: bool) -> int:
    """The work of :func:`run_calibration`, with ``out`` locked."""
    if not dataset.is_file():
        print(f"error: dataset {dataset} is missing; make it with `asm-envs collect` "
              f"(default output {DEFAULT_DATASET}) or pass --dataset PATH", file=sys.stderr)
        return 2
    try:
        ds = load_dataset(dataset)
        sim = simulated_statistics(ds.demos, roll_deg=REAL_ROLL_DEG)
    except (DatasetError, ValueError) as exc:
        print(f"error: {dataset}: {exc}", file=sys.stderr)
        return 2
    recs = recordings_from_demo_records(ds.demos)
    try:
        held = list(ds.settings_deg)
        for path in sim_dataset:
            if path.is_file():
                held += list(load_dataset(path).settings_deg)
        tilts = [t["roll_deg"] for t in resolve_trials(trial)]
        extra = collect_missing_settings(out, held, tilts, pattern_settings, pattern_demos,
                                         collect)
    except (DatasetError, ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if extra is not None:
        sim_dataset = [*sim_dataset, extra]
    try:  # every input of the pattern rows, before anything is printed
        inputs = load_pattern_inputs(trial, dataset, ds, recs, sim_dataset)
    except (DatasetError, ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    real = real_statistics()
    rows = compare(real, sim)
    all_inside = all(r["inside"] for r in rows if r["inside"] is not None)
    print(f"real trial (+{REAL_ROLL_DEG:g} deg, 1 demo) vs {sim['n_demos']} simulated demos "
          f"at {REAL_ROLL_DEG:g} deg of {dataset} (pooled PCA over {sim['n_pooled']} "
          "demos); bands apply to the simulated values\n")
    print(format_comparison(rows))
    missed = [r for r in rows if r["inside"] is False]
    print(f"\n{len(missed)} of {sum(r['inside'] is not None for r in rows)} banded statistics "
          "outside their band" + (": " + ", ".join(
              f"{r['statistic']}" + (f" (prim {r['primitive']})" if r["primitive"] else "")
              for r in missed) if missed else ""))

    pattern = pattern_section(inputs)
    first = next(r for r, d in zip(recs, ds.demos, strict=True)
                 if abs(d.roll_deg - REAL_ROLL_DEG) < TILT_TOL_DEG)
    fig_path = out / "calibration.png"
    plot_calibration(fig_path, real_recording(), first, recs, CHANNEL_NAMES,
                     SIM_CHANNEL_NAMES, f"simulated {first.label} ({REAL_ROLL_DEG:g} deg)",
                     patterns=pattern.pop("figure_rows"))
    doc = {"dataset": str(dataset), "roll_deg": REAL_ROLL_DEG, "real": real,
           "simulated": sim, "rows": rows, "all_inside": all_inside,
           "pattern": pattern, "pattern_all_inside": pattern["all_inside"],
           "figure": str(fig_path)}
    atomic_write_json(out / "results.json", doc)
    print("wrote", out / "results.json", fig_path, sep="\n  ")
    if strict and not all_inside:
        return 1
    return 1 if strict_pattern and not pattern["all_inside"] else 0
