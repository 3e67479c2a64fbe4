"""Algorithm-agnostic closed-loop evaluation of policies in the scraping envs.

A policy is given by a picklable *factory* ``factory(env) -> policy`` that builds it for
one env, so that the same description runs in this process or in spawned worker
processes. The policy it returns is any of

* a plain callable ``policy(obs, info) -> action`` (e.g. the built-in
  :class:`~asm_envs.envs.NominalPolicy` and :class:`~asm_envs.envs.OraclePolicy`, or a
  ``feedback_models.policy.CouplingPolicy``), optionally with a ``reset()`` method,
  called after every ``env.reset``;
* an object with Stable-Baselines3's ``predict(obs, deterministic=True) -> (action,
  state)`` (an SB3 algorithm or policy; recurrent ones get their state carried over the
  episode), adapted by :func:`as_policy`.

Every ``(policy, tilt, seed)`` episode is independent: a fresh env from
``gym.make(env_id, **env_kwargs)`` and a fresh policy from the factory, reset with
``seed`` and the board roll ``tilt``, so its numbers depend only on these and not on the
number of worker processes or on which other episodes run.

This module imports neither torch nor ``feedback_models``; learned models plug in through
their own factories (``feedback_models.closed_loop.bundle_factory`` for the paper's
feedback models).

Examples
--------
>>> from asm_envs.evaluation import builtin, evaluate, format_summary, summarize
>>> records = evaluate({"nominal": builtin("nominal"), "oracle": builtin("oracle")},
...                    tilts=[5.0, 10.0], seeds=range(3), workers=2)  # doctest: +SKIP
>>> print(format_summary(summarize(records)))  # doctest: +SKIP
"""

from __future__ import annotations

import inspect
import math
import pickle
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any, Protocol

import numpy as np

from asm_envs.constants import PAPER_PLOTTED_ELECTRODE
from asm_envs.parallel import Job, JobsFailedError, WorkerTraceback, run_jobs

__all__ = [
    "BUILTIN_POLICIES",
    "DEFAULT_ENV_ID",
    "TIMING_FIELDS",
    "TRACE_ELECTRODE",
    "BuiltinFactory",
    "EpisodeRecord",
    "Policy",
    "PolicyFactory",
    "PredictPolicy",
    "as_policy",
    "builtin",
    "evaluate",
    "format_summary",
    "rollout_policy",
    "summarize",
]

DEFAULT_ENV_ID = "asm_envs/TiltBoardScraping-v0"
#: Names :func:`builtin` accepts (the reference policies of :mod:`asm_envs.envs.policies`).
BUILTIN_POLICIES = ("nominal", "oracle")
#: Electrode whose ``dS`` the traces keep: #6 of the second finger (the paper's plotted
#: electrode, :data:`asm_envs.constants.PAPER_PLOTTED_ELECTRODE`, as in the data card).
TRACE_ELECTRODE = PAPER_PLOTTED_ELECTRODE
#: Rotation about world y (the stroke axis) in the env's 6-D coupling ``[pos, rot]``.
_ROLL_COUPLING = 4


class Policy(Protocol):
    """What :func:`rollout_policy` runs: ``policy(obs, info) -> action``."""

    def __call__(self, obs: Any, info: dict) -> Any: ...


#: ``factory(env) -> policy``: builds a policy (any kind :func:`as_policy` accepts) for env.
PolicyFactory = Callable[[Any], Any]


# ---------------------------------------------------------------------------- policies
class PredictPolicy:
    """A Stable-Baselines3-style ``predict`` object as a ``policy(obs, info)`` callable.

    Parameters
    ----------
    model : object
        Anything with ``predict(observation, deterministic=True) -> (action, state)``.
        If ``predict`` takes ``state`` and ``episode_start`` (SB3 and sb3-contrib
        algorithms do), the returned state is passed back on the next step and
        ``episode_start`` is True on the first step after :meth:`reset`, so recurrent
        policies work too.
    deterministic : bool, default True
        Passed to ``predict``.
    """

    def __init__(self, model: Any, *, deterministic: bool = True) -> None:
        if not callable(getattr(model, "predict", None)):
            raise TypeError(f"model={model!r} has no callable predict(obs, deterministic=...)")
        self.model = model
        self.deterministic = bool(deterministic)
        try:
            params: Mapping[str, inspect.Parameter] = inspect.signature(model.predict).parameters
        except (TypeError, ValueError):  # builtins or C extensions without a signature
            params = {}
        self._stateful = "state" in params and "episode_start" in params
        self.reset()

    def reset(self) -> None:
        """Forget the recurrent state (a new episode starts)."""
        self._state: Any = None
        self._start = True

    def __call__(self, obs: Any, info: dict | None = None) -> Any:
        """The model's action for ``obs`` (``info`` is unused)."""
        if self._stateful:
            action, self._state = self.model.predict(
                obs, state=self._state, episode_start=np.array([self._start]),
                deterministic=self.deterministic)
        else:
            action, _ = self.model.predict(obs, deterministic=self.deterministic)
        self._start = False
        return action

    def __repr__(self) -> str:
        return f"PredictPolicy({self.model!r})"


