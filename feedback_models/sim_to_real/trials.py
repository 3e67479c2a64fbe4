"""The real trials the simulation-trained models are tested on, and their targets.

A trial is a real corrected demonstration of the authors' robot
(:mod:`asm_envs.calibration.real_trial`) with its board tilt: :func:`resolve_trials`
pairs each ``--trial`` file with its tilt (known for a shipped trial, given by
``--trial-tilt`` for another), :func:`load_trials` loads them and
:func:`real_trial_data` extracts what is scored against -- the real coupling term under
each :data:`~.protocol.TARGETS` extraction -- and the model inputs under each finger map.
The real coupling term is a test set: no fit reads it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from asm_envs.calibration import load_real_trial
from asm_envs.calibration.real_trial import (
    DEFAULT_TRIAL_PATH,
    HAND208_TRIAL_PATH,
    SHIPPED_TRIALS,
    RealTrial,
)
from asm_envs.constants import TILT_LIMIT_DEG
from asm_envs.datasets.hdf5 import PrimitivePairs
from asm_envs.datasets.real_pairs import RealCouplingTarget, real_coupling_target, real_pairs
from asm_envs.safe_io import file_sha256

from .protocol import PRIMS, TARGETS, TILT_ATOL_DEG

__all__ = [
    "RealTrialData",
    "TrialSpec",
    "default_trials",
    "load_trials",
    "real_trial_data",
    "resolve_trials",
    "shipped_trial",
]


@dataclass(frozen=True)
class TrialSpec:
    """One real trial to test on, with its board tilt.

    Attributes
    ----------
    label : str
        Its name in the outputs (the file name without ``.npz``; made unique).
    path : Path
        The ``.npz`` file.
    tilt_deg : float
        Board roll, deg.
    tilt_source : str
        ``"shipped"`` (from :data:`asm_envs.calibration.real_trial.SHIPPED_TRIALS`) or
        ``"--trial-tilt"``.
    shipped : str or None
        The shipped trial's file name if the file is one (by path or SHA-256), else None.
    """

    label: str
    path: Path
    tilt_deg: float
    tilt_source: str
    shipped: str | None


def default_trials() -> list[Path]:
    """The shipped real trials: +2.5 deg (the default trial) first, then hand 208."""
    return [DEFAULT_TRIAL_PATH, HAND208_TRIAL_PATH]


def shipped_trial(path: Path) -> tuple[str, float] | None:
    """The shipped trial ``path`` is (by resolved path or SHA-256), as (name, tilt [deg]).

    A byte-for-byte copy elsewhere (e.g. ``../shared/data/real_robot/``) is the same
    trial, so the checksum recognises it too. Returns None for any other file.
    """
    resolved = path.resolve()
    for name, (ship_path, _, tilt) in SHIPPED_TRIALS.items():
        if resolved == ship_path.resolve():
            return name, float(tilt)
    sha = file_sha256(path)
    for name, (_, ship_sha, tilt) in SHIPPED_TRIALS.items():
        if sha == ship_sha:
            return name, float(tilt)
    return None


def resolve_trials(paths: Sequence[Path], tilts_deg: Sequence[float] | None, *,
                   tilt_limit_deg: float | None = None) -> list[TrialSpec]:
    """Pair each ``--trial`` file with its board tilt.

    Parameters
    ----------
    paths : sequence of Path
        The real trial files, in order.
    tilts_deg : sequence of float or None
        ``--trial-tilt``: one board roll per file (deg), or None to use the shipped
        tilts (then every file must be a shipped trial).
    tilt_limit_deg : float, optional
        Largest allowed ``|tilt|``, deg (default
        :data:`asm_envs.constants.TILT_LIMIT_DEG`).

    Returns
    -------
    list of TrialSpec

    Raises
    ------
    ValueError
        If a file is missing or listed twice, a non-shipped file has no tilt, the
        number of tilts differs from the number of files, a tilt is not finite or out
        of range, or a tilt contradicts a shipped trial's; the message names the flag,
        the value and what is allowed.
    """
    limit = TILT_LIMIT_DEG if tilt_limit_deg is None else float(tilt_limit_deg)
    paths = [Path(p) for p in paths]
    if not paths:
        raise ValueError("--trial needs at least one file")
    for p in paths:
        if not p.is_file():
            raise ValueError(f"--trial {str(p)!r}: no such file (a real trial .npz)")
    shas: dict[str, Path] = {}
    for p in paths:
        sha = file_sha256(p)
        if sha in shas:
            raise ValueError(f"--trial lists the same trial twice: {str(shas[sha])!r} and "
                             f"{str(p)!r} (equal SHA-256); give each trial once")
        shas[sha] = p
    if tilts_deg is not None and len(tilts_deg) != len(paths):
        raise ValueError(f"--trial-tilt got {len(tilts_deg)} value(s) for {len(paths)} "
                         "--trial file(s); give one tilt per --trial file, in the same order")
    known = ", ".join(f"{name} ({tilt:+g} deg)" for name, (_, _, tilt) in SHIPPED_TRIALS.items())
    specs: list[TrialSpec] = []
    labels: set[str] = set()
    for k, p in enumerate(paths):
        ship = shipped_trial(p)
        if tilts_deg is None:
            if ship is None:
                raise ValueError(
                    f"--trial {str(p)!r} is not a shipped trial, so its board tilt is "
                    "unknown; give --trial-tilt with one tilt per --trial file, in the same "
                    f"order (deg, within +-{limit:g}). Shipped trials: {known}")
            tilt, source = ship[1], "shipped"
        else:
            tilt = float(tilts_deg[k])
            if not math.isfinite(tilt) or abs(tilt) > limit:
                raise ValueError(f"--trial-tilt {tilts_deg[k]!r} (for {str(p)!r}) must be a "
                                 f"finite tilt within +-{limit:g} deg")
            if ship is not None and abs(tilt - ship[1]) > TILT_ATOL_DEG:
                raise ValueError(f"--trial-tilt {tilt:g} for {str(p)!r} contradicts the "
                                 f"shipped trial {ship[0]}'s tilt, {ship[1]:g} deg; give "
                                 f"{ship[1]:g} for it")
            source = "shipped" if ship is not None else "--trial-tilt"
        stem = p.name[:-4] if p.name.endswith(".npz") else p.name
        label, n = stem, 2
        while label in labels:  # two files of one name in different folders
            label, n = f"{stem}_{n}", n + 1
        labels.add(label)
        specs.append(TrialSpec(label=label, path=p, tilt_deg=tilt, tilt_source=source,
                               shipped=None if ship is None else ship[0]))
    return specs


def load_trials(specs: Sequence[TrialSpec]) -> dict[str, RealTrial]:
    """Load each trial of ``specs``, keyed by its label, in order.

    Raises
    ------
    ValueError
        If a file cannot be loaded or fails validation; the message names ``--trial``
        and the file.
    """
    trials: dict[str, RealTrial] = {}
    for spec in specs:
        try:
            trials[spec.label] = load_real_trial(spec.path)
        except (FileNotFoundError, ValueError) as exc:
            raise ValueError(f"--trial {str(spec.path)!r}: {exc}") from exc
    return trials


@dataclass(frozen=True)
class RealTrialData:
    """What one real trial is scored against, and the models' inputs from it.

    Attributes
    ----------
    cts : dict
        ``cts[target_id][prim]``: the :class:`~asm_envs.datasets.real_pairs.RealCouplingTarget`
        of each :data:`~.protocol.TARGETS` extraction, on the 300 Hz rows.
    pairs : dict
        ``pairs[finger_map][prim]``: the real (dS, p, u) pairs of
        :func:`asm_envs.datasets.real_pairs.real_pairs` under each finger map.
    rows : dict
        ``rows[prim]``: the 300 Hz rows of the electrode updates (int indices).
    targets : dict
        ``targets[target_id][prim]``: the roll coupling term on those rows, rad.
    """

    cts: Mapping[str, Mapping[int, RealCouplingTarget]]
    pairs: Mapping[str, Mapping[int, PrimitivePairs]]
    rows: Mapping[int, np.ndarray]
    targets: Mapping[str, Mapping[int, np.ndarray]]


def real_trial_data(trial: RealTrial, finger_maps: Sequence[str]) -> RealTrialData:
    """The targets (independent of the finger map) and the pairs per finger map of a trial.

    Parameters
    ----------
    trial : RealTrial
        A loaded real trial.
    finger_maps : sequence of str
        Keys of :data:`asm_envs.datasets.real_pairs.FINGER_MAPS`.

    Returns
    -------
    RealTrialData
    """
    cts = {tid: {prim: real_coupling_target(trial.primitive(prim), convention=conv,
                                            smoothing=sm) for prim in PRIMS}
           for tid, (conv, sm) in TARGETS.items()}
    pairs = {fmap: real_pairs(trial, finger_map=fmap, primitives=PRIMS)
             for fmap in finger_maps}
    rows = {prim: trial.primitive(prim).update_rows for prim in PRIMS}
    targets = {tid: {prim: cts[tid][prim].roll[rows[prim]] for prim in PRIMS}
               for tid in TARGETS}
    return RealTrialData(cts=cts, pairs=pairs, rows=rows, targets=targets)
