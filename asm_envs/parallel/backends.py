"""The two backends of :func:`~asm_envs.parallel.run_jobs` that leave this process.

``"process"``: a pool of spawned processes (:func:`_run_process`); ``"ray"``: Ray tasks on a
local instance or a cluster (:func:`_run_ray`; Ray is imported here, only when used). Both
hand each outcome to the driver's ``finish`` callback as it arrives, and stop submitting
once it returns False (``fail_fast``).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import multiprocessing as mp
import multiprocessing.connection
import os
import threading
import traceback
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from asm_envs._checks import fail
from asm_envs.parallel.jobs import Job, _call
from asm_envs.parallel.threads import _environ

__all__: list[str] = []


def _exit_with_parent() -> None:
    """Pool-worker initializer: end this worker when the process that spawned it dies.

    An idle worker waits on the pool's call queue, whose pipe it holds both ends of, so it
    never sees the parent go: a driver killed on its own (SIGKILL, the OOM killer) would
    leave its workers and their resource tracker behind for good. A daemon thread waits
    on the parent's sentinel instead and exits the worker at once.
    """
    parent = mp.parent_process()
    if parent is None:  # not a spawned child (called directly): nothing to watch
        return

    def watch() -> None:
        mp.connection.wait([parent.sentinel])
        os._exit(1)  # no cleanup to run: the driver that would collect the result is gone

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _run_process(jobs: Sequence[Job], todo: Sequence[int],
                 finish: Callable[[int, tuple[bool, Any]], bool], *, workers: int,
                 env: Mapping[str, str]) -> None:
    """The ``"process"`` backend: spawned workers, results handled as they finish.

    Once ``finish`` returns False (``fail_fast``), the jobs not yet started are
    cancelled; the running ones are still collected. The workers end when this process
    dies, however it dies (:func:`_exit_with_parent`).
    """
    ctx = mp.get_context("spawn")
    with _environ(env), cf.ProcessPoolExecutor(max_workers=min(workers, len(todo)),
                                               mp_context=ctx,
                                               initializer=_exit_with_parent) as pool:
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
