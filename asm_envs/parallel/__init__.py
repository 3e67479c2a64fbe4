"""One execution layer for embarrassingly parallel work: :func:`run_jobs`.

The benchmark of the feedback models (family x primitive x fold), the dataset
collection (one demonstration per job) and the RL benchmark (method x seed x tilt) are
lists of independent, seeded function calls. :func:`run_jobs` runs such a list on one
of three backends and gives the same results on each:

``"serial"``
    In this process, one job after the other (debugging, profiling).
``"process"`` (the default of the subcommands)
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

Modules
-------
``jobs``
    :class:`Job`, the result stores, the failure records and the per-job call.
``threads``
    The thread counts of the jobs (:data:`THREAD_ENV`, OpenBLAS in this process).
``backends``
    The process pool and the Ray backend.
``run``
    :func:`run_jobs`, :data:`BACKENDS`, :data:`DEFAULT_BACKEND`.
``cli``
    The subcommands' ``--backend`` / ``--workers`` / ``--ray-address`` options.

This folder is its own floor, just above the package root's helpers (``docs/architecture.md``,
section "Floors"): it imports only ``asm_envs._checks``, ``atomic`` and ``errors``.
"""

from asm_envs.parallel.backends import _ray_connect as _ray_connect
from asm_envs.parallel.backends import _run_process as _run_process
from asm_envs.parallel.backends import _run_ray as _run_ray
from asm_envs.parallel.cli import add_backend_arguments, check_backend_arguments
from asm_envs.parallel.jobs import (
    InvalidResult,
    Job,
    JobFailure,
    JobsFailedError,
    JsonStore,
    ResultStore,
    WorkerTraceback,
)
from asm_envs.parallel.jobs import _call as _call
from asm_envs.parallel.jobs import _portable as _portable
from asm_envs.parallel.run import BACKENDS, DEFAULT_BACKEND, run_jobs
from asm_envs.parallel.threads import THREAD_ENV
from asm_envs.parallel.threads import _blas_threads as _blas_threads
from asm_envs.parallel.threads import _environ as _environ
from asm_envs.parallel.threads import _thread_env as _thread_env

# The private helpers above stay importable at the old module path (``asm_envs.parallel``
# was one module; tests and tools reach for ``_ray_connect`` and friends).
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
