"""The driver :func:`run_jobs`: resume, run on a backend, store, report failures."""

from __future__ import annotations

import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from asm_envs._checks import check_choice, check_int, fail
from asm_envs.parallel.backends import _run_process, _run_ray
from asm_envs.parallel.jobs import (
    InvalidResult,
    Job,
    JobFailure,
    JobsFailedError,
    JsonStore,
    ResultStore,
    _call,
)
from asm_envs.parallel.threads import _blas_threads, _environ, _thread_env

__all__ = ["BACKENDS", "DEFAULT_BACKEND", "run_jobs"]

BACKENDS: tuple[str, ...] = ("serial", "process", "ray")
"""The execution backends of :func:`run_jobs`."""

DEFAULT_BACKEND = "process"
"""The backend the subcommands use unless told otherwise (a local process pool)."""

#: Individual warnings about stored results that are not reused; the rest are counted.
_MAX_INVALID_WARNINGS = 5


def run_jobs(
    jobs: Sequence[Job],
    backend: str = DEFAULT_BACKEND,
    *,
    workers: int = 2,
    store: ResultStore | None = None,
    ray_address: str | None = None,
    max_retries: int = 3,
    threads_per_job: int | None = 1,
    progress: bool = True,
    desc: str = "jobs",
    unit: str = "job",
    fail_fast: bool = False,
) -> list[Any]:
    """Run ``jobs`` (or resume them) on ``backend``; their results in submission order.

    Parameters
    ----------
    jobs : sequence of Job
        The work. Two jobs may not share an output file.
    backend : {"serial", "process", "ray"}
        Where the jobs run (module docstring).
    workers : int
        Jobs running at once (>= 1): the processes of the pool; with Ray, the CPUs of
        the local instance it starts and the tasks kept in flight (on a cluster too).
        Ignored by ``"serial"``.
    store : ResultStore, optional
        How results are stored and checked on resume (default :class:`JsonStore`).
    ray_address : str, optional
        Ray only: the address of a running cluster (``"auto"``, ``"HOST:6379"``,
        ``"ray://HOST:10001"``; see ``ray start --head``). None starts a local Ray
        instance with ``workers`` CPUs (and stops it at the end). If Ray is already
        initialised in this process, that instance is used and left running.
    max_retries : int
        Ray only: times a task is resubmitted after its worker process or node died
        (>= 0). An exception raised by the job itself is never retried.
    threads_per_job : int or None
        BLAS/OpenMP threads of each job (>= 1): the environment (:data:`THREAD_ENV`) of
        the pool's and Ray's workers; the serial backend sets the OpenBLAS libraries
        already loaded in this process to it for the duration (Linux). None leaves the
        thread settings alone (the numbers may then differ in the last bits).
    progress : bool
        Show a tqdm progress bar of finished jobs (on stderr).
    desc : str
        The progress bar's label.
    unit : str
        What the progress bar counts (e.g. ``"episode"``).
    fail_fast : bool
        Start no job after the first failure (the jobs already running finish and are
        stored), then raise :class:`JobsFailedError`. Default: run every job.

    Returns
    -------
    list
        One result per job, in the order of ``jobs``; stored results for resumed jobs.

    Raises
    ------
    ConfigError
        For a bad backend, worker count or retry count, duplicate outputs, or a Ray
        address that cannot be reached (the message says how to start a cluster).
    JobsFailedError
        After every job has run (with ``fail_fast``, after the running ones), if any
        raised or lost its worker; it carries the failures (arguments, tracebacks and,
        where they can be pickled, the exceptions) and the other results.
    """
    check_choice("backend", backend, BACKENDS)
    workers = check_int("workers", workers, 1)
    max_retries = check_int("max_retries", max_retries, 0)
    if threads_per_job is not None:
        threads_per_job = check_int("threads_per_job", threads_per_job, 1)
    if ray_address is not None and backend != "ray":
        raise fail("ray_address", ray_address, "None unless backend='ray'",
                   problem="is not supported")
    jobs = list(jobs)
    for j in jobs:
        if not isinstance(j, Job):
            raise fail("jobs", j, "a sequence of asm_envs.parallel.Job",
                       problem="is not supported")
    seen: dict[Path, int] = {}
    for i, j in enumerate(jobs):
        if j.output is None:
            continue
        key = Path(j.output).resolve()
        if key in seen:
            raise fail(f"jobs[{i}].output", str(j.output),
                       f"a file no other job writes (jobs[{seen[key]}] writes it too)")
        seen[key] = i
    st: ResultStore = store if store is not None else JsonStore()

    results: list[Any] = [None] * len(jobs)
    todo: list[int] = []
    invalid: list[str] = []
    for i, j in enumerate(jobs):
        if j.output is not None and Path(j.output).exists():
            try:
                results[i] = st.load(Path(j.output), j)
                continue
            except InvalidResult as exc:
                invalid.append(str(exc))
        todo.append(i)
    for text in invalid[:_MAX_INVALID_WARNINGS]:
        warnings.warn(text, UserWarning, stacklevel=2)
    if len(invalid) > _MAX_INVALID_WARNINGS:
        warnings.warn(f"... and {len(invalid) - _MAX_INVALID_WARNINGS} more stored results "
                      "that are not reused; running those jobs again", UserWarning,
                      stacklevel=2)

    from tqdm.auto import tqdm

    failures: list[JobFailure] = []
    bar = tqdm(total=len(jobs), initial=len(jobs) - len(todo), desc=desc, unit=unit,
               disable=not progress, file=sys.stderr)
    done = 0

    def finish(i: int, outcome: tuple[bool, Any]) -> bool:
        """Store or report one outcome; False once no further job may start."""
        nonlocal done
        ok, value = outcome
        job = jobs[i]
        done += 1
        if ok:
            if job.output is not None:
                st.save(Path(job.output), job, value)
            results[i] = value
        else:
            error, tb, exc = value
            failures.append(JobFailure(i, job.describe(), error, tb, exc))
            bar.write(f"job {i} failed: {job.describe()}: {error}", file=sys.stderr)
        bar.set_postfix_str(job.label(), refresh=False)
        bar.update()
        return not (fail_fast and failures)

    try:
        if todo:
            if backend == "serial":
                with _environ(_thread_env(threads_per_job)), _blas_threads(threads_per_job):
                    for i in todo:
                        if not finish(i, _call(jobs[i].fn, jobs[i].kwargs, False)):
                            break
            elif backend == "process":
                _run_process(jobs, todo, finish, workers=workers,
                             env=_thread_env(threads_per_job))
            else:
                _run_ray(jobs, todo, finish, workers=workers, address=ray_address,
                         max_retries=max_retries, env=_thread_env(threads_per_job))
    finally:
        bar.close()
    if failures:
        failures.sort(key=lambda f: f.index)
        raise JobsFailedError(failures, results, not_run=len(todo) - done)
    return results
