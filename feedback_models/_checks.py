"""Parameter checks of the feedback-model constructors.

Each raises :class:`ValueError` as ``"{name}: must be ..., got {value!r}"`` (or
``expected ...``), naming the parameter, the value and the allowed range.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["check_float", "check_int", "check_layers"]


def check_int(name: str, value: Any, lo: int, hi: int | None = None) -> int:
    """Validate an integer knob; ValueError names the parameter, value and range."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ValueError(f"{name}: expected an int, got {value!r}")
    if value < lo or (hi is not None and value > hi):
        rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise ValueError(f"{name}: must be {rng}, got {value!r}")
    return int(value)


def check_float(
    name: str, value: Any, lo: float, hi: float | None = None, *, lo_open: bool = False,
    hi_open: bool = False,
) -> float:
    """Validate a float knob; ValueError names the parameter, value and range."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ValueError(f"{name}: expected a number, got {value!r}")
    v = float(value)
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo)
    if hi is not None:
        ok = ok and (v < hi if hi_open else v <= hi)
    if not ok:
        lb = "(" if lo_open else "["
        ub = ")" if hi_open else "]"
        raise ValueError(f"{name}: must be in {lb}{lo}, {'inf' if hi is None else hi}{ub}, "
                         f"got {value!r}")
    return v


def check_layers(name: str, value: Any, allow_empty: bool = True) -> tuple[int, ...]:
    """Validate a tuple of layer widths."""
    try:
        t = tuple(value)
    except TypeError:
        raise ValueError(f"{name}: expected a tuple of positive ints, got {value!r}") from None
    if not allow_empty and len(t) == 0:
        raise ValueError(f"{name}: needs at least one layer, got ()")
    for w in t:
        if isinstance(w, bool) or not isinstance(w, int | np.integer) or w < 1:
            raise ValueError(f"{name}: expected a tuple of positive ints, got {value!r}")
    return tuple(int(w) for w in t)

