"""Input checks shared by the DMP core.

Every check raises :class:`ValueError` in the one format of :mod:`asm_envs._checks`:
``"{name}={value!r} is out of range; allowed: {allowed}"``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from asm_envs._checks import check_finite, check_int, check_shape, fail

#: Fewest samples a demonstration may have. Forward differences need three
#: samples for one acceleration; twenty keeps the phase sampling meaningful.
MIN_DEMO_SAMPLES = 20


def positive_float(name: str, value: Any) -> float:
    """Return ``value`` as a finite float > 0."""
    return check_finite(name, value, low=0.0, low_open=True)


def nonneg_float(name: str, value: Any) -> float:
    """Return ``value`` as a finite float >= 0."""
    return check_finite(name, value, low=0.0)


def int_at_least(name: str, value: Any, minimum: int) -> int:
    """Return ``value`` as an int >= ``minimum``."""
    return check_int(name, value, minimum)


def finite_array(name: str, value: Any, *, ndim: int | None = None,
                 shape: tuple[int | None, ...] | None = None) -> np.ndarray:
    """Return ``value`` as a float64 array, checking finiteness and shape.

    ``shape`` entries that are ``None`` match any length.
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise fail(name, value, "a numeric array", problem="is not numeric") from None
    if ndim is not None and arr.ndim != ndim:
        raise fail(f"{name}.ndim", arr.ndim, str(ndim))
    if shape is not None:
        check_shape(name, arr, shape)
    if not np.all(np.isfinite(arr)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise fail(f"{name}[{', '.join(map(str, bad))}]", float(arr[bad]),
                   "finite values (no NaN or inf)")
    return arr


def unit_quaternions(name: str, value: Any, *, tol: float = 1e-3) -> np.ndarray:
    """Return ``value`` (..., 4) normalised, rejecting norms far from 1.

    Small deviations (|norm - 1| <= ``tol``, e.g. from float32 logging) are
    normalised away; larger ones almost always mean a wrong convention or
    corrupted data, so they are an error rather than silently fixed.
    """
    arr = finite_array(name, value)
    if arr.ndim < 1 or arr.shape[-1] != 4:
        raise fail(f"{name}.shape", arr.shape, "(..., 4) quaternions (w, x, y, z)")
    norm = np.linalg.norm(arr, axis=-1, keepdims=True)
    dev = np.abs(norm - 1.0)
    if np.any(dev > tol):
        i = np.unravel_index(int(np.argmax(dev)), dev.shape)[:-1]
        where = ", ".join(str(int(k)) for k in i)
        raise fail(f"|{name}[{where}]|", float(norm[i][0]),
                   f"unit quaternions (|norm - 1| <= {tol})")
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
            raise fail(name, demos, "an array (T, D) or a sequence of them") from None
        if items and np.ndim(items[0]) == 0:
            items = [np.asarray(demos)[:, None]]
    if not items:
        raise fail(f"len({name})", 0, "at least one demonstration")
    out: list[np.ndarray] = []
    for i, d in enumerate(items):
        arr = finite_array(f"{name}[{i}]", d)
        if arr.ndim == 1:
            arr = arr[:, None]
        if arr.ndim != 2:
            raise fail(f"{name}[{i}].shape", arr.shape, "(T, D)")
        if width is not None and arr.shape[1] != width:
            raise fail(f"{name}[{i}].shape", arr.shape, f"(T, {width})")
        if arr.shape[0] < MIN_DEMO_SAMPLES:
            raise fail(f"len({name}[{i}])", arr.shape[0], f">= {MIN_DEMO_SAMPLES} samples")
        if out and arr.shape[1] != out[0].shape[1]:
            raise fail(f"{name}[{i}].shape", arr.shape,
                       f"(T, {out[0].shape[1]}) like {name}[0]: all demos share D")
        out.append(arr)
    return out


def per_demo_dt(name: str, dt: Any, n_demos: int) -> list[float]:
    """A positive dt per demo from a scalar or a sequence of length ``n_demos``."""
    if np.ndim(dt) == 0:
        return [positive_float(name, dt)] * n_demos
    vals = list(np.asarray(dt, dtype=object).ravel())
    if len(vals) != n_demos:
        raise fail(f"len({name})", len(vals), f"a scalar or one entry per demo ({n_demos})")
    return [positive_float(f"{name}[{i}]", v) for i, v in enumerate(vals)]


def check_step(dt: float, tau: float, alpha: float, alpha_g: float) -> None:
    """Reject (dt, tau) pairs for which the explicit-Euler integrator is unusable.

    The discrete transformation system has a double pole at 1 - alpha dt/(2 tau)
    and the discrete goal system a pole at 1 - alpha_g dt/tau; both must stay in
    (0, 1) for a monotone, stable response.
    """
    limit = tau / max(alpha / 2.0, alpha_g)
    if dt >= limit:
        raise fail("dt", dt, f"< tau / max(alpha/2, alpha_g) = {limit:.6g} s for a stable "
                   f"explicit-Euler rollout (tau={tau!r})")
