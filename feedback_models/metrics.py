"""Error metrics for coupling-term regression.

The paper (Section "Experiments") scores every model by the normalized mean
squared error: "the mean squared prediction error divided by the target
coupling term's variance". We compute it per output dimension, so an
M-dimensional coupling term gives M numbers. :func:`pooled_nmse` scores several
trials (e.g. sessions) at once, each weighted equally.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["nmse", "mean_nmse", "pooled_nmse"]


def _as_2d(name: str, a: np.ndarray) -> np.ndarray:
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim == 1:
        # A single output dimension may be passed as a flat vector.
        arr = arr[:, None]
    if arr.ndim != 2:
        raise ValueError(f"{name}: expected shape (n,) or (n, M), got {arr.shape}")
    return arr


def nmse(pred: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Normalized mean squared error per output dimension.

    ``NMSE_m = mean_n (pred[n, m] - target[n, m])**2 / var_n(target[:, m])``,
    with the population variance (``ddof=0``), as in the paper's Section
    "Experiments". Predicting the target mean gives 1, a perfect fit gives 0,
    and the value is invariant to an affine rescaling applied to both
    arguments.

    Parameters
    ----------
    pred, target : ndarray, shape (n,) or (n, M)
        Predictions and targets; a 1-D array is one output dimension.

    Returns
    -------
    ndarray, shape (M,)
        NMSE of each output dimension. Where the target is constant
        (variance 0) the ratio is undefined; we return 0 if the prediction is
        exact and ``inf`` otherwise, rather than NaN, so that early stopping
        and ``min`` over steps stay well defined.

    Raises
    ------
    ValueError
        If the shapes differ or there are no samples.
    """
    p = _as_2d("pred", pred)
    t = _as_2d("target", target)
    if p.shape != t.shape:
        raise ValueError(f"pred and target shapes differ: {p.shape} vs {t.shape}")
    if p.shape[0] == 0:
        raise ValueError("pred: at least one sample is needed for NMSE")
    return _normalized(np.mean((p - t) ** 2, axis=0), np.var(t, axis=0))


def _normalized(mse: np.ndarray, var: np.ndarray) -> np.ndarray:
    """``mse / var`` per dimension; where ``var`` is 0: 0 for an exact fit, else ``inf``."""
    out = np.empty_like(mse)
    pos = var > 0
    out[pos] = mse[pos] / var[pos]
    out[~pos] = np.where(mse[~pos] == 0.0, 0.0, np.inf)
    return out


def mean_nmse(pred: np.ndarray, target: np.ndarray) -> float:
    """Mean over output dimensions of :func:`nmse` (a scalar summary)."""
    return float(np.mean(nmse(pred, target)))


def pooled_nmse(preds: Sequence[np.ndarray], targets: Sequence[np.ndarray]) -> np.ndarray:
    """NMSE over several trials, each weighted equally, per output dimension.

    ``NMSE_m = mean_i MSE_i,m / (mean_i var_i,m + var_i mean_i,m)``: the mean over trials
    of each trial's mean squared error, over the variance of the pooled target when every
    trial carries the same weight (the law of total variance: the mean within-trial
    variance plus the variance of the trial means, both population variances). A long
    trial does not outweigh a short one, and a model that gets each trial's mean
    correction right is credited for it, since the spread of the means counts as variance
    to explain. With one trial, or trials of equal length, it is :func:`nmse` of the
    concatenated trials.

    Parameters
    ----------
    preds, targets : sequence of ndarray, each of shape (n_i,) or (n_i, M)
        Per trial, the predictions and targets (the same shape within a trial, the same
        M across trials).

    Returns
    -------
    ndarray, shape (M,)
        Pooled NMSE of each output dimension; 0 for an exact prediction of a constant
        pooled target and ``inf`` for an inexact one, as :func:`nmse`.

    Raises
    ------
    ValueError
        If no trial is given, the counts differ, a trial is empty, or shapes disagree.
    """
    if len(preds) == 0 or len(preds) != len(targets):
        raise ValueError(f"preds and targets must hold the same number (>= 1) of trials; "
                         f"got {len(preds)} and {len(targets)}")
    mse, var, mean = [], [], []
    for i, (p_i, t_i) in enumerate(zip(preds, targets, strict=True)):
        p, t = _as_2d(f"preds[{i}]", p_i), _as_2d(f"targets[{i}]", t_i)
        if p.shape != t.shape or p.shape[0] == 0:
            raise ValueError(f"trial {i}: pred and target must share a non-empty shape; got "
                             f"{p.shape} and {t.shape}")
        mse.append(np.mean((p - t) ** 2, axis=0))
        var.append(np.var(t, axis=0))
        mean.append(t.mean(axis=0))
    widths = {m.shape for m in mse}
    if len(widths) != 1:
        raise ValueError(f"trials have different output dimensions: {sorted(widths)}")
    return _normalized(np.mean(mse, axis=0),
                       np.mean(var, axis=0) + np.var(np.stack(mean), axis=0))
