"""The electrode-model knobs the tactile fit moves, and its unit search box.

The fit (``asm-envs fit-tactile``, :mod:`asm_envs.studies.fit_tactile`) searches the
physical ranges of :data:`asm_envs.sim.knob_ranges.TACTILE_KNOB_RANGES`, each mapped to
[0, 1] (log-spaced for a positive range): :func:`to_unit` and :func:`from_unit`.
:func:`to_config` turns a point of the box into a
:class:`~asm_envs.sim.tactile.TactileConfig`, resting the electrodes where their whole
range fits the 12-bit ADC.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from typing import Any

import numpy as np

from asm_envs.errors import ConfigError
from asm_envs.sim.knob_ranges import TACTILE_KNOB_RANGES
from asm_envs.sim.tactile import MAX_COUNT, TactileConfig, film_response_range

__all__ = [
    "BASELINE_SPREAD",
    "FIT_BASE",
    "KNOBS",
    "feasible_start",
    "fit_base",
    "from_unit",
    "knob",
    "read_start_config",
    "to_config",
    "to_unit",
]

#: Knobs of TactileConfig that the fit moves, with their search bounds: the physical ranges
#: of asm_envs.sim.knob_ranges, each with its source. There is no per-finger sensitivity:
#: no measurement on a sound finger supports one (the hand-208 trial's LF channels are
#: faulty).
KNOBS: dict[str, tuple[float, float]] = {
    name: (r.low, r.high) for name, r in TACTILE_KNOB_RANGES.items()}
#: The electrode model the fit starts from and keeps fixed outside KNOBS.
FIT_BASE: dict[str, Any] = {"finger_sensitivity": (1.0, 1.0)}
#: Spread of the resting counts over the electrodes of a sensor, at most [counts].
BASELINE_SPREAD = 200.0


def fit_base() -> TactileConfig:
    """The default TactileConfig with :data:`FIT_BASE` (the knobs the fit keeps)."""
    return dataclasses.replace(TactileConfig(), **FIT_BASE)


def knob(config: TactileConfig, name: str) -> float:
    """The value of knob ``name`` in ``config``."""
    return float(getattr(config, name))


def from_unit(u: np.ndarray) -> dict[str, float]:
    """Knob values from coordinates in [0, 1] (log-spaced for positive ranges).

    Parameters
    ----------
    u : ndarray
        One coordinate per knob of :data:`KNOBS`, in its order; clipped into [0, 1].
    """
    values: dict[str, Any] = {}
    for v, (name, (lo, hi)) in zip(np.clip(u, 0.0, 1.0), KNOBS.items(), strict=True):
        values[name] = float(lo * (hi / lo) ** v) if lo > 0 else float(lo + v * (hi - lo))
    return values


def to_unit(config: TactileConfig) -> np.ndarray:
    """Coordinates in [0, 1] of ``config``'s knobs, clipped into the search box."""
    u = []
    for name, (lo, hi) in KNOBS.items():
        v = min(max(float(knob(config, name)), lo), hi)
        u.append(math.log(v / lo) / math.log(hi / lo) if lo > 0 else (v - lo) / (hi - lo))
    return np.array(u)


def to_config(u: np.ndarray, base: TactileConfig, *, min_rise: float = 0.0) -> TactileConfig:
    """The TactileConfig at point ``u`` of the unit box, the other fields ``base``'s.

    Parameters
    ----------
    u : ndarray
        A point of the box (:func:`from_unit`).
    base : TactileConfig
        The fields outside :data:`KNOBS`.
    min_rise : float
        The largest rise above rest that a real electrode shows [counts]: the film law's
        largest rise must reach it.

    Raises
    ------
    ValueError
        An infeasible point: the electrode's range wider than the ADC, or narrower than
        ``min_rise``.
    """
    values: dict[str, Any] = from_unit(u)
    # rest the electrodes where their whole range fits the ADC (TactileConfig checks it);
    # a range wider than the ADC, or narrower than a real electrode's largest rise, is
    # infeasible and raises ValueError
    top, bottom = film_response_range(values["film_counts"], values["divider_ratio"])
    if top < min_rise:
        raise ValueError(f"largest rise {top:.0f} < the real {min_rise:.0f} counts")
    hi = min(bottom + BASELINE_SPREAD, MAX_COUNT - top)
    values["baseline_counts"] = (bottom, max(bottom, hi))
    return dataclasses.replace(base, **values)


def feasible_start(base: TactileConfig, min_rise: float) -> TactileConfig:
    """``base``, its film widened if its largest rise falls short of ``min_rise`` [counts].

    The film's gain grows until its largest rise clears the real one by 10 %, keeping the
    divider (and so the convexity); the resting counts move to where the range fits the
    ADC.
    """
    if base.response_range[0] >= min_rise:
        return base
    g = 1.1 * min_rise / (1.0 + base.divider_ratio)
    top, bottom = film_response_range(g, base.divider_ratio)
    return dataclasses.replace(base, film_counts=g,
                               baseline_counts=(bottom, min(bottom + BASELINE_SPREAD,
                                                            MAX_COUNT - top)))


def read_start_config(path: str | os.PathLike[str], base: TactileConfig) -> TactileConfig:
    """``base`` with the fitted knobs of an earlier ``fit.json`` (its ``"fitted"`` entry).

    Raises
    ------
    ConfigError
        Not a readable fit.json with valid knobs (the message says why).
    """
    try:
        with open(path, encoding="utf-8") as fh:
            earlier = json.loads(fh.read())["fitted"]
        values: dict[str, Any] = {
            k: (tuple(v) if isinstance(v, list) else v) for k, v in earlier.items()
            if k in {f.name for f in dataclasses.fields(TactileConfig)}}
        return dataclasses.replace(base, **values)
    except (OSError, KeyError, TypeError, ValueError) as exc:
        raise ConfigError(f"{os.fspath(path)}: not a readable fit.json with valid knobs "
                          f"({exc})") from None
