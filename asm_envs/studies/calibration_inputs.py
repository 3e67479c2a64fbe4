"""The inputs of the calibration's pattern rows: real trials, simulated sources, sensor limits.

``asm-envs calibrate`` (:func:`asm_envs.studies.calibrate.run_calibration`) compares
each real trial (``--trial PATH[@DEG]``, by default both shipped ones) with the simulated
demos at its tilt, searched in ``--dataset`` and then in each ``--sim-dataset``.
:func:`resolve_trials` names the trials and their tilts, :func:`tactile_limits` reads the
sensor a dataset was made with, and :func:`load_pattern_inputs` gathers everything the
pattern rows (:func:`asm_envs.studies.calibration_pattern.pattern_section`) read, before
anything is printed.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from asm_envs.calibration import CHANNEL_NAMES, load_real_trial
from asm_envs.calibration.dataset_stats import real_recording, recordings_from_demo_records
from asm_envs.calibration.pattern import pattern_statistics
from asm_envs.calibration.real_trial import HAND208_TRIAL_SHA256, SHIPPED_TRIALS
from asm_envs.datasets.hdf5 import DatasetError, load_dataset
from asm_envs.safe_io import file_sha256
from asm_envs.sim.tactile import BioTacArray, TactileConfig

__all__ = [
    "PATTERN_PRIMITIVES",
    "TILT_TOL_DEG",
    "load_pattern_inputs",
    "parse_trial",
    "resolve_trials",
    "tactile_limits",
]

#: Two board rolls closer than this are one setting [deg].
TILT_TOL_DEG = 1e-6
#: Primitives of the pattern rows (the corrected ones).
PATTERN_PRIMITIVES = (2, 3)


def parse_trial(spec: str) -> tuple[Path, float | None]:
    """``PATH`` or ``PATH@DEG`` -> (path, tilt [deg] or None).

    An ``@`` whose tail is not a number belongs to the path.
    """
    head, sep, tail = spec.rpartition("@")
    if sep:
        try:
            return Path(head), float(tail)
        except ValueError:
            pass  # an "@" that belongs to the path
    return Path(spec), None


def resolve_trials(specs: Sequence[str] | None) -> list[dict[str, Any]]:
    """The real trials of the pattern rows: path, tilt, how the tilt is known, SHA-256.

    Parameters
    ----------
    specs : sequence of str, optional
        ``PATH`` or ``PATH@DEG`` each (:func:`parse_trial`); None for both shipped trials.
        A shipped trial (recognised by its SHA-256, wherever it lies) knows its tilt; any
        other file needs ``@DEG``.

    Returns
    -------
    list of dict
        Per trial: ``path``, ``name``, ``roll_deg`` [deg], ``roll_text`` (e.g. ``"about
        +6.25 deg"``: the hand-208 trial's tilt is measured from its correction, not
        labelled), ``sha256`` and ``shipped``.

    Raises
    ------
    FileNotFoundError, ValueError
        A missing file, or an unknown file given without its tilt.
    """
    if specs is None:
        specs = [str(path) for path, _, _ in SHIPPED_TRIALS.values()]
    by_sha = {sha: deg for _, sha, deg in SHIPPED_TRIALS.values()}
    out = []
    for spec in specs:
        path, deg = parse_trial(spec)
        if not path.is_file():
            raise FileNotFoundError(f"real trial {path} is missing")
        sha = file_sha256(path)
        shipped = sha in by_sha
        about = ""
        if deg is None:
            if not shipped:
                raise ValueError(f"real trial {path}: not a shipped trial, so its tilt is "
                                 f"unknown; pass it as --trial {path}@DEG")
            deg = by_sha[sha]
            # the second trial's tilt is measured from its correction, not labelled
            about = "about " if sha == HAND208_TRIAL_SHA256 else ""
        out.append({"path": str(path), "name": path.name, "roll_deg": float(deg),
                    "roll_text": f"{about}{deg:+g} deg", "sha256": sha,
                    "shipped": shipped})
    return out


def tactile_limits(metadata: Any) -> tuple[np.ndarray, tuple[float, float], str]:
    """The resting counts and film-law limits of the sensor a dataset was made with.

    Parameters
    ----------
    metadata : mapping
        The dataset's metadata; the TactileConfig is read from
        ``metadata["simulator"]["config"]["tactile"]`` (the default TactileConfig if it
        holds none, said in the returned note).

    Returns
    -------
    (ndarray, (float, float), str)
        Resting counts (38,) [counts], the film law's (rise, fall) limits [counts], and
        where the configuration came from.
    """
    note = "the TactileConfig the dataset records"
    try:
        raw = dict(metadata["simulator"]["config"]["tactile"])
        raw["baseline_counts"] = tuple(raw["baseline_counts"])
        cfg = TactileConfig(**raw)
    except (KeyError, TypeError, ValueError) as exc:
        cfg, note = TactileConfig(), f"the default TactileConfig (the dataset's: {exc!r})"
    # The resting counts are a property of the sensor (sensor_id), drawn when a BioTacArray
    # is built; one dummy pad builds one without a scene.
    arr = BioTacArray(np.array([[0.0, 0.0, -0.007]]), np.array([[0.0, 0.0, -1.0]]), cfg,
                      n_fingers=2, compiled=False)
    return arr.baseline.reshape(-1), cfg.response_range, note


def load_pattern_inputs(trial_specs: Sequence[str] | None,
                        dataset: str | os.PathLike[str], ds: Any, recs: list[Any],
                        sim_datasets: Sequence[Path] = ()) -> dict[str, Any]:
    """Everything the pattern rows read, loaded before anything is printed.

    Parameters
    ----------
    trial_specs : sequence of str, optional
        The real trials (:func:`resolve_trials`).
    dataset : path-like
        The main simulated dataset's path (``--dataset``).
    ds : Dataset
        That dataset, loaded (:func:`asm_envs.datasets.hdf5.load_dataset`).
    recs : list of TactileRecording
        Its demos as recordings (``recordings_from_demo_records(ds.demos)``).
    sim_datasets : sequence of Path
        Further simulated datasets, searched in order after ``dataset``.

    Returns
    -------
    dict
        ``trials`` (:func:`resolve_trials`), ``reals`` (each trial's pattern statistics,
        :func:`asm_envs.calibration.pattern.pattern_statistics`), ``unsound`` (each
        trial's unsound channels, out of every target), ``sources`` ((path, dataset,
        recordings), searched in order) and ``limits`` (path -> :func:`tactile_limits`).

    Raises
    ------
    FileNotFoundError, ValueError
        A missing or unreadable trial or dataset (``DatasetError`` is a ``ValueError``).
    """
    trials = resolve_trials(trial_specs)
    # The simulated sources, searched in order: --dataset, then each --sim-dataset.
    sources = [(dataset, ds, recs)]
    for path in sim_datasets:
        if not path.is_file():
            raise FileNotFoundError(f"simulated dataset {path} is missing")
        try:
            extra = load_dataset(path)
            sources.append((path, extra, recordings_from_demo_records(extra.demos)))
        except (DatasetError, ValueError) as exc:
            raise ValueError(f"{path}: {exc}") from exc
    limits = {str(path): tactile_limits(d.metadata) for path, d, _ in sources}
    reals, unsound = [], []
    for t in trials:
        trial = load_real_trial(t["path"], sha256=t["sha256"] if t["shipped"] else None)
        rec = real_recording(trial)
        reals.append(pattern_statistics({p: rec.dS[p] for p in PATTERN_PRIMITIVES},
                                        names=CHANNEL_NAMES))
        unsound.append(list(trial.faults.unsound))  # out of every target (issue 30)
    return {"trials": trials, "reals": reals, "unsound": unsound, "sources": sources,
            "limits": limits}