def as_policy(obj: Any) -> Policy:
    """Normalise a policy object to a ``policy(obs, info) -> action`` callable.

    Parameters
    ----------
    obj : object
        An object with a callable ``predict`` (Stable-Baselines3's ``predict(obs,
        deterministic=True) -> (action, state)``; checked first, since SB3 policies are
        also callable torch modules) is wrapped in :class:`PredictPolicy`; any other
        callable (e.g. ``CouplingPolicy``, ``NominalPolicy``, a function) is returned
        unchanged and must take ``(obs, info)``.

    Returns
    -------
    Policy

    Raises
    ------
    TypeError
        If ``obj`` is neither.
    """
    if isinstance(obj, PredictPolicy):
        return obj
    if callable(getattr(obj, "predict", None)):
        return PredictPolicy(obj)
    if callable(obj):
        return obj
    raise TypeError(f"policy={obj!r} is not supported; allowed: a callable policy(obs, info) "
                    "-> action or an object with predict(obs, deterministic=True) -> "
                    "(action, state)")


@dataclass(frozen=True)
class BuiltinFactory:
    """Picklable factory of a reference policy of :func:`asm_envs.envs.make_policy`.

    Attributes
    ----------
    name : {"nominal", "oracle"}
    kwargs : dict
        Keyword arguments of the policy (e.g. the oracle's ``kp``, ``ki``, ``ramp_s``).
    """

    name: str
    kwargs: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.name not in BUILTIN_POLICIES:
            raise ValueError(f"name={self.name!r} is not a built-in policy; allowed: "
                             f"{BUILTIN_POLICIES}")

    def __call__(self, env: Any) -> Policy:
        """The policy for ``env``."""
        from asm_envs.envs.policies import make_policy

        return make_policy(self.name, env, **self.kwargs)


def builtin(name: str, **kwargs: Any) -> BuiltinFactory:
    """Factory of the built-in ``"nominal"`` or ``"oracle"`` policy.

    Parameters
    ----------
    name : {"nominal", "oracle"}
        ``"nominal"``: zero coupling (the unadapted skill); ``"oracle"``: the privileged
        roll correction from the true tilt (an upper reference, not deployable).
    **kwargs
        Passed to the policy's constructor (see :class:`~asm_envs.envs.OraclePolicy`).

    Returns
    -------
    BuiltinFactory

    Raises
    ------
    ValueError
        If ``name`` is not a built-in policy.
    """
    return BuiltinFactory(name, dict(kwargs))


# ---------------------------------------------------------------------------- records
@dataclass(frozen=True, eq=False)
class EpisodeRecord:
    """Metrics (and, optionally, per-step traces) of one evaluated episode.

    Attributes
    ----------
    policy : str
        Name of the policy (the key of its factory).
    tilt_deg : float
        Board roll [deg].
    seed : int
        Episode seed (``env.reset(seed=...)``).
    misalignment_p3_mean_deg, misalignment_p3_max_deg : float
        Mean and max of ``|info["roll_misalignment_deg"]|`` over the steps of primitive 3
        [deg] (NaN if the episode has none).
    flat_contact : float
        Mean ``info["flat_contact"]`` over the steps of primitives 2 and 3 (NaN if none).
    paint_removed : float
        Fraction of the path scraped at the end.
    success : bool
        ``info["is_success"]`` of the last step.
    unstable : bool
        ``info["sim_unstable"]`` of the last step (the physics diverged).
    tool_lost : bool
        ``info["tool_lost"]`` of the last step (the tool slipped out of the grasp; the
        episode was truncated there).
    episode_return : float
        Sum of the rewards.
    steps : int
        Env steps taken.
    wall_time_s : float
        Wall time of ``reset`` and all steps [s] (not the env's and policy's construction).
    latency_median_us : float
        Median wall time of one policy call [us] (NaN if no step).
    trace_t, trace_coupling, trace_ds, trace_primitive : ndarray or None
        Per env step (with ``keep_traces``, else None): time [s], roll coupling term the
        action applies [rad] (0 outside the coupled primitives), ``dS`` of
        :data:`TRACE_ELECTRODE` [counts] and the primitive.

    Notes
    -----
    Records compare by identity (``eq=False``: the traces are arrays); compare
    :meth:`scalars` instead.
    """

    policy: str
    tilt_deg: float
    seed: int
    misalignment_p3_mean_deg: float
    misalignment_p3_max_deg: float
    flat_contact: float
    paint_removed: float
    success: bool
    unstable: bool
    tool_lost: bool
    episode_return: float
    steps: int
    wall_time_s: float
    latency_median_us: float
    trace_t: np.ndarray | None = None
    trace_coupling: np.ndarray | None = None
    trace_ds: np.ndarray | None = None
    trace_primitive: np.ndarray | None = None

    def scalars(self) -> dict[str, Any]:
        """The fields other than the traces, as a JSON-friendly dict."""
        return {f.name: getattr(self, f.name) for f in fields(self)
                if not f.name.startswith("trace_")}


