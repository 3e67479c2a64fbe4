"""The cross-machine drift study: every variant in a fresh process, compared with the host.

``asm-envs drift`` calls :func:`measure_drift` (under its output lock). Each variant runs
as ``python -m asm_envs drift --worker NAME ...`` (:mod:`asm_envs.studies.drift_worker`)
under its environment (:mod:`asm_envs.studies.drift_variants`); its quantities are
compared with the host's (:mod:`asm_envs.studies.drift_compare`), tabled
(:mod:`asm_envs.studies.drift_table`) and drawn (:mod:`asm_envs.studies.drift_figure`).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from asm_envs.atomic import atomic_write_json
from asm_envs.errors import AsmEnvsError
from asm_envs.skills import SkillMemory, default_skill_path
from asm_envs.studies.drift_compare import compare, compare_skill, skill_quantities
from asm_envs.studies.drift_figure import plot_drift
from asm_envs.studies.drift_table import format_table
from asm_envs.studies.drift_variants import SENSITIVITY, VARIANTS, variant_environment

__all__ = ["RESULTS_FILE", "TABLE_FILE", "VariantFailedError", "measure_drift",
           "run_variant", "worker_command"]

#: The results' and the table's file names, in the output directory.
RESULTS_FILE = "drift.json"
TABLE_FILE = "drift.md"


class VariantFailedError(AsmEnvsError, RuntimeError):
    """A variant's process failed; the message holds the end of its stderr."""


def worker_command(name: str, out: str | os.PathLike[str], *, tilt_deg: float, seed: int,
                   skill: bool = True, gain: str | None = None) -> list[str]:
    """The command line of one variant's process (this interpreter, ``-m asm_envs``).

    Parameters
    ----------
    name : str
        The variant (a key of :data:`~asm_envs.studies.drift_variants.VARIANTS`).
    out : path-like
        The ``.npz`` file it writes.
    tilt_deg, seed
        The board roll [deg] and the seed of its runs.
    skill : bool
        Also regenerate the default skill.
    gain : str, optional
        A :data:`~asm_envs.studies.drift_variants.SENSITIVITY` key to apply.
    """
    return [sys.executable, "-m", "asm_envs", "drift", "--worker", name,
            "--worker-out", str(out), "--tilt-deg", str(tilt_deg),
            "--seed", str(seed), *([] if skill else ["--no-skill"]),
            *(["--worker-gain", gain] if gain is not None else [])]


def run_variant(name: str, out_dir: str | os.PathLike[str], *, tilt_deg: float, seed: int,
                skill: bool = True, gain: str | None = None
                ) -> tuple[dict[str, np.ndarray], float]:
    """Run one variant in a fresh process and read back its quantities.

    Parameters
    ----------
    name : str
        The variant; its switches are set in the process's environment.
    out_dir : path-like
        The study's output directory (the variant's numba cache and its temporary
        ``raw_<key>.npz``, removed once read; ``key`` is ``gain`` if given, else ``name``).
    tilt_deg, seed, skill, gain
        As :func:`worker_command`.

    Returns
    -------
    (dict, float)
        The quantities (:func:`asm_envs.studies.drift_worker.compute_quantities`) and the
        process's wall time [s].

    Raises
    ------
    VariantFailedError
        The process exited with a non-zero status.
    """
    key = name if gain is None else gain
    path = Path(out_dir) / f"raw_{key}.npz"
    cmd = worker_command(name, path, tilt_deg=tilt_deg, seed=seed, skill=skill, gain=gain)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=variant_environment(name, out_dir), capture_output=True,
                          text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise VariantFailedError(f"variant {key!r} failed:\n{proc.stderr[-3000:]}")
    with np.load(path, allow_pickle=False) as z:
        raw = {k: z[k] for k in z.files}
    path.unlink()
    return raw, wall


def measure_drift(out: str | os.PathLike[str], *, variants: Sequence[str],
                  tilt_deg: float = 7.5, seed: int = 0, with_sensitivity: bool = False,
                  skill: bool = True, figures: bool = True, progress: bool = True,
                  command: str = "") -> dict[str, Any]:
    """Run every variant, compare each with the host, write drift.json, drift.md, drift.png.

    Parameters
    ----------
    out : path-like
        Output directory.
    variants : sequence of str
        Keys of :data:`~asm_envs.studies.drift_variants.VARIANTS`, ``"host"`` first (the
        reference).
    tilt_deg : float
        Board roll of the demo and the episodes [deg].
    seed : int
        Seed of every run.
    with_sensitivity : bool
        Also run the host with each gain of
        :data:`~asm_envs.studies.drift_variants.SENSITIVITY` changed by 1 %.
    skill : bool
        Also regenerate the default skill in each variant (about 30 s each) and compare the
        shipped skill file with the host's.
    figures : bool
        Write drift.png (needs matplotlib).
    progress : bool
        Show the progress bar.
    command : str
        The command line, recorded in drift.json.

    Returns
    -------
    dict
        What drift.json holds: ``command``, ``tilt_deg``, ``seed``, ``variants`` (their
        switches), ``drift`` (per variant, :func:`~asm_envs.studies.drift_compare.compare`
        with the host), ``shipped_skill_vs_host`` (None without ``skill``),
        ``sensitivity``, ``wall_s`` (per run [s]) and ``files``.

    Raises
    ------
    VariantFailedError
        A variant's process failed.
    """
    if not variants or variants[0] != "host":
        raise ValueError(f"variants={list(variants)!r} is out of range; allowed: a list "
                         "that starts with 'host' (the reference)")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    raw: dict[str, dict[str, np.ndarray]] = {}
    wall: dict[str, float] = {}
    runs: list[tuple[str, str | None]] = [(n, None) for n in variants]
    if with_sensitivity:
        runs += [("host", g) for g in SENSITIVITY]
    for name, gain in tqdm(runs, desc="variants", disable=not progress):
        key = name if gain is None else gain
        raw[key], wall[key] = run_variant(name, out, tilt_deg=tilt_deg, seed=seed,
                                          skill=skill, gain=gain)
    ref = raw["host"]
    shipped = None
    if skill:
        # The one real other machine at hand: the shipped skill was fitted on the
        # machine that committed it, by the same code and seed.
        mine = {"skill_pose": ref["skill_pose"], "skill_tactile": ref["skill_tactile"]}
        theirs = skill_quantities(SkillMemory.load(default_skill_path()))
        shipped = compare_skill(theirs, mine)
    doc: dict[str, Any] = {
        "command": command,
        "tilt_deg": tilt_deg, "seed": seed,
        "variants": {n: VARIANTS[n] for n in variants},
        "drift": {n: compare(ref, raw[n]) for n in variants},
        "shipped_skill_vs_host": shipped,
        "sensitivity": {g: {"change": SENSITIVITY[g][0], **compare(ref, raw[g])}
                        for g in SENSITIVITY if g in raw},
        "wall_s": wall,
    }
    files = {"results": str(out / RESULTS_FILE), "table": str(out / TABLE_FILE)}
    if figures:
        files["figure"] = plot_drift(out, doc)
    doc["files"] = files
    (out / TABLE_FILE).write_text(format_table(doc) + "\n")
    atomic_write_json(out / RESULTS_FILE, json.loads(json.dumps(doc, default=float)))
    return doc
