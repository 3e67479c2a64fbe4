"""Every ``(policy, tilt, seed)`` episode, in this process or in workers: :func:`evaluate`."""

from __future__ import annotations

import inspect
import math
import pickle
import sys
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from asm_envs.evaluation.policies import PolicyFactory
from asm_envs.evaluation.records import EpisodeRecord
from asm_envs.evaluation.rollout import rollout_policy
from asm_envs.parallel import Job, JobsFailedError, WorkerTraceback, run_jobs

__all__ = ["DEFAULT_ENV_ID", "evaluate"]

DEFAULT_ENV_ID = "asm_envs/TiltBoardScraping-v2"


@dataclass(frozen=True)
class _Job:
    name: str
    factory: PolicyFactory
    tilt_deg: float
    seed: int
    env_id: str
    env_kwargs: dict[str, Any]
    keep_traces: bool

    def describe(self) -> str:
        return f"episode policy={self.name!r} tilt_deg={self.tilt_deg:g} seed={self.seed}"


def _run_job(job: _Job) -> EpisodeRecord:
    """One episode in a fresh env with a fresh policy (the unit of work of a worker)."""
    import gymnasium as gym

    env = gym.make(job.env_id, **job.env_kwargs)
    try:
        policy = job.factory(env)
        if policy is None:
            raise TypeError(f"factory {job.factory!r} returned None; expected a policy")
        return rollout_policy(env, policy, tilt_deg=job.tilt_deg, seed=job.seed,
                              name=job.name, keep_traces=job.keep_traces)
    finally:
        env.close()


def _add_context(exc: BaseException, job: _Job) -> None:
    if hasattr(exc, "add_note"):  # Python >= 3.11
        exc.add_note(f"while evaluating {job.describe()}")


def _check_picklable(what: str, obj: Any) -> None:
    """Raise a clear error if ``obj`` cannot reach a spawned worker process."""
    try:
        pickle.dumps(obj)
    except Exception as exc:
        raise TypeError(
            f"{what} ({obj!r}) cannot be pickled ({type(exc).__name__}: {exc}), so it cannot "
            "be sent to worker processes; use a module-level function or class instance "
            "(e.g. builtin(...), functools.partial of a module-level function), or "
            "workers=1"
        ) from None
    obj_type = obj if inspect.isfunction(obj) or inspect.isclass(obj) else type(obj)
    main = sys.modules.get("__main__")
    if (getattr(obj_type, "__module__", None) == "__main__"
            and getattr(main, "__file__", None) is None):
        raise TypeError(
            f"{what} ({obj!r}) is defined in an interactive __main__, which spawned worker "
            "processes cannot import; define it in a module, or use workers=1"
        )


def evaluate(
    factories: Mapping[str, PolicyFactory],
    tilts: Iterable[float],
    seeds: Iterable[int],
    *,
    env_id: str = DEFAULT_ENV_ID,
    env_kwargs: Mapping[str, Any] | None = None,
    workers: int = 1,
    progress: bool = True,
    keep_traces: bool = False,
) -> list[EpisodeRecord]:
    """Run every ``(policy, tilt, seed)`` episode, optionally in worker processes.

    Parameters
    ----------
    factories : mapping of str to callable
        Policy name -> ``factory(env) -> policy`` (see :func:`as_policy` for the kinds of
        policy; :func:`builtin` for the reference ones). With ``workers > 1`` factories
        must be picklable (module-level functions or class instances).
    tilts : iterable of float
        Board rolls [deg].
    seeds : iterable of int
        Episode seeds (tactile noise and drift), the same for every policy and tilt.
    env_id : str
        Gymnasium id of the env.
    env_kwargs : mapping, optional
        Extra keyword arguments of ``gym.make`` (e.g. ``{"skill": path}``).
    workers : int, default 1
        Worker processes (>= 1; ``1`` runs in this process). The episodes run through
        :func:`asm_envs.parallel.run_jobs` (its ``"serial"`` backend for one worker or
        one episode, else its ``"process"`` pool). Workers are spawned, not forked, so
        they start clean (no inherited MuJoCo or GL state); their thread settings are
        left alone, as in this process.
    progress : bool
        Show a tqdm progress bar.
    keep_traces : bool
        Keep each episode's per-step traces (for plots).

    Returns
    -------
    list of EpisodeRecord
        In submission order: policies in the order of ``factories``, then tilts, then
        seeds. The numbers (all but :data:`TIMING_FIELDS`) do not depend on ``workers``.

    Raises
    ------
    ValueError
        If an argument is out of range.
    TypeError
        If a factory is not callable or, with ``workers > 1``, not picklable.
    Exception
        The first exception an episode raised (no further episode is started), with a
        note naming the episode; from a worker, its traceback is the ``__cause__``.
    """
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise ValueError(f"workers={workers!r} is out of range; allowed: integer >= 1")
    if not isinstance(factories, Mapping) or not factories:
        raise ValueError(f"factories={factories!r} is not supported; allowed: a non-empty "
                         "mapping of policy name to factory(env) -> policy")
    tilt_list = [float(t) for t in tilts]
    bad = [t for t in tilt_list if not math.isfinite(t)]
    if bad:
        raise ValueError(f"tilts contains {bad}; allowed: finite values [deg]")
    seed_list = []
    for s in seeds:
        if isinstance(s, bool) or int(s) != s:
            raise ValueError(f"seeds contains {s!r}; allowed: integers")
        seed_list.append(int(s))
    kwargs = dict(env_kwargs or {})
    for name, factory in factories.items():
        if not isinstance(name, str):
            raise ValueError(f"policy name {name!r} is not a str")
        if not callable(factory):
            raise TypeError(f"factory of {name!r} ({factory!r}) is not callable; expected "
                            "factory(env) -> policy")
        if workers > 1:
            _check_picklable(f"factory of {name!r}", factory)
    if workers > 1:
        _check_picklable("env_kwargs", kwargs)
    jobs = [_Job(name, factory, t, s, env_id, kwargs, bool(keep_traces))
            for name, factory in factories.items() for t in tilt_list for s in seed_list]
    backend = "serial" if workers == 1 or len(jobs) <= 1 else "process"
    try:
        records = run_jobs([Job(_run_job, {"job": job}, name=job.describe()) for job in jobs],
                           backend, workers=min(int(workers), len(jobs)),
                           threads_per_job=None, progress=progress, desc="evaluate",
                           unit="episode", fail_fast=True)
    except JobsFailedError as err:
        first = err.failures[0]
        exc = first.exception
        if exc is None:  # it could not be pickled back from the worker: the report
            raise
        _add_context(exc, jobs[first.index])
        if backend == "serial":
            raise exc from exc.__cause__
        raise exc from WorkerTraceback(first.traceback)
    return records

