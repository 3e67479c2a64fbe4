"""The measurements: the backends' overheads, the full benchmark's serial share, job timings.

The jobs measured are real jobs of the feedback-model benchmark
(:mod:`feedback_models.bench`); the overhead probe runs no-op jobs that pay the same
imports.
"""

from __future__ import annotations

import os
import statistics
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from asm_envs.datasets import load_dataset
from asm_envs.parallel import Job, run_jobs
from feedback_models.bench import DEFAULT_BUDGET, QUICK_BUDGET, Budget, build_jobs
from feedback_models.bench.jobs import job_key

__all__ = ["full_benchmark_serial_share", "job_numbers", "measure_overheads", "probe_job",
           "quantiles", "resolve_budget"]


def resolve_budget(name: str, max_steps: int | None = None) -> Budget:
    """The training budget of the measured jobs.

    Parameters
    ----------
    name : {"quick", "default"}
        :data:`feedback_models.bench.QUICK_BUDGET` or ``DEFAULT_BUDGET``.
    max_steps : int, optional
        Overrides the budget's max steps (and caps the autoencoder's).

    Returns
    -------
    Budget
    """
    budget = QUICK_BUDGET if name == "quick" else DEFAULT_BUDGET
    if max_steps is not None:
        budget = replace(budget, max_steps=max_steps,
                         ae_max_steps=min(budget.ae_max_steps, max_steps))
    return budget


def probe_job(*, index: int) -> dict[str, Any]:
    """A no-op job that imports the benchmark's job module: its end time and worker.

    Parameters
    ----------
    index : int
        The job's position (returned, so results can be checked for order).

    Returns
    -------
    dict
        ``index``, ``end_unix`` (wall-clock time at its end [s since the epoch]; the
        workers of a local run share the driver's clock) and ``pid``.
    """
    import feedback_models.bench.jobs  # noqa: F401 - the imports a real job pays

    return {"index": int(index), "end_unix": time.time(), "pid": os.getpid()}


def measure_overheads(backend: str, *, jobs: int = 20, ray_address: str | None = None,
                      ) -> dict[str, Any]:
    """Fixed start-up and per-job overhead of ``backend`` on 1 worker (no-op jobs).

    Parameters
    ----------
    backend : {"serial", "process", "ray"}
        The backend, started from scratch by :func:`asm_envs.parallel.run_jobs` (a local
        Ray instance of 1 CPU unless ``ray_address``).
    jobs : int
        Probe jobs (>= 2).
    ray_address : str, optional
        A running Ray cluster to measure instead of a local instance.

    Returns
    -------
    dict
        ``startup_s`` (to the first job's end), ``per_job_s`` (median gap between
        consecutive job ends), ``per_job_s_p90``, ``shutdown_s`` (last job's end to the
        return), ``fixed_s`` (start-up + shut-down) and ``wall_s`` [s].
    """
    t0 = time.time()
    res = run_jobs([Job(probe_job, {"index": i}, name=f"probe {i}") for i in range(jobs)],
                   backend, workers=1, ray_address=ray_address, progress=False)
    t1 = time.time()
    if [r["index"] for r in res] != list(range(jobs)):
        raise RuntimeError("probe results came back out of order")
    ends = sorted(r["end_unix"] for r in res)
    gaps = [b - a for a, b in zip(ends, ends[1:], strict=False)]
    startup, shutdown = ends[0] - t0, t1 - ends[-1]
    return {"backend": backend, "jobs": jobs, "startup_s": startup,
            "per_job_s": statistics.median(gaps),
            "per_job_s_p90": sorted(gaps)[int(0.9 * (len(gaps) - 1))],
            "shutdown_s": shutdown, "fixed_s": startup + shutdown, "wall_s": t1 - t0}


def job_numbers(results: Sequence[Any]) -> list[Any]:
    """The numbers of a run's job results (what must not depend on the backend).

    Parameters
    ----------
    results : sequence of feedback_models.bench.JobResult

    Returns
    -------
    list of tuple
        ``(family, prim, fold, nmse, info, weights as a list or None)`` per job.
    """
    return [(r.family, r.prim, r.fold, r.nmse, r.info,
             None if r.weights is None else r.weights.tolist()) for r in results]


def quantiles(values: Sequence[float]) -> dict[str, float]:
    """``min``, ``p10``, ``median``, ``p90``, ``max`` and ``mean`` of ``values`` (non-empty).

    The p10 and p90 are the sorted values at the rounded positions ``p (n - 1)``.
    """
    v = sorted(values)

    def q(p: float) -> float:
        return v[min(len(v) - 1, int(round(p * (len(v) - 1))))]

    return {"min": v[0], "p10": q(0.1), "median": statistics.median(v), "p90": q(0.9),
            "max": v[-1], "mean": statistics.fmean(v)}


def full_benchmark_serial_share(dataset: Path, families: Sequence[str],
                                prims: Sequence[int], seed: int, budget: Budget,
                                ) -> dict[str, Any]:
    """Driver time [s] of the full benchmark before its jobs run: load, build, hash.

    Parameters
    ----------
    dataset : Path
    families, prims : sequence
        Of the full benchmark (all families, primitives 2 and 3).
    seed : int
    budget : Budget

    Returns
    -------
    dict
        ``serial_s``, ``jobs`` (the full benchmark's job count), ``folds`` (K) and the
        measured job durations' keys ``(family, prim)`` of every job (``job_keys``).
    """
    t0 = time.perf_counter()
    ds = load_dataset(dataset)
    jobs = build_jobs(ds, families, prims, list(range(ds.n_folds)), seed, budget)
    seen: set[int] = set()
    for j in jobs:  # the data digests run_benchmark_jobs computes, once per fold
        if id(j.sets) not in seen:
            seen.add(id(j.sets))
            job_key(j)
    return {"serial_s": time.perf_counter() - t0, "jobs": len(jobs), "folds": ds.n_folds,
            "job_keys": [(j.family, j.prim) for j in jobs]}
