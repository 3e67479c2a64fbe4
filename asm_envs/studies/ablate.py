"""Ablation of the mechanisms behind the real robot's tactile pattern (issues 21 and 30).

:func:`run_ablation` is ``asm-envs ablate``: every row of
:data:`~asm_envs.studies.ablation_rows.ROWS_BY_GEOMETRY` (the base row, all mechanisms
on, then each switched off in turn) is measured at every tilt
(:func:`asm_envs.studies.ablation_measure.measure`), and the results are written to
``results.json``, ``table.md`` and ``ablation.png``
(:mod:`asm_envs.studies.ablation_report`). This is a diagnosis, not a calibration:
nothing is fitted.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from asm_envs.atomic import atomic_write_json
from asm_envs.output_lock import run_locked
from asm_envs.sim.scene import SceneConfig
from asm_envs.sim.tactile import TactileConfig
from asm_envs.studies.ablation_measure import measure, real_patterns
from asm_envs.studies.ablation_report import format_table, plot
from asm_envs.studies.ablation_rows import ISSUE10_SCENE, ISSUE10_TACTILE
from asm_envs.studies.ablation_variant import AblationOptions, check_options

__all__ = ["ablate", "run_ablation"]


def ablate(out: str | os.PathLike[str], opts: AblationOptions, *, figures: bool = True,
           progress: bool = True, command: str | None = None) -> tuple[dict[str, Any], str]:
    """Run every row of ``opts`` and write ``results.json``, ``table.md`` and the figure.

    Parameters
    ----------
    out : path-like
        Output directory (created); the caller holds its lock (:func:`run_ablation` does).
    opts : AblationOptions
        The rows, tilts and knobs (checked: :func:`~asm_envs.studies.ablation_variant.
        check_options`).
    figures : bool
        Write ``ablation.png``.
    progress : bool
        Show a progress bar over the rows.
    command : str, optional
        The command line that asked for the run, recorded in ``results.json``.

    Returns
    -------
    (dict, str)
        The results (as written, before the JSON round trip) and the Markdown table.

    Raises
    ------
    ConfigError
        An option out of range, or a row whose knobs are.
    """
    check_options(opts)
    out = Path(out)
    t0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    real = real_patterns()
    doc: dict[str, Any] = {
        "command": command,
        "geometry": opts.geometry, "tilts": list(opts.tilts), "push_lever": opts.push_lever,
        "offset_mm": opts.offset_mm, "edge_friction": opts.edge_friction,
        "defaults": {"scene": {k: getattr(SceneConfig(), k) for k in ISSUE10_SCENE},
                     "tactile": {k: getattr(TactileConfig(), k) for k in ISSUE10_TACTILE}},
        "overrides": {f"{g}.{f}": v for (g, f), v in opts.overrides.items()},
        "demos": opts.demos, "trials": opts.trials, "seed": opts.seed,
        "real_rms": {f"{t:g}": {str(p): float(np.sqrt(np.mean(v["dS"][p] ** 2)))
                                for p in (2, 3)} for t, v in real.items()},
        "rows": {},
    }
    for row in tqdm(opts.row_ids(), desc="ablation rows", disable=not progress):
        doc["rows"][row] = measure(row, opts, real)
    files = {"results": str(out / "results.json"), "table": str(out / "table.md")}
    if figures:
        files["figure"] = plot(out, doc, real)
    doc["files"] = files
    doc["wall_time_s"] = time.perf_counter() - t0
    table = format_table(doc)
    (out / "table.md").write_text(table + "\n")
    atomic_write_json(out / "results.json", json.loads(json.dumps(doc, default=float)))
    return doc, table


def run_ablation(out: str | os.PathLike[str], opts: AblationOptions | None = None, *,
                 figures: bool = True, progress: bool = True,
                 command: str | None = None) -> int:
    """:func:`ablate` with ``out`` locked; prints the table and the files written.

    Parameters
    ----------
    out : path-like
        Output directory.
    opts : AblationOptions, optional
        Default ``AblationOptions()``: every row of the robot geometry at the default
        tilts.
    figures, progress, command
        As :func:`ablate`.

    Returns
    -------
    int
        0, or 2 if another process holds ``out`` (the message, on stderr, names it).
    """
    opts = AblationOptions() if opts is None else opts
    check_options(opts)

    def work() -> int:
        doc, table = ablate(out, opts, figures=figures, progress=progress, command=command)
        print(table)
        print("wrote", *doc["files"].values(), sep="\n  ")
        return 0

    return run_locked(out, work)

