"""Input checks shared by the DMP core.

Every check raises :class:`ValueError` naming the parameter, the offending
value and the allowed range, as required by the project conventions.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

#: Fewest samples a demonstration may have. Forward differences need three
#: samples for one acceleration; twenty keeps the phase sampling meaningful.
MIN_DEMO_SAMPLES = 20


def _short(value: Any) -> str:
    """Compact repr of a value for error messages (arrays get summarised)."""
    if isinstance(value, np.ndarray):
        if value.size <= 6:
            return np.array2string(value, precision=6)
        return f"array(shape={value.shape}, dtype={value.dtype})"
    return repr(value)


def positive_float(name: str, value: Any) -> float:
    """Return ``value`` as a finite float > 0."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number > 0, got {_short(value)}") from None
    if not math.isfinite(v) or v <= 0.0:
        raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
    return v


def nonneg_float(name: str, value: Any) -> float:
    """Return ``value`` as a finite float >= 0."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number >= 0, got {_short(value)}") from None
    if not math.isfinite(v) or v < 0.0:
        raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
    return v


def int_at_least(name: str, value: Any, minimum: int) -> int:
    """Return ``value`` as an int >= ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer >= {minimum}, got {_short(value)}")
    if int(value) < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {int(value)}")
    return int(value)


def finite_array(name: str, value: Any, *, ndim: int | None = None,
                 shape: tuple[int | None, ...] | None = None) -> np.ndarray:
    """Return ``value`` as a float64 array, checking finiteness and shape.

    ``shape`` entries that are ``None`` match any length.
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a numeric array, got {_short(value)}") from None
    if ndim is not None and arr.ndim != ndim:
        raise ValueError(f"{name} must have {ndim} dimension(s), got shape {arr.shape}")
    if shape is not None:
        ok = arr.ndim == len(shape) and all(
            s is None or s == a for s, a in zip(shape, arr.shape, strict=True))
        if not ok:
            want = "(" + ", ".join("any" if s is None else str(s) for s in shape) + ")"
            raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(
            f"{name} must be finite (no NaN/inf); found {arr[tuple(bad)]!r} at index "
            f"{tuple(int(i) for i in bad)}")
    return arr


def unit_quaternions(name: str, value: Any, *, tol: float = 1e-3) -> np.ndarray:
    """Return ``value`` (..., 4) normalised, rejecting norms far from 1.

    Small deviations (|norm - 1| <= ``tol``, e.g. from float32 logging) are
    normalised away; larger ones almost always mean a wrong convention or
    corrupted data, so they are an error rather than silently fixed.
    """
    arr = finite_array(name, value)
    if arr.ndim < 1 or arr.shape[-1] != 4:
        raise ValueError(f"{name} must have shape (..., 4) (w, x, y, z), got {arr.shape}")
    norm = np.linalg.norm(arr, axis=-1, keepdims=True)
    dev = np.abs(norm - 1.0)
    if np.any(dev > tol):
        i = np.unravel_index(int(np.argmax(dev)), dev.shape)[:-1]
        raise ValueError(
            f"{name} must contain unit quaternions (|norm - 1| <= {tol}); found norm "
            f"{float(norm[i][0]):.6g} at index {tuple(int(k) for k in i)}")
    return arr / norm


def demo_list(name: str, demos: Any, *, width: int | None) -> list[np.ndarray]:
    """Normalise one demo (T, D) or a sequence of demos to a list of 2-D arrays.

    All demos must share the same number of columns (``width`` if given) and
    have at least :data:`MIN_DEMO_SAMPLES` samples.
    """
    if isinstance(demos, np.ndarray) and demos.ndim == 2:
        items = [demos]
    elif isinstance(demos, np.ndarray) and demos.ndim == 1:
        items = [demos[:, None]]
    else:
        try:
            items = list(demos)
        except TypeError:
            raise ValueError(f"{name} must be an array (T, D) or a sequence of them, "
                             f"got {_short(demos)}") from None
        if items and np.ndim(items[0]) == 0:
            items = [np.asarray(demos)[:, None]]
    if not items:
        raise ValueError(f"{name} must contain at least one demonstration, got 0")
    out: list[np.ndarray] = []
    for i, d in enumerate(items):
        arr = finite_array(f"{name}[{i}]", d)
        if arr.ndim == 1:
            arr = arr[:, None]
        if arr.ndim != 2:
            raise ValueError(f"{name}[{i}] must have shape (T, D), got {arr.shape}")
        if width is not None and arr.shape[1] != width:
            raise ValueError(f"{name}[{i}] must have {width} columns, got shape {arr.shape}")
        if arr.shape[0] < MIN_DEMO_SAMPLES:
            raise ValueError(f"{name}[{i}] must have at least {MIN_DEMO_SAMPLES} samples, "
                             f"got {arr.shape[0]}")
        if out and arr.shape[1] != out[0].shape[1]:
            raise ValueError(f"{name}[{i}] has {arr.shape[1]} columns but {name}[0] has "
                             f"{out[0].shape[1]}; all demos must share the dimension")
        out.append(arr)
    return out


def per_demo_dt(name: str, dt: Any, n_demos: int) -> list[float]:
    """A positive dt per demo from a scalar or a sequence of length ``n_demos``."""
    if np.ndim(dt) == 0:
        return [positive_float(name, dt)] * n_demos
    vals = list(np.asarray(dt, dtype=object).ravel())
    if len(vals) != n_demos:
        raise ValueError(f"{name} must be a scalar or have one entry per demo ({n_demos}), "
                         f"got {len(vals)} entries")
    return [positive_float(f"{name}[{i}]", v) for i, v in enumerate(vals)]


def check_step(dt: float, tau: float, alpha: float, alpha_g: float) -> None:
    """Reject (dt, tau) pairs for which the explicit-Euler integrator is unusable.

    The discrete transformation system has a double pole at 1 - alpha dt/(2 tau)
    and the discrete goal system a pole at 1 - alpha_g dt/tau; both must stay in
    (0, 1) for a monotone, stable response.
    """
    limit = tau / max(alpha / 2.0, alpha_g)
    if dt >= limit:
        raise ValueError(f"dt must be < tau / max(alpha/2, alpha_g) = {limit:.6g} s for a "
                         f"stable explicit-Euler rollout, got dt={dt!r} (tau={tau!r})")
