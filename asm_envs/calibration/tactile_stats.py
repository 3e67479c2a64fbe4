"""One set of statistics for any tactile recording: the real robot's trial or a simulated
dataset, computed by the same code so that the two can be compared side by side.

Each recording is one demonstration: per primitive its sensor-trace deviation
``dS = S_actual - S_expected`` and its raw counts, both at the 100 Hz electrode rate, and
optionally the roll coupling term ``C_target``. The statistics (all in counts unless
stated) are those of the tactile-calibration table:

* ``rms``: RMS of ``dS`` over channels and samples (pooled over the recordings);
* ``top_share``: share of the power ``sum dS^2`` in the ``n_top`` strongest channels, per
  demo (median over demos);
* ``pc1_share``: variance share of the first principal component of one demo's ``dS``
  (centred over its samples), median over demos;
* ``dims_one_demo``: components one demo needs for ``variance`` of its variance, median;
* ``dims_pooled``: the same for the pooled pairs of all recordings passed as ``pooled``
  (the whole dataset, every setting): the PCA the PCA+RBF family sees;
* ``white_noise``: first-difference standard deviation / sqrt 2 of the raw counts, per
  channel, median channel, median over demos -- the white part of the noise, since a
  slow signal hardly changes between two 100 Hz samples;
* ``strongest``: the ``n_top`` strongest channels by pooled power, each with the sign of
  its mean deviation;
* primitive-1 loading, from the raw counts of primitive 1 zeroed at the mean of its first
  ``n_offset`` samples (the authors' offset removal): each channel's *excursion* is its
  zeroed value of largest magnitude; ``loading_max`` is the largest ``|excursion|``
  (median over demos) and ``loading_rising`` the share of the ``n_top`` largest
  excursions that are positive (median over demos);
* ``c_roll_std``: standard deviation of the roll coupling term over all samples.

Nothing here fits or tunes anything; it only measures.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from asm_envs._checks import require

__all__ = ["BANDS", "TactileRecording", "band_report", "components_for", "principal_variances",
           "tactile_statistics"]


@dataclass(frozen=True)
class TactileRecording:
    """The tactile part of one demonstration, per primitive, at the 100 Hz electrode rate.

    Attributes
    ----------
    dS : mapping of int to ndarray, shape (k_i, n_channels)
        Sensor-trace deviation per primitive ``i`` [counts].
    raw : mapping of int to ndarray, shape (k_i, n_channels)
        Raw (or offset-removed) counts per primitive, the same samples as ``dS``.
    c_roll : mapping of int to ndarray, shape (k_i,), optional
        Roll coupling term per primitive, if known.
    label : str
        Free-form name (demo id), for messages.
    """

    dS: Mapping[int, np.ndarray]
    raw: Mapping[int, np.ndarray]
    c_roll: Mapping[int, np.ndarray] = field(default_factory=dict)
    label: str = ""

    def __post_init__(self) -> None:
        for name in ("dS", "raw"):
            table = getattr(self, name)
            for prim, arr in table.items():
                a = np.asarray(arr, dtype=np.float64)
                if a.ndim != 2 or a.shape[0] < 2:
                    raise ValueError(f"{self.label or 'recording'}: {name}[{prim}] has shape "
                                     f"{a.shape}; expected (k >= 2, n_channels)")
                if not np.all(np.isfinite(a)):
                    raise ValueError(f"{self.label or 'recording'}: {name}[{prim}] contains "
                                     "NaN or inf")


def principal_variances(x: np.ndarray) -> np.ndarray:
    """Variances of the principal components of the samples ``x`` (n, d), largest first.

    The eigenvalues of the covariance of ``x`` centred over its samples, clipped at 0
    against round-off [units of ``x`` squared].
    """
    x = np.asarray(x, dtype=np.float64)
    x = x - x.mean(axis=0)
    return np.clip(np.linalg.eigvalsh(x.T @ x / len(x))[::-1], 0.0, None)


def components_for(share: np.ndarray, variance: float) -> int:
    """Components a cumulative variance ``share`` needs to reach ``variance``."""
    return int(np.searchsorted(share, variance - 1e-12) + 1)


def _dims_for(x: np.ndarray, variance: float) -> tuple[int, float]:
    """Components of the centred ``x`` needed for ``variance``, and the first one's share."""
    ev = principal_variances(x)
    total = float(ev.sum())
    if total <= 0.0:
        return 0, 0.0
    return components_for(np.cumsum(ev) / total, variance), float(ev[0] / total)


def _loading(raw1: np.ndarray, n_offset: int, n_top: int) -> tuple[float, float]:
    """Largest primitive-1 excursion and the share of the ``n_top`` largest that rise."""
    zeroed = raw1 - raw1[:n_offset].mean(axis=0)
    idx = np.argmax(np.abs(zeroed), axis=0)
    exc = zeroed[idx, np.arange(zeroed.shape[1])]
    top = np.argsort(-np.abs(exc))[:n_top]
    return float(np.abs(exc[top[0]])), float(np.mean(exc[top] > 0))


