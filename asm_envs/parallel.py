"""One execution layer for embarrassingly parallel work: :func:`run_jobs`.

The benchmark of the feedback models (family x primitive x fold), the dataset
collection (one demonstration per job) and the RL benchmark (method x seed x tilt) are
lists of independent, seeded function calls. :func:`run_jobs` runs such a list on one
of three backends and gives the same results on each:

``"serial"``
    In this process, one job after the other (debugging, profiling).
``"process"`` (the default of the scripts)
    A local pool of ``workers`` spawned processes.
``"ray"``
    Ray tasks, on a local Ray instance of ``workers`` CPUs or on an existing cluster
    (``ray_address``). Ray is imported only here, when this backend is used, so
    ``import asm_envs`` imports neither Ray nor Optuna.

What every backend shares:

* **A job** (:class:`Job`) is a picklable call ``fn(**kwargs)``. ``fn`` is a top-level
  function and draws all of its randomness from its arguments (a seed among them), never
  from a global generator, so the backend and the worker it lands on cannot change its
  result. That is what makes the numbers identical across backends.
* **Its own output.** With ``job.output`` set, the result is written there atomically
  (``asm_envs.atomic``) by this process as soon as the job finishes, through a
  :class:`ResultStore` (:class:`JsonStore` by default). Results travel back from the
  workers, so the workers of a cluster need no shared file system.
* **Resume.** A job whose output exists and loads as a valid result is not run again;
  its stored result is returned. So a run killed mid-way (or one that lost a worker)
  redoes only the jobs that had not finished. A stored result that fails the store's
  check (damaged, or computed with another configuration) is run again, with a warning.
* **Failures stay local.** A job that raises does not stop the others. Its arguments
  and traceback are reported, the other results are still written, and at the end
  :class:`JobsFailedError` lists every failure. A rerun retries only the failed jobs.
  With ``fail_fast=True`` (for callers that want the first error, such as
  :func:`asm_envs.evaluation.evaluate`) no job is started after the first failure; the
  jobs already running still finish and are stored. Each :class:`JobFailure` carries the
  job's exception object as well when it survives a pickle round trip, so such a caller
  can re-raise it.
* **Retries on Ray** happen only when a worker process or node is lost
  (``max_retries``), never because our code raised (``retry_exceptions=False``, and
  job exceptions are caught inside the task anyway).
* **Order.** Results come back in submission order, whichever backend ran them and in
  whatever order the jobs finished.
* **One BLAS thread per job** by default (``threads_per_job``): the pool and Ray
  workers are started with ``OMP_NUM_THREADS`` and friends set, since several
  multi-threaded BLAS libraries on a few cores oversubscribe them (measured 25x slower
  for the ridge SVD of the RBF families with two OpenBLAS threads per worker).
* **A progress bar** (tqdm) counts finished jobs, resumed ones included.

See ``docs/parallel.md`` for the Ray cluster set-up.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import json
import multiprocessing as mp
import os
import pickle
import sys
import traceback
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from asm_envs._checks import check_choice, check_int, fail
from asm_envs.atomic import atomic_write_json
from asm_envs.errors import AsmEnvsError

__all__ = [
    "BACKENDS",
    "DEFAULT_BACKEND",
    "THREAD_ENV",
    "InvalidResult",
    "Job",
    "JobFailure",
    "JobsFailedError",
    "JsonStore",
    "ResultStore",
    "WorkerTraceback",
    "add_backend_arguments",
    "check_backend_arguments",
    "run_jobs",
]

BACKENDS: tuple[str, ...] = ("serial", "process", "ray")
"""The execution backends of :func:`run_jobs`."""

DEFAULT_BACKEND = "process"
"""The backend the scripts use unless told otherwise (a local process pool)."""

THREAD_ENV: tuple[str, ...] = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                               "NUMEXPR_NUM_THREADS", "VECLIB_MAXIMUM_THREADS")
"""Thread-count variables set in every worker (read when numpy / torch are imported)."""

#: Individual warnings about stored results that are not reused; the rest are counted.
_MAX_INVALID_WARNINGS = 5


# -------------------------------------------------------------------------- jobs


@dataclass(frozen=True)
class Job:
    """One seeded function call ``fn(**kwargs)`` with its own output file.

    Attributes
    ----------
    fn : callable
        A top-level (importable, hence picklable) function. It must take all of its
        randomness from ``kwargs`` (a seed), so that any backend gives the same result.
    kwargs : mapping of str to object
        Its keyword arguments; picklable.
    output : Path or None
        Where the result is stored (atomically, by the driver, see :class:`ResultStore`),
        and what a rerun checks to skip the job. None: never stored, always run.
    name : str
        Short label for the progress bar and the failure report (default: ``fn``'s name).
    """

    fn: Callable[..., Any]
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    output: Path | None = None
    name: str = ""

    def label(self) -> str:
        """The name shown in the progress bar and in failure reports."""
        return self.name or getattr(self.fn, "__qualname__", repr(self.fn))

    def describe(self) -> str:
        """``label(key=value, ...)``, long values shortened (for the failure report)."""
        parts = []
        for k, v in self.kwargs.items():
            text = repr(v)
            parts.append(f"{k}={text if len(text) <= 120 else text[:117] + '...'}")
        return f"{self.label()}({', '.join(parts)})"


class InvalidResult(AsmEnvsError):
    """Raised by :meth:`ResultStore.load`: the stored result cannot be reused; run again.

    The message says why (it is shown as a warning).
    """


class ResultStore(Protocol):
    """How results are written to and read back from a job's output file."""

    def save(self, path: Path, job: Job, result: Any) -> None:
        """Write ``result`` of ``job`` to ``path`` atomically (the file appears whole)."""

    def load(self, path: Path, job: Job) -> Any:
        """The stored result of ``job`` at ``path`` (an existing file).

        Raises
        ------
        InvalidResult
            If the file cannot be reused (damaged, other configuration): the job runs
            again. Any other exception stops :func:`run_jobs` before a job is started.
        """


@dataclass(frozen=True)
class JsonStore:
    """A :class:`ResultStore` of JSON files (``asm_envs.atomic.atomic_write_json``).

    Python's ``json`` writes floats with ``repr``, which reads back to the same double,
    so a stored result equals the computed one bit for bit (NaN and inf included).

    Parameters
    ----------
    encode : callable, optional
        ``encode(result) -> JSON-ready object`` (default: the result itself).
    decode : callable, optional
        ``decode(document, job) -> result``; raises :class:`InvalidResult` (or
        ``KeyError`` / ``TypeError`` / ``ValueError``, treated alike) for a document that
        does not belong to ``job`` (default: the document itself).
    """

    encode: Callable[[Any], Any] | None = None
    decode: Callable[[Any, Job], Any] | None = None

    def save(self, path: Path, job: Job, result: Any) -> None:
        """Write ``encode(result)`` as JSON, atomically."""
        atomic_write_json(path, self.encode(result) if self.encode else result)

    def load(self, path: Path, job: Job) -> Any:
        """Read and decode ``path``; :class:`InvalidResult` if it is not valid."""
        try:
            doc = json.loads(Path(path).read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            raise InvalidResult(f"{path}: not a readable JSON result ({exc}); running "
                                f"{job.label()} again") from None
        if self.decode is None:
            return doc
        try:
            return self.decode(doc, job)
        except InvalidResult:
            raise
        except (KeyError, TypeError, ValueError) as exc:
            raise InvalidResult(f"{path}: not a result of {job.label()} "
                                f"({type(exc).__name__}: {exc}); running it again") from None


@dataclass(frozen=True)
class JobFailure:
    """A job that raised (or whose worker was lost).

    Attributes
    ----------
    index : int
        Position of the job in the submitted list.
    job : str
        The job with its arguments (:meth:`Job.describe`).
    error : str
        ``"ExceptionType: message"``.
    traceback : str
        The formatted traceback, from the worker.
    exception : BaseException or None
        The exception the job raised: the object itself on the serial backend, a copy
        (pickled back from the worker, without its traceback) on the others; None if it
        cannot be pickled, or for a lost worker.
    """

    index: int
    job: str
    error: str
    traceback: str
    exception: BaseException | None = field(default=None, compare=False, repr=False)


class WorkerTraceback(Exception):
    """The traceback text of a job that raised in a worker process, as an exception.

    Set as the ``__cause__`` of an exception re-raised from a :class:`JobFailure` of a
    pool or Ray job, so the worker's traceback is printed with it (as
    ``concurrent.futures`` does).
    """

    def __init__(self, text: str) -> None:
        super().__init__(text)
        self.text = text

    def __str__(self) -> str:
        return f"\n\"\"\"\n{self.text.rstrip()}\n\"\"\""


class JobsFailedError(AsmEnvsError, RuntimeError):
    """Some jobs failed; the others finished and their results are stored.

    Attributes
    ----------
    failures : list of JobFailure
    results : list
        Every job's result in submission order, None for the failed ones (and, with
        ``fail_fast``, for the jobs that were not started).
    not_run : int
        Jobs not started because of ``fail_fast`` (0 otherwise).
    """

    def __init__(self, failures: list[JobFailure], results: list[Any], not_run: int = 0
                 ) -> None:
        self.failures = failures
        self.results = results
        self.not_run = int(not_run)
        others = ("the others finished and are stored" if not not_run else
                  f"{not_run} were not started after the first failure, the others "
                  "finished and are stored")
        lines = [f"{len(failures)} of {len(results)} jobs failed ({others}; rerun the "
                 "same command to retry only the failed and unstarted ones):"]
        for f in failures:
            lines += [f"--- job {f.index}: {f.job}", f"{f.error}", f.traceback.rstrip()]
        super().__init__("\n".join(lines))


def _portable(exc: BaseException) -> BaseException | None:
    """``exc`` if a pickle round trip reproduces it (so it can leave a worker), else None."""
    try:
        pickle.loads(pickle.dumps(exc))
    except Exception:  # noqa: BLE001 - any failure means "cannot travel"
        return None
    return exc


def _call(fn: Callable[..., Any], kwargs: Mapping[str, Any], portable: bool = True,
          ) -> tuple[bool, Any]:
    """Run one job: ``(True, result)`` or ``(False, (error, traceback, exception))``.

    Exceptions of the job are caught here, in the worker, so they never look like a lost
    worker to the backend (no retry) and never take the pool down. ``exception`` is the
    exception object, or None when ``portable`` (it has to be pickled back from a worker)
    and it does not survive a pickle round trip.
    """
    try:
        return True, fn(**kwargs)
    except Exception as exc:  # noqa: BLE001 - reported with the job's arguments
        return False, (f"{type(exc).__name__}: {exc}", traceback.format_exc(),
                       _portable(exc) if portable else exc)


# ---------------------------------------------------------------------- run_jobs


def _thread_env(threads: int | None) -> dict[str, str]:
    return {} if threads is None else {k: str(threads) for k in THREAD_ENV}


#: Symbol names of OpenBLAS's thread setter/getter: plain builds and the ``scipy_openblas``
#: builds that numpy and scipy wheels bundle (``64_``: the ILP64 one of numpy).
_OPENBLAS_PREFIXES = ("openblas_", "scipy_openblas_")
_OPENBLAS_SUFFIXES = ("", "64_")


def _loaded_openblas() -> list[tuple[Any, Any]]:
    """``(set_num_threads, get_num_threads)`` of every OpenBLAS loaded in this process.

    Linux only (the loaded libraries are read from ``/proc/self/maps``); elsewhere, or
    when none is found, an empty list.
    """
    import ctypes

    try:
        maps = Path("/proc/self/maps").read_text()
    except OSError:
        return []
    paths = sorted({line.split()[-1] for line in maps.splitlines()
                    if "openblas" in line.rsplit("/", 1)[-1].lower()
                    and line.split()[-1].startswith("/")})
    found = []
    for lib_path in paths:
        try:
            lib = ctypes.CDLL(lib_path)  # already loaded: the same handle, no new copy
        except OSError:
            continue
        for pre in _OPENBLAS_PREFIXES:
            for suf in _OPENBLAS_SUFFIXES:
                setter = getattr(lib, f"{pre}set_num_threads{suf}", None)
                getter = getattr(lib, f"{pre}get_num_threads{suf}", None)
                if setter is not None and getter is not None:
                    getter.restype = ctypes.c_int
                    found.append((setter, getter))
                    break
            else:
                continue
            break
    return found


@contextlib.contextmanager
def _blas_threads(threads: int | None) -> Iterator[None]:
    """Run a block with ``threads`` OpenBLAS threads in this process, then restore them.

    The serial backend runs jobs here, where numpy and scipy were loaded with this
    process's thread settings; OpenBLAS splits some reductions by thread, so a different
    thread count can change the last bits of a result. Pinning the count to the
    workers' makes the serial numbers equal the pool's and Ray's.
    """
    import ctypes

    if threads is None:
        yield
        return
    libs = _loaded_openblas()
    saved = [int(get()) for _, get in libs]
    for setter, _ in libs:
        setter(ctypes.c_int(threads))
    try:
        yield
    finally:
        for (setter, _), n in zip(libs, saved, strict=True):
            setter(ctypes.c_int(n))


@contextlib.contextmanager
def _environ(values: Mapping[str, str]) -> Iterator[None]:
    """Set environment variables while worker processes are spawned, then restore them."""
    saved = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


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


def _run_process(jobs: Sequence[Job], todo: Sequence[int],
                 finish: Callable[[int, tuple[bool, Any]], bool], *, workers: int,
                 env: Mapping[str, str]) -> None:
    """The ``"process"`` backend: spawned workers, results handled as they finish.

    Once ``finish`` returns False (``fail_fast``), the jobs not yet started are
    cancelled; the running ones are still collected.
    """
    ctx = mp.get_context("spawn")
    with _environ(env), cf.ProcessPoolExecutor(max_workers=min(workers, len(todo)),
                                               mp_context=ctx) as pool:
        futures = {pool.submit(_call, jobs[i].fn, jobs[i].kwargs): i for i in todo}
        try:
            for fut in cf.as_completed(futures):
                if fut.cancelled():
                    continue
                i = futures[fut]
                try:
                    outcome = fut.result()
                except cf.process.BrokenProcessPool as exc:
                    # The pool raises one shared exception object for every lost
                    # job: its message only (its traceback grows with each raise).
                    outcome = (False, (f"worker process lost ({exc})",
                                       "".join(traceback.format_exception_only(exc)), None))
                if not finish(i, outcome):
                    for other in futures:
                        other.cancel()
        except BaseException:
            for fut in futures:
                fut.cancel()
            raise


def _ray_connect(ray: Any, *, address: str | None, workers: int) -> bool:
    """Initialise Ray unless it is; True if this call started (and must stop) it."""
    if ray.is_initialized():
        return False
    try:
        if address is None:
            # "local": a fresh instance even if another cluster runs on this machine
            # (ray.init() alone would join it, then refuse num_cpus).
            ray.init(address="local", num_cpus=workers, include_dashboard=False,
                     log_to_driver=False)
        else:
            ray.init(address=address, log_to_driver=False)
    except (ConnectionError, ValueError, RuntimeError) as exc:
        where = "a local Ray instance" if address is None else f"the Ray cluster {address!r}"
        raise fail("ray_address", address,
                   "the address of a running cluster: start one with `ray start --head` "
                   "(it prints the address to join), or leave it unset for a local "
                   "instance", problem=f"could not be used ({where}: "
                   f"{type(exc).__name__}: {exc})") from exc
    return True


def _run_ray(jobs: Sequence[Job], todo: Sequence[int],
             finish: Callable[[int, tuple[bool, Any]], bool], *, workers: int,
             address: str | None, max_retries: int, env: Mapping[str, str]) -> None:
    """The ``"ray"`` backend: one task per job, at most ``workers`` in flight.

    Once ``finish`` returns False (``fail_fast``), no further task is submitted; the
    ones in flight are still collected.
    """
    try:
        import ray
        from ray.exceptions import RayError
    except ImportError as exc:
        raise fail("backend", "ray", "'serial' or 'process', or install the dist extra "
                   "(pip install 'asm-envs[dist]')", problem="is not available") from exc
    started = _ray_connect(ray, address=address, workers=workers)
    options: dict[str, Any] = {"num_cpus": 1, "max_retries": max_retries,
                               "retry_exceptions": False}
    if env:
        options["runtime_env"] = {"env_vars": dict(env)}
    remote_call = ray.remote(**options)(_call)
    queue = list(todo)
    pending: dict[Any, int] = {}
    try:
        while queue or pending:
            while queue and len(pending) < workers:
                i = queue.pop(0)
                pending[remote_call.remote(jobs[i].fn, jobs[i].kwargs)] = i
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                i = pending.pop(ref)
                try:
                    outcome = ray.get(ref)
                except RayError as exc:  # worker or node lost (retries spent), or unloadable
                    outcome = (False, (f"Ray could not run the task: its worker or node was "
                                       f"lost (after {max_retries} retries) or the task "
                                       f"could not be loaded ({type(exc).__name__}: {exc})",
                                       traceback.format_exc(), None))
                if not finish(i, outcome):
                    queue.clear()
    except BaseException:
        for ref in pending:
            with contextlib.suppress(Exception):
                ray.cancel(ref, force=True)
        raise
    finally:
        if started:
            ray.shutdown()


# ----------------------------------------------------------------- command line


def add_backend_arguments(parser: Any, *, workers_help: str = "jobs run at once") -> None:
    """Add ``--backend``, ``--workers`` and ``--ray-address`` to an argparse parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser
    workers_help : str
        What one worker runs, for ``--workers``'s help text.
    """
    parser.add_argument("--backend", choices=BACKENDS, default=DEFAULT_BACKEND,
                        help="where the jobs run: serial (this process), process (a local "
                             "pool of spawned processes) or ray (Ray tasks on a local "
                             "instance or, with --ray-address, a cluster); the numbers "
                             f"do not depend on it (default: {DEFAULT_BACKEND})")
    parser.add_argument("--workers", type=int, default=2, metavar="N",
                        help=f"{workers_help} (>= 1; the pool's processes, or Ray tasks "
                             "in flight and the local Ray instance's CPUs; ignored by "
                             "serial; default: 2)")
    parser.add_argument("--ray-address", default=None, metavar="ADDR",
                        help="join a running Ray cluster (started with `ray start --head`; "
                             "e.g. HEAD_IP:6379, or auto) instead of starting a local one; "
                             "needs --backend ray")


def check_backend_arguments(parser: Any, args: Any) -> None:
    """``parser.error`` (exit status 2) for bad ``--workers`` / ``--ray-address`` values."""
    if args.workers < 1:
        parser.error(f"--workers={args.workers} is out of range; allowed: integers >= 1")
    if args.ray_address is not None and args.backend != "ray":
        parser.error(f"--ray-address={args.ray_address!r} needs --backend ray "
                     f"(got --backend {args.backend})")
    if args.ray_address is not None and not args.ray_address.strip():
        parser.error("--ray-address='' is out of range; allowed: HOST:PORT, "
                     "ray://HOST:PORT or auto")
