"""Error metrics for coupling-term regression.

The paper (Section "Experiments") scores every model by the normalized mean
squared error: "the mean squared prediction error divided by the target
coupling term's variance". We compute it per output dimension, so an
M-dimensional coupling term gives M numbers.
"""

from __future__ import annotations

import numpy as np

__all__ = ["nmse", "mean_nmse"]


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
    mse = np.mean((p - t) ** 2, axis=0)
    var = np.var(t, axis=0)
    out = np.empty_like(mse)
    pos = var > 0
    out[pos] = mse[pos] / var[pos]
    out[~pos] = np.where(mse[~pos] == 0.0, 0.0, np.inf)
    return out


def mean_nmse(pred: np.ndarray, target: np.ndarray) -> float:
    """Mean over output dimensions of :func:`nmse` (a scalar summary)."""
    return float(np.mean(nmse(pred, target)))