#: Fields of :class:`EpisodeRecord` that vary from run to run (timings).
TIMING_FIELDS = ("wall_time_s", "latency_median_us")


def rollout_policy(
    env: Any,
    policy: Any,
    *,
    tilt_deg: float,
    seed: int,
    name: str = "",
    keep_traces: bool = False,
    on_step: Callable[[int, bool], None] | None = None,
) -> EpisodeRecord:
    """Run one episode of ``env`` under ``policy`` and collect its metrics.

    Parameters
    ----------
    env : gymnasium.Env
        A ``TiltBoardScraping`` env (or a wrapper of it).
    policy : object
        Anything :func:`as_policy` accepts; its ``reset()`` (if any) is called after
        ``env.reset``.
    tilt_deg : float
        Board roll [deg] (reset option ``roll_deg``).
    seed : int
        Reset seed.
    name : str
        Policy name stored in the record.
    keep_traces : bool
        Keep the per-step traces (see :class:`EpisodeRecord`).
    on_step : callable, optional
        ``on_step(steps, done)``, called after the reset (``steps = 0``) and after every
        env step (e.g. to render frames); its time counts in ``wall_time_s``.

    Returns
    -------
    EpisodeRecord
    """
    pol = as_policy(policy)
    base = env.unwrapped
    t_start = time.perf_counter()
    obs, info = env.reset(seed=int(seed), options={"roll_deg": float(tilt_deg)})
    reset = getattr(pol, "reset", None)
    if callable(reset):
        reset()
    if on_step is not None:
        on_step(0, False)
    ts, cs, ds, prims, mis3, flat, lat_ns = [], [], [], [], [], [], []
    coupled = base.coupled_primitives
    ret = 0.0
    steps = 0
    done = False
    clock = time.perf_counter_ns
    while not done:
        t0 = clock()
        action = pol(obs, info)
        lat_ns.append(clock() - t0)
        if keep_traces:
            coupling = base.coupling_from_action(action)
        obs, reward, terminated, truncated, info = env.step(action)
        done = bool(terminated or truncated)
        steps += 1
        ret += float(reward)
        prim = info["primitive"]
        if keep_traces:
            ts.append(info["time"])
            cs.append(coupling[_ROLL_COUPLING] if prim in coupled else 0.0)
            ds.append(base.decode_observation(obs)[0][TRACE_ELECTRODE])
            prims.append(prim)
        if prim >= 2:
            flat.append(info["flat_contact"])
        if prim == 3:
            mis3.append(abs(info["roll_misalignment_deg"]))
        if on_step is not None:
            on_step(steps, done)
    wall = time.perf_counter() - t_start
    mis3_arr = np.asarray(mis3) if mis3 else np.array([math.nan])
    traces: dict[str, np.ndarray] = {}
    if keep_traces:
        traces = {"trace_t": np.asarray(ts), "trace_coupling": np.asarray(cs),
                  "trace_ds": np.asarray(ds), "trace_primitive": np.asarray(prims)}
    return EpisodeRecord(
        policy=str(name), tilt_deg=float(tilt_deg), seed=int(seed),
        misalignment_p3_mean_deg=float(mis3_arr.mean()),
        misalignment_p3_max_deg=float(mis3_arr.max()),
        flat_contact=float(np.mean(flat)) if flat else math.nan,
        paint_removed=float(info["paint_removed"]), success=bool(info["is_success"]),
        unstable=bool(info["sim_unstable"]), tool_lost=bool(info.get("tool_lost", False)),
        episode_return=ret, steps=steps,
        wall_time_s=wall,
        latency_median_us=float(np.median(lat_ns)) / 1e3 if lat_ns else math.nan,
        **traces,
    )


