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

from asm_envs.errors import ConfigError

__all__ = ["check_all_finite", "check_choice", "check_finite", "check_int", "check_layers",
           "check_shape", "fail", "require", "short_repr"]


def short_repr(value: Any) -> str:
    """Compact repr of a value for error messages (arrays beyond 6 entries are summarised)."""
    if isinstance(value, np.ndarray):
        if value.size > 6:
            return f"<array of shape {value.shape}, dtype {value.dtype}>"
        return f"array({value.tolist()!r})"  # one line, whatever the ndim
    return repr(value)


def fail(name: str, value: Any, allowed: str, *, problem: str = "is out of range"
         ) -> ConfigError:
    """The error of every check: ``"{name}={value!r} {problem}; allowed: {allowed}"``.

    A :class:`~asm_envs.errors.ConfigError`, hence a ``ValueError``. Returned, not raised,
    so callers write ``raise fail(...)`` (and ``from None``).
    """
    return ConfigError(f"{name}={short_repr(value)} {problem}; allowed: {allowed}")


def require(name: str, value: Any, ok: bool, allowed: str) -> None:
    """Raise ``ValueError`` naming ``name``, ``value`` and ``allowed`` unless ``ok``."""
    if not ok:
        raise fail(name, value, allowed)


def check_choice(name: str, value: Any, allowed: Sequence) -> None:
    """Raise ``ValueError`` unless ``value`` is one of ``allowed``."""
    if value not in allowed:
        raise fail(name, value, str(tuple(allowed)), problem="is not supported")


def check_finite(name: str, value: Any, *, low: float = -math.inf, high: float = math.inf,
                 low_open: bool = False, high_open: bool = False) -> float:
    """``value`` as a finite float in [low, high] (ends open with ``low_open``/``high_open``).

    Booleans are rejected: ``True`` as a learning rate is a bug, not 1.0.
    """
    interval = ("finite numbers" if math.isinf(low) and math.isinf(high) else
                f"{'(' if low_open else '['}{low}, {high}{')' if high_open else ']'}")
    if isinstance(value, (bool, np.bool_, str, bytes)):
        raise fail(name, value, interval, problem="is not a number")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise fail(name, value, interval, problem="is not a number") from None
    ok = (math.isfinite(v) and (v < high if high_open else v <= high)
          and (v > low if low_open else v >= low))
    if not ok:
        raise fail(name, value, interval)
    return v


def check_int(name: str, value: Any, low: int, high: int | None = None) -> int:
    """``value`` as an int in [low, high] (no upper bound if ``high`` is None).

    Only integers are accepted (``np.integer`` included); ``2.0`` and ``True`` are not.
    """
    allowed = f"integers >= {low}" if high is None else f"integers in [{low}, {high}]"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise fail(name, value, allowed, problem="is not an integer")
    if value < low or (high is not None and value > high):
        raise fail(name, value, allowed)
    return int(value)


def check_layers(name: str, value: Any, *, allow_empty: bool = True) -> tuple[int, ...]:
    """``value`` as a tuple of positive layer widths (at least one unless ``allow_empty``)."""
    allowed = "a tuple of positive ints" + ("" if allow_empty else " (at least one)")
    try:
        widths = tuple(value)
    except TypeError:
        raise fail(name, value, allowed) from None
    if not allow_empty and len(widths) == 0:
        raise fail(name, value, allowed)
    for w in widths:
        if isinstance(w, (bool, np.bool_)) or not isinstance(w, (int, np.integer)) or w < 1:
            raise fail(name, value, allowed)
    return tuple(int(w) for w in widths)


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
        raise fail(f"{name}.shape", actual,
                   allowed if allowed is not None else _shape_text(shape))


def check_all_finite(name: str, array: Any) -> None:
    """Raise ``ValueError`` unless every entry of ``array`` is finite."""
    a = np.asarray(array, dtype=np.float64)
    if not np.all(np.isfinite(a)):
        bad = int(a.size - np.count_nonzero(np.isfinite(a)))
        shown = (short_repr(a) if a.size <= 6
                 else f"<array of shape {a.shape} with {bad} NaN or inf>")
        raise ConfigError(f"{name}={shown} is out of range; allowed: finite values "
                          "(no NaN or inf)")
