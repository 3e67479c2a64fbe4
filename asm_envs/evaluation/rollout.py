"""One episode of a policy in an env, measured: :func:`rollout_policy`."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from asm_envs.constants import PAPER_PLOTTED_ELECTRODE
from asm_envs.evaluation.policies import as_policy
from asm_envs.evaluation.records import EpisodeRecord

__all__ = ["TRACE_ELECTRODE", "rollout_policy"]

#: Electrode whose ``dS`` the traces keep: #6 of the second finger (the paper's plotted
#: electrode, :data:`asm_envs.constants.PAPER_PLOTTED_ELECTRODE`, as in the data card).
TRACE_ELECTRODE = PAPER_PLOTTED_ELECTRODE
#: Rotation about world y (the stroke axis) in the env's 6-D coupling ``[pos, rot]``.
_ROLL_COUPLING = 4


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
        A ``TiltBoardScraping`` env (or a wrapper of it); the traces read its
        ``info["coupling"]`` and ``info["dS"]``.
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
    t_start = time.perf_counter()
    obs, info = env.reset(seed=int(seed), options={"roll_deg": float(tilt_deg)})
    reset = getattr(pol, "reset", None)
    if callable(reset):
        reset()
    if on_step is not None:
        on_step(0, False)
    ts, cs, ds, prims, mis3, flat, lat_ns = [], [], [], [], [], [], []
    ret = 0.0
    steps = 0
    done = False
    clock = time.perf_counter_ns
    while not done:
        t0 = clock()
        action = pol(obs, info)
        lat_ns.append(clock() - t0)
        obs, reward, terminated, truncated, info = env.step(action)
        done = bool(terminated or truncated)
        steps += 1
        ret += float(reward)
        prim = info["primitive"]
        if keep_traces:
            # the env reports what it applied and observed, in m / rad and counts: the
            # coupling term (zero outside the coupled primitives) and the decoded dS
            ts.append(info["time"])
            cs.append(info["coupling"][_ROLL_COUPLING])
            ds.append(info["dS"][TRACE_ELECTRODE])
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