# ---------------------------------------------------------------------------- evaluate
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


# ---------------------------------------------------------------------------- summaries
_MEAN_KEYS = ("misalignment_p3_mean_deg", "misalignment_p3_max_deg", "flat_contact",
              "paint_removed")
_SPREAD_KEYS = ("misalignment_p3_mean_deg", "flat_contact", "paint_removed")


def summarize(records: Sequence[EpisodeRecord]) -> dict[str, dict[str, dict[str, float]]]:
    """Aggregates over seeds, per policy and tilt.

    Parameters
    ----------
    records : sequence of EpisodeRecord

    Returns
    -------
    dict
        ``summary[policy][f"{tilt:g}"]`` (policies and tilts in first-seen order) with

        * ``misalignment_p3_mean_deg``, ``flat_contact``, ``paint_removed``: means over
          the episodes, each with ``*_std`` (population std) and ``*_median``;
        * ``misalignment_p3_max_deg``: the max over the episodes;
        * ``success_rate``; ``unstable``, ``tool_lost``: the numbers of unstable
          episodes and of episodes that lost the tool; ``episodes``;
        * ``return``, ``return_std``; ``steps``: mean steps;
        * ``wall_time_s``: mean per episode [s]; ``latency_median_us``: median of the
          episodes' median policy-call time [us].

        Means propagate NaN (e.g. an episode that never reached primitive 3).
    """
    groups: dict[str, dict[str, list[EpisodeRecord]]] = {}
    for r in records:
        groups.setdefault(r.policy, {}).setdefault(f"{r.tilt_deg:g}", []).append(r)
    summary: dict[str, dict[str, dict[str, float]]] = {}
    for policy, by_tilt in groups.items():
        summary[policy] = {}
        for tilt, rs in by_tilt.items():
            row: dict[str, float] = {k: float(np.mean([getattr(x, k) for x in rs]))
                                     for k in _MEAN_KEYS}
            row["misalignment_p3_max_deg"] = float(np.max([x.misalignment_p3_max_deg
                                                           for x in rs]))
            row["success_rate"] = float(np.mean([x.success for x in rs]))
            row["unstable"] = int(sum(x.unstable for x in rs))
            row["tool_lost"] = int(sum(x.tool_lost for x in rs))
            row["episodes"] = len(rs)
            for k in _SPREAD_KEYS:
                v = [getattr(x, k) for x in rs]
                row[f"{k}_std"] = float(np.std(v))
                row[f"{k}_median"] = float(np.median(v))
            ret = [x.episode_return for x in rs]
            row["return"] = float(np.mean(ret))
            row["return_std"] = float(np.std(ret))
            row["steps"] = float(np.mean([x.steps for x in rs]))
            row["wall_time_s"] = float(np.mean([x.wall_time_s for x in rs]))
            row["latency_median_us"] = float(np.median([x.latency_median_us for x in rs]))
            summary[policy][tilt] = row
    return summary


def format_summary(summary: Mapping[str, Mapping[str, Mapping[str, float]]], *,
                   extended: bool = False) -> str:
    """A :func:`summarize` result as a Markdown table (one row per policy and tilt).

    Parameters
    ----------
    summary : mapping
        As returned by :func:`summarize`.
    extended : bool
        Add the std of the mean misalignment, the return and the median policy latency.

    Returns
    -------
    str
    """
    head = ("| policy | tilt [deg] | mean mis. P3 [deg] | max mis. P3 [deg] | flat contact "
            "| paint removed | success |")
    rule = "|---|---|---|---|---|---|---|"
    if extended:
        head += " mis. P3 std [deg] | return | latency [us] |"
        rule += "---|---|---|"
    lines = [head, rule]
    for policy, by_tilt in summary.items():
        for tilt, r in sorted(by_tilt.items(), key=lambda kv: float(kv[0])):
            line = (f"| {policy} | {tilt} | {r['misalignment_p3_mean_deg']:.2f} "
                    f"| {r['misalignment_p3_max_deg']:.2f} | {r['flat_contact']:.2f} "
                    f"| {r['paint_removed']:.3f} | {r['success_rate']:.0%} |")
            if extended:
                line += (f" {r['misalignment_p3_mean_deg_std']:.2f} | {r['return']:.2f} "
                         f"| {r['latency_median_us']:.1f} |")
            lines.append(line)
    return "\n".join(lines)
