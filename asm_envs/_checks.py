"""Parameter checks shared by every floor of the package (the only check helpers).

Each raises :class:`ValueError` in one format, ``"{name}={value!r} is out of range;
allowed: {allowed}"`` (or ``is not supported`` / ``is not a number``), so a user always
sees which knob, what they passed and what would be accepted. Array checks use the same
format on the array's shape (``"{name}.shape=(3, 6) is out of range; allowed: (n, 7)"``)
or its values (``"... allowed: finite values (no NaN or inf)"``). Values are never clipped.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["check_all_finite", "check_choice", "check_finite", "check_shape", "require"]


def require(name: str, value: Any, ok: bool, allowed: str) -> None:
    """Raise ``ValueError`` naming ``name``, ``value`` and ``allowed`` unless ``ok``."""
    if not ok:
        raise ValueError(f"{name}={value!r} is out of range; allowed: {allowed}")


def check_choice(name: str, value: Any, allowed: Sequence) -> None:
    """Raise ``ValueError`` unless ``value`` is one of ``allowed``."""
    if value not in allowed:
        raise ValueError(f"{name}={value!r} is not supported; allowed: {tuple(allowed)}")


def check_finite(name: str, value: Any, *, low: float = -math.inf, high: float = math.inf,
                 low_open: bool = False) -> float:
    """``value`` as a float in [low, high] (or (low, high] if ``low_open``)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} is not a number; allowed: [{low}, {high}]") from None
    ok = math.isfinite(v) and v <= high and (v > low if low_open else v >= low)
    if not ok:
        bracket = "(" if low_open else "["
        raise ValueError(f"{name}={value!r} is out of range; allowed: {bracket}{low}, {high}]")
    return v


def _shape_text(shape: Sequence[int | None]) -> str:
    dims = ["n" if d is None else str(int(d)) for d in shape]
    return "(" + ", ".join(dims) + ("," if len(dims) == 1 else "") + ")"


def check_shape(name: str, array: Any, shape: Sequence[int | None], *,
                allowed: str | None = None) -> None:
    """Raise ``ValueError`` unless ``np.shape(array)`` matches ``shape``.

    ``None`` in ``shape`` matches any length along that axis; ``allowed`` overrides the
    text of the accepted shapes (e.g. ``"(T >= 2, 7)"``).
    """
    actual = tuple(int(d) for d in np.shape(array))
    ok = len(actual) == len(shape) and all(
        e is None or a == e for a, e in zip(actual, shape, strict=True))
    if not ok:
        raise ValueError(f"{name}.shape={actual!r} is out of range; allowed: "
                         f"{allowed if allowed is not None else _shape_text(shape)}")


def check_all_finite(name: str, array: Any) -> None:
    """Raise ``ValueError`` unless every entry of ``array`` is finite."""
    a = np.asarray(array, dtype=np.float64)
    if not np.all(np.isfinite(a)):
        shown = repr(a) if a.size <= 16 else f"<array of shape {a.shape} with NaN or inf>"
        raise ValueError(f"{name}={shown} is out of range; allowed: finite values "
                         "(no NaN or inf)")
