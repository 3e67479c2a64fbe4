"""Zero-velocity-crossing (ZVC) segmentation (Fod, Mataric & Jenkins 2002).

Used by the demo pipeline to split each demonstration into primitives:

* end of primitive 1 = ``stop`` of the first moving interval of the z
  velocity (the hand goes down and stops at contact);
* start of primitive 3 = ``start`` of the moving interval of the y velocity
  (the forward scrape).
"""

from __future__ import annotations

import numpy as np
from scipy.signal import butter, sosfiltfilt

from ._validate import finite_array, nonneg_float, positive_float

__all__ = ["segment_zero_velocity"]


def _descend(speed: np.ndarray, i: int, step: int, limit: int, floor: float,
             lookahead: int) -> int:
    """Index of the first local minimum of ``speed`` below ``floor`` met when
    walking from ``i`` in direction ``step`` (stops at ``limit``). A minimum
    counts only if no lower value follows within ``lookahead`` samples, which
    steps over ripples from residual noise."""
    while i != limit:
        if speed[i] < floor:
            j_end = i + step * lookahead
            lo, hi = (i + 1, min(j_end, limit) + 1) if step > 0 else (max(j_end, limit), i)
            if hi <= lo or speed[lo:hi].min() >= speed[i]:
                break
        i += step
    return i


def segment_zero_velocity(velocity: np.ndarray, dt: float, *, cutoff_hz: float = 5.0,
                          speed_threshold: float = 0.005, refine_window_s: float = 0.5,
                          min_duration_s: float = 0.2) -> np.ndarray:
    """Moving intervals of a 1-D velocity signal by zero-velocity crossings.

    1. Low-pass the velocity with a zero-phase 2nd-order Butterworth filter
       (``sosfiltfilt``), so filtering does not shift the boundaries.
    2. Mark samples whose filtered speed ``|v|`` exceeds ``speed_threshold`` as
       moving; each still -> moving / moving -> still transition is a crossing.
    3. Refine each crossing by a local-minimum search of the filtered ``|v|``:
       walk from the crossing towards the still side (backwards for a start,
       forwards for a stop) while ``|v|`` keeps decreasing, at most
       ``refine_window_s``; the first local minimum is the zero-velocity
       point. A threshold crossing of a smooth bell-shaped profile happens
       well after the motion really starts (and before it really stops), so
       this refinement is what makes the boundaries accurate. Local minima
       caused by noise above ``speed_threshold / 2`` are stepped over.
    4. Drop moving intervals shorter than ``min_duration_s``.

    Parameters
    ----------
    velocity : array_like, shape (T,)
        Velocity samples (any unit, e.g. m/s).
    dt : float
        Sample period, s.
    cutoff_hz : float, default 5
        Low-pass cut-off, Hz; must be below the Nyquist frequency ``1/(2 dt)``.
    speed_threshold : float, default 0.005
        Speed separating still from moving, same unit as ``velocity``.
    refine_window_s : float, default 0.5
        Search window for the local-minimum refinement, s (0 disables it).
    min_duration_s : float, default 0.2
        Shortest moving interval kept, s.

    Returns
    -------
    ndarray of int, shape (n, 2)
        ``[start, stop)`` sample indices of each *moving* interval, in time
        order: ``start`` is the first moving sample (the refined ZVC before the
        motion), ``stop`` is one past the last (the refined ZVC after it). An
        interval still moving at the end of the signal stops at ``T``.

    Examples
    --------
    Primitive 1 ends where the downward z motion stops::

        end_p1 = segment_zero_velocity(vz, dt)[0, 1]
        start_p3 = segment_zero_velocity(vy, dt)[0, 0]
    """
    v = finite_array("velocity", velocity, ndim=1)
    dt = positive_float("dt", dt)
    nyq = 0.5 / dt
    cutoff_hz = positive_float("cutoff_hz", cutoff_hz)
    if cutoff_hz >= nyq:
        raise ValueError(f"cutoff_hz must be in (0, {nyq:g}) Hz (below Nyquist for dt={dt}), "
                         f"got {cutoff_hz!r}")
    speed_threshold = positive_float("speed_threshold", speed_threshold)
    refine = int(round(nonneg_float("refine_window_s", refine_window_s) / dt))
    min_len = int(round(nonneg_float("min_duration_s", min_duration_s) / dt))
    n = v.shape[0]
    sos = butter(2, cutoff_hz, btype="low", fs=1.0 / dt, output="sos")
    # sosfiltfilt needs more samples than its padding; short signals are used
    # unfiltered rather than rejected.
    speed = np.abs(sosfiltfilt(sos, v)) if n > 15 else np.abs(v)
    moving = speed > speed_threshold
    edges = np.diff(moving.astype(np.int8))
    starts = [int(i) for i in np.flatnonzero(edges == 1) + 1]
    stops = [int(i) for i in np.flatnonzero(edges == -1) + 1]
    if moving[0]:
        starts.insert(0, 0)
    if moving[-1]:
        stops.append(n)
    out = []
    half = 0.2 * speed_threshold
    look = max(1, int(round(0.02 / dt)))  # 20 ms
    for s, e in zip(starts, stops, strict=True):
        if refine and s > 0:
            s = _descend(speed, s, -1, max(0, s - refine), half, look)
        if refine and e < n:
            e = _descend(speed, e - 1, +1, min(n - 1, e - 1 + refine), half, look) + 1
        if e - s >= max(min_len, 1):
            out.append((s, e))
    return np.asarray(out, dtype=np.int64).reshape(-1, 2)
