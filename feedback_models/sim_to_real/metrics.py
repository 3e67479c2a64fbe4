"""Scores of a model's prediction against the real coupling term, and the goals.

:func:`scores` scores one (trial, primitive): NMSE, MSE against the zero predictor's,
correlation and mean correction; :func:`pooled_scores` pools the trials, each weighted
equally (issue 30, item 6), as the paper scores several sessions; :func:`goal_checks`
reads the goals of issues 21 and 30 off those numbers (nothing is fitted);
:func:`trace_stats` summarises one roll trace (mean, peak, phase of the peak).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..metrics import nmse, pooled_nmse
from .protocol import GOAL_NMSE_MAX, PRIMS, TILT_ATOL_DEG

__all__ = ["goal_checks", "pooled_scores", "scores", "trace_stats"]


def scores(pred: np.ndarray, target: np.ndarray) -> dict[str, Any]:
    """NMSE, MSE against the zero predictor's, correlation and mean correction.

    Parameters
    ----------
    pred, target : ndarray, shape (n,)
        Predicted and real roll coupling term, rad.

    Returns
    -------
    dict
        ``nmse``, ``nmse_zero`` (NMSE of predicting 0), ``mse`` and ``mse_zero`` (mean
        squared error of the prediction and of predicting 0, rad^2), ``corr`` (Pearson
        over time; NaN for a constant prediction), ``mean_pred``, ``mean_real`` (rad),
        ``sign_agrees`` and ``ratio`` (``mean_pred / mean_real``).
    """
    pred = np.asarray(pred, dtype=np.float64)
    target = np.asarray(target, dtype=np.float64)
    if pred.shape != target.shape or pred.ndim != 1 or pred.size == 0:
        raise ValueError(f"pred and target must be equal non-empty 1-D arrays; got shapes "
                         f"{pred.shape} and {target.shape}")
    corr = (float(np.corrcoef(pred, target)[0, 1])
            if np.std(pred) > 0 and np.std(target) > 0 else float("nan"))
    mp, mr = float(pred.mean()), float(target.mean())
    return {"nmse": float(nmse(pred, target)[0]),
            "nmse_zero": float(nmse(np.zeros_like(target), target)[0]),
            "mse": float(np.mean((pred - target) ** 2)),
            "mse_zero": float(np.mean(target ** 2)),
            "corr": corr, "mean_pred": mp, "mean_real": mr,
            "sign_agrees": bool(np.sign(mp) == np.sign(mr) and mr != 0),
            "ratio": mp / mr if mr != 0 else float("nan")}


def pooled_scores(preds: Sequence[np.ndarray], targets: Sequence[np.ndarray]
                  ) -> dict[str, Any]:
    """Pooled NMSE over trials, each weighted equally, against the zero predictor's.

    Parameters
    ----------
    preds, targets : sequence of ndarray, shape (n_i,)
        Per trial, the predicted and real roll coupling term, rad.

    Returns
    -------
    dict
        ``nmse`` and ``nmse_zero`` (:func:`feedback_models.metrics.pooled_nmse` of the
        prediction and of predicting 0), ``below_zero`` (the floor: better than 0) and
        ``below_one`` (the goal), ``n_trials``.
    """
    nm = float(pooled_nmse(preds, targets)[0])
    nz = float(pooled_nmse([np.zeros_like(np.asarray(t, dtype=np.float64))
                            for t in targets], targets)[0])
    return {"nmse": nm, "nmse_zero": nz, "below_zero": bool(nm < nz),
            "below_one": bool(nm < 1.0), "n_trials": len(targets)}


def goal_checks(trial_scores: Mapping[str, Mapping[str, Mapping[str, float]]],
                tilts_deg: Mapping[str, float], *, prims: Sequence[int] = PRIMS,
                nmse_max: float = GOAL_NMSE_MAX,
                pooled: Mapping[str, Mapping[str, Any]] | None = None) -> dict[str, Any]:
    """The sim-to-real goals of issues 21 and 30 on one model family's scores, as measured.

    On every trial and primitive (1) ``nmse < nmse_max`` and (2) ``mse < mse_zero``
    (better than predicting zero), and, where the scores hold ``mean_real``, (3) the sign
    of the mean correction right (issue 30); (4) per primitive, for every pair of trials of
    different tilts, the higher tilt's ``mean_pred`` is the larger (signed), as on the
    robot, where the real correction grows with the tilt; and with ``pooled`` (issue 30),
    per primitive (5) the pooled NMSE below the zero predictor's (the floor) and (6) below
    1 (the goal). A NaN fails its check. Nothing is fitted here: the verdict is read off
    the numbers.

    Parameters
    ----------
    trial_scores : mapping
        ``trial_scores[trial][str(prim)]`` holds ``nmse``, ``mse``, ``mse_zero`` and
        ``mean_pred`` (rad) of one family on the primary target (:func:`scores`).
    tilts_deg : mapping of str to float
        Board roll of each trial, deg; every trial of ``trial_scores`` needs one.
    prims : sequence of int, default (2, 3)
        The primitives checked.
    nmse_max : float, default 1.0
        Bound of goal 1 (1 is the NMSE of predicting the real mean).
    pooled : mapping, optional
        ``pooled[str(prim)]``: :func:`pooled_scores` of the family over the trials.

    Returns
    -------
    dict
        ``checks``: one dict per check with ``goal`` (``"nmse_below"``,
        ``"mse_below_zero_predictor"`` or ``"mean_pred_rises_with_tilt"``), ``prim``,
        ``trial`` (or ``trials``, low tilt first), ``value`` and ``bound`` (or
        ``values`` and ``tilts_deg``) and ``passed`` (bool, or None where a primitive
        has no two trials of different tilts); ``passed`` (all checks passed; None if
        one could not be evaluated), ``n_checks``, ``n_failed``, ``n_not_evaluated``.

    Raises
    ------
    ValueError
        If there is no trial, or a trial has no tilt or lacks a primitive or a score.
    """
    if not trial_scores:
        raise ValueError("trial_scores is empty; the goals need at least one trial")
    missing = [t for t in trial_scores if t not in tilts_deg]
    if missing:
        raise ValueError(f"tilts_deg has no tilt for trial(s) {missing}")
    need = ("nmse", "mse", "mse_zero", "mean_pred")
    for t, per in trial_scores.items():
        for prim in prims:
            row = per.get(str(prim))
            if row is None or any(k not in row for k in need):
                raise ValueError(f"trial_scores[{t!r}][{str(prim)!r}] must hold {need}")
    checks: list[dict[str, Any]] = []
    for t, per in trial_scores.items():
        for prim in prims:
            s = per[str(prim)]
            nm, mse, mz = float(s["nmse"]), float(s["mse"]), float(s["mse_zero"])
            checks.append({"goal": "nmse_below", "trial": t, "prim": int(prim),
                           "value": nm, "bound": float(nmse_max),
                           "passed": bool(nm < nmse_max)})
            checks.append({"goal": "mse_below_zero_predictor", "trial": t, "prim": int(prim),
                           "value": mse, "bound": mz, "passed": bool(mse < mz)})
            if "mean_real" in s:
                mp, mr = float(s["mean_pred"]), float(s["mean_real"])
                checks.append({"goal": "sign_right", "trial": t, "prim": int(prim),
                               "value": mp, "bound": mr,
                               "passed": bool(mr != 0.0 and np.sign(mp) == np.sign(mr))})
    by_tilt = sorted(trial_scores, key=lambda t: float(tilts_deg[t]))
    for prim in prims:
        pairs = [(lo, hi) for lo, hi in itertools.combinations(by_tilt, 2)
                 if float(tilts_deg[hi]) - float(tilts_deg[lo]) > TILT_ATOL_DEG]
        if not pairs:
            checks.append({"goal": "mean_pred_rises_with_tilt", "prim": int(prim),
                           "trials": list(by_tilt), "passed": None,
                           "note": "needs two trials of different tilts"})
        for lo, hi in pairs:
            v_lo = float(trial_scores[lo][str(prim)]["mean_pred"])
            v_hi = float(trial_scores[hi][str(prim)]["mean_pred"])
            checks.append({"goal": "mean_pred_rises_with_tilt", "prim": int(prim),
                           "trials": [lo, hi],
                           "tilts_deg": [float(tilts_deg[lo]), float(tilts_deg[hi])],
                           "values": [v_lo, v_hi], "passed": bool(v_hi > v_lo)})
    if pooled is not None:
        for prim in prims:
            ps = pooled[str(prim)]
            nm, nz = float(ps["nmse"]), float(ps["nmse_zero"])
            checks.append({"goal": "pooled_below_zero_predictor", "prim": int(prim),
                           "trial": "pooled", "value": nm, "bound": nz,
                           "passed": bool(nm < nz)})
            checks.append({"goal": "pooled_below_one", "prim": int(prim), "trial": "pooled",
                           "value": nm, "bound": float(nmse_max),
                           "passed": bool(nm < nmse_max)})
    verdicts = [c["passed"] for c in checks]
    n_none = sum(v is None for v in verdicts)
    n_failed = sum(v is False for v in verdicts)
    return {"checks": checks, "passed": None if n_none else n_failed == 0,
            "n_checks": len(checks), "n_failed": n_failed, "n_not_evaluated": n_none}


def trace_stats(t: np.ndarray, duration: float, c: np.ndarray) -> dict[str, float]:
    """Mean, signed peak (largest magnitude) and phase of the peak of one roll trace.

    ``t`` in s since the primitive's start, ``duration`` in s, ``c`` in rad; the phase of
    the peak is ``t / duration`` there (0 at the start, 1 at the end).
    """
    k = int(np.argmax(np.abs(c)))
    return {"mean": float(np.mean(c)), "peak": float(c[k]),
            "peak_phase": float(t[k] / duration)}
