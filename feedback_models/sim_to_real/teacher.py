"""The teacher's coupling term in a simulated dataset, set against a real trial's.

The real trial's tilt picks the dataset settings it is compared at
(:func:`teacher_settings`: the equal setting, else the two around it, with no
interpolation between demos); :func:`teacher_stats` summarises the teacher's roll
coupling term there, over the demos.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from asm_envs.constants import ROLL_AXIS
from asm_envs.datasets import FeedbackDataset

from .metrics import trace_stats
from .protocol import PRIMS, TILT_ATOL_DEG

__all__ = ["teacher_near", "teacher_settings", "teacher_stats"]


def teacher_settings(settings_deg: Sequence[float], tilt_deg: float, *,
                     atol_deg: float = TILT_ATOL_DEG) -> list[float]:
    """The dataset settings the teacher is compared at, for a trial at ``tilt_deg``.

    The setting equal to the tilt if there is one (within ``atol_deg``), else the
    nearest setting below and the nearest above it (one of them at the ends of the
    range): a real tilt of 6.25 deg on settings 2.5-10 in 2.5 deg steps is set against
    the teacher at 5 and at 7.5 deg, with no interpolation between demos.

    Parameters
    ----------
    settings_deg : sequence of float
        The dataset's board rolls, deg.
    tilt_deg : float
        The real trial's board roll, deg.
    atol_deg : float, default 1e-6
        Tolerance of "equal", deg.

    Returns
    -------
    list of float
        One or two settings, ascending.
    """
    s = sorted({float(v) for v in settings_deg})
    if not s:
        raise ValueError("settings_deg is empty: the dataset has no demo")
    exact = [v for v in s if abs(v - tilt_deg) <= atol_deg]
    if exact:
        return exact[:1]
    below = [v for v in s if v < tilt_deg]
    above = [v for v in s if v > tilt_deg]
    return ([below[-1]] if below else []) + ([above[0]] if above else [])


def teacher_stats(dataset: FeedbackDataset, roll_deg: float) -> dict[str, dict[str, Any]]:
    """:func:`trace_stats` of the teacher's roll coupling term at ``roll_deg``, per prim.

    Parameters
    ----------
    dataset : FeedbackDataset
        A simulated dataset.
    roll_deg : float
        One of its settings (board roll), deg.

    Returns
    -------
    dict
        Keyed by the primitive as a string: mean and std over the demos of each
        statistic (``mean``, ``peak`` in rad, ``peak_phase``), ``n_demos``, and the
        demos' mean and std trace (rad) on 101 points of normalised time
        (``curve_grid``, ``curve_mean``, ``curve_std``; for the figure).

    Raises
    ------
    ValueError
        If the dataset has no demo at ``roll_deg``.
    """
    demos = [d for d in dataset.demos if abs(d.roll_deg - roll_deg) < TILT_ATOL_DEG]
    if not demos:
        raise ValueError(f"the dataset has no demo at {roll_deg} deg; settings "
                         f"{sorted({d.roll_deg for d in dataset.demos})}")
    out: dict[str, dict[str, Any]] = {}
    grid = np.linspace(0.0, 1.0, 101)
    for prim in PRIMS:
        rows, curves = [], []
        for d in demos:
            pp = d.primitives[prim]
            dur = float(pp.t[-1]) if pp.t[-1] > 0 else 1.0
            c = pp.C_target[:, ROLL_AXIS]
            rows.append(trace_stats(pp.t, dur, c))
            curves.append(np.interp(grid, pp.t / dur, c))
        row: dict[str, Any] = {k: {"mean": float(np.mean([r[k] for r in rows])),
                                   "std": float(np.std([r[k] for r in rows]))}
                               for k in ("mean", "peak", "peak_phase")}
        row["n_demos"] = len(demos)
        row["curve_grid"] = grid.tolist()
        row["curve_mean"] = np.mean(curves, axis=0).tolist()
        row["curve_std"] = np.std(curves, axis=0).tolist()
        out[str(prim)] = row
    return out


def teacher_near(dataset: FeedbackDataset, tilt_deg: float
                 ) -> dict[str, dict[str, dict[str, Any]]]:
    """:func:`teacher_stats` at each of :func:`teacher_settings`, keyed by ``f"{s:g}"``.

    Parameters
    ----------
    dataset : FeedbackDataset
        A simulated dataset.
    tilt_deg : float
        The real trial's board roll, deg.
    """
    return {f"{s:g}": teacher_stats(dataset, s)
            for s in teacher_settings([d.roll_deg for d in dataset.demos], tilt_deg)}