def tactile_statistics(
    recordings: Sequence[TactileRecording],
    *,
    pooled: Sequence[TactileRecording] | None = None,
    primitives: Sequence[int] = (2, 3),
    channel_names: Sequence[str] | None = None,
    n_top: int = 6,
    variance: float = 0.99,
    n_offset: int = 5,
) -> dict[str, Any]:
    """The calibration statistics of ``recordings`` (see the module docstring).

    Parameters
    ----------
    recordings : sequence of TactileRecording
        The demos to describe, e.g. the real trial, or the simulated demos of one setting.
    pooled : sequence of TactileRecording, optional
        The demos whose pooled pairs give ``dims_pooled`` (e.g. the whole dataset); None
        leaves ``dims_pooled`` out.
    primitives : sequence of int
        Primitives whose ``dS`` statistics are computed.
    channel_names : sequence of str, optional
        Names of the channels (default ``"ch<k>"``).
    n_top : int
        Number of strongest channels (the table uses 6).
    variance : float
        Variance share for the PCA dimension counts, in (0, 1].
    n_offset : int
        Samples of primitive 1 averaged into the offset for the loading statistics.

    Returns
    -------
    dict
        ``{"n_demos": int, "primitives": {prim: {...}}, "loading": {...} or None}`` with
        the keys of the module docstring; values are floats, ints, or lists of
        ``{"channel", "name", "sign", "power_share"}`` for ``strongest``.
    """
    recs = list(recordings)
    require("recordings", len(recs), len(recs) >= 1, ">= 1 recording")
    require("n_top", n_top, isinstance(n_top, int) and n_top >= 1, "an integer >= 1")
    require("variance", variance, 0.0 < variance <= 1.0, "(0, 1]")
    require("n_offset", n_offset, n_offset >= 1, ">= 1")
    n_ch = np.asarray(recs[0].dS[primitives[0]]).shape[1]
    names = list(channel_names) if channel_names is not None else [f"ch{k}" for k in
                                                                   range(n_ch)]
    require("channel_names", len(names), len(names) == n_ch, f"{n_ch} names")
    out: dict[str, Any] = {"n_demos": len(recs), "primitives": {}}
    for prim in primitives:
        per_demo = [np.asarray(r.dS[prim], dtype=np.float64) for r in recs]
        stacked = np.concatenate(per_demo)
        power = np.sum(stacked**2, axis=0)
        order = np.argsort(-power)
        means = stacked.mean(axis=0)
        top_share, pc1, dims, noise = [], [], [], []
        for r, x in zip(recs, per_demo, strict=True):
            p = np.sum(x**2, axis=0)
            top_share.append(float(np.sort(p)[::-1][:n_top].sum() / max(p.sum(), 1e-300)))
            d, s1 = _dims_for(x, variance)
            dims.append(d)
            pc1.append(s1)
            raw = np.asarray(r.raw[prim], dtype=np.float64)
            noise.append(float(np.median(np.std(np.diff(raw, axis=0), axis=0)) / np.sqrt(2)))
        row: dict[str, Any] = {
            "rms": float(np.sqrt(np.mean(stacked**2))),
            "top_share": float(np.median(top_share)),
            "pc1_share": float(np.median(pc1)),
            "dims_one_demo": float(np.median(dims)),
            "dims_one_demo_range": [int(min(dims)), int(max(dims))],
            "white_noise": float(np.median(noise)),
            "strongest": [
                {"channel": int(k), "name": names[k], "sign": int(np.sign(means[k])),
                 "power_share": float(power[k] / max(power.sum(), 1e-300))}
                for k in order[:n_top]
            ],
        }
        if pooled is not None:
            x = np.concatenate([np.asarray(r.dS[prim], dtype=np.float64) for r in pooled])
            row["dims_pooled"] = _dims_for(x, variance)[0]
        c = [np.asarray(r.c_roll[prim], dtype=np.float64) for r in recs if prim in r.c_roll]
        if c:
            row["c_roll_std"] = float(np.concatenate(c).std())
        out["primitives"][int(prim)] = row
    if all(1 in r.raw for r in recs):
        loads = [_loading(np.asarray(r.raw[1], dtype=np.float64), n_offset, n_top)
                 for r in recs]
        out["loading"] = {"max_excursion": float(np.median([x[0] for x in loads])),
                          "rising_share": float(np.median([x[1] for x in loads]))}
    else:
        out["loading"] = None
    return out


#: The calibration bands of the tactile-calibration issue: statistic -> (low, high).
#: ``dims_pooled`` has one upper bound per primitive (the paper's PCA kept 7 and 6).
BANDS: dict[str, Any] = {
    "rms": (8.0, 45.0),
    "top_share": (0.85, 1.0),
    "pc1_share": (0.8, 1.0),
    "dims_pooled": {2: (1, 8), 3: (1, 7)},
    "white_noise": (0.4, 0.8),
    "loading_max": (200.0, 700.0),
    "loading_rising": (0.7, 1.0),
}


def band_report(stats: Mapping[str, Any], bands: Mapping[str, Any] | None = None
                ) -> list[dict[str, Any]]:
    """Check :func:`tactile_statistics` output against the calibration bands.

    Returns
    -------
    list of dict
        One row per (statistic, primitive): ``statistic``, ``primitive`` (None for the
        loading), ``value``, ``low``, ``high``, ``inside``.
    """
    bands = BANDS if bands is None else bands
    rows = []
    for prim, row in stats["primitives"].items():
        for key in ("rms", "top_share", "pc1_share", "white_noise", "dims_pooled"):
            if key not in bands or key not in row:
                continue
            lo, hi = bands[key][prim] if isinstance(bands[key], Mapping) else bands[key]
            v = row[key]
            rows.append({"statistic": key, "primitive": prim, "value": v, "low": lo,
                         "high": hi, "inside": bool(lo <= v <= hi)})
    load = stats.get("loading")
    if load is not None:
        for key, name in (("loading_max", "max_excursion"), ("loading_rising", "rising_share")):
            if key in bands:
                lo, hi = bands[key]
                v = load[name]
                rows.append({"statistic": key, "primitive": None, "value": v, "low": lo,
                             "high": hi, "inside": bool(lo <= v <= hi)})
    return rows
