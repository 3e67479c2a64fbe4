"""The projection model: list scheduling longest first, Amdahl's law with overheads.

    T(N) = s + c + makespan_LPT({t_j + o}, N),   T_serial = s + sum_j t_j,

with s the driver's serial share, c the backend's fixed start-up (and shut-down), o its
per-job overhead and t_j each job's own time, all in seconds.
"""

from __future__ import annotations

import heapq
from collections.abc import Sequence
from typing import Any

__all__ = ["lpt_makespan", "project_wall_time"]


def lpt_makespan(durations: Sequence[float], workers: int) -> float:
    """Wall time [s] of jobs of the given durations on ``workers`` workers, longest first.

    Each job goes to the worker that frees up first (list scheduling of the jobs sorted
    by decreasing duration, LPT), as a pool or Ray does with the benchmark's job order.

    Parameters
    ----------
    durations : sequence of float
        Job durations [s], each >= 0.
    workers : int
        Workers (>= 1).

    Returns
    -------
    float
        The time [s] at which the last job ends (0 for no jobs).
    """
    if workers < 1:
        raise ValueError(f"workers={workers!r} is out of range; allowed: integers >= 1")
    if any(d < 0 for d in durations):
        raise ValueError("durations must be >= 0 [s]")
    free = [0.0] * min(workers, max(1, len(durations)))
    heapq.heapify(free)
    end = 0.0
    for d in sorted(durations, reverse=True):
        t = heapq.heappop(free) + d
        end = max(end, t)
        heapq.heappush(free, t)
    return end


def project_wall_time(durations: Sequence[float], workers: Sequence[int], *,
                      serial_s: float = 0.0, startup_s: float = 0.0,
                      per_job_s: float = 0.0) -> dict[str, Any]:
    """Projected wall time [s] of a job list on N workers (the module docstring's model).

    Parameters
    ----------
    durations : sequence of float
        Each job's own time [s].
    workers : sequence of int
        Worker counts N to project to.
    serial_s : float
        Serial share s [s]: work of the driver that does not parallelise.
    startup_s : float
        Fixed start-up (and shut-down) c of the backend [s].
    per_job_s : float
        Per-job overhead o [s], added to every job (negative values count as 0).

    Returns
    -------
    dict
        ``serial_s`` (T_serial = s + sum t_j), ``work_s`` (sum t_j), ``serial_fraction``
        (s / T_serial, Amdahl's f), ``longest_job_s``, ``jobs`` and ``wall_s``:
        ``{str(N): T(N)}``, with ``speedup``: ``{str(N): T_serial / T(N)}``.
    """
    o = max(0.0, float(per_job_s))
    work = float(sum(durations))
    t_serial = float(serial_s) + work
    wall = {str(n): float(serial_s) + float(startup_s)
            + lpt_makespan([d + o for d in durations], int(n)) for n in workers}
    return {"jobs": len(durations), "work_s": work, "serial_s": t_serial,
            "serial_fraction": float(serial_s) / t_serial if t_serial > 0 else 0.0,
            "longest_job_s": max(durations, default=0.0), "wall_s": wall,
            "speedup": {n: t_serial / w if w > 0 else float("nan") for n, w in wall.items()}}
