"""Timings of the scraping envs: replays against raw physics, peers, vector envs, resets.

The measurements behind ``asm-envs bench env`` (:mod:`asm_envs.studies.env_bench` runs
them in order and builds the results). The SB3 training probe needs torch and lives in
``baselines.env_speed``; it trains on :func:`make_reference_env` too.
"""

from __future__ import annotations

import time
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

import asm_envs  # noqa: F401  (registers the ids)
from asm_envs.envs import OraclePolicy, make_policy
from asm_envs.sim import ScrapingSim

__all__ = ["ENV_ID", "EPISODIC_ID", "PRIM2_ID", "PRIM3_ID", "bench_async", "bench_episodic",
           "bench_prim3_resets", "bench_pusher", "bench_reset_costs",
           "bench_vector_entry_point", "compare_policies", "make_reference_env",
           "record_episode", "time_interleaved", "timed_zero_action_episode"]

ENV_ID = "asm_envs/TiltBoardScraping-v2"
PRIM2_ID = "asm_envs/TiltBoardScrapingPrim2-v2"
PRIM3_ID = "asm_envs/TiltBoardScrapingPrim3-v2"
EPISODIC_ID = "asm_envs/TiltBoardScrapingEpisodic-v2"

#: One recorded ``ScrapingSim.step`` call: the pose and the keyword arguments.
SimCall = tuple[Any, dict[str, Any]]


def _unwrapped(env: gym.Env) -> Any:
    """The ``TiltBoardScrapingEnv`` inside ``env`` (its ``sim``, ``substeps``)."""
    return env.unwrapped


def record_episode(env: gym.Env, seed: int, roll_deg: float, block: int
                   ) -> tuple[list[np.ndarray], list[mujoco.MjData], list[list[np.ndarray]],
                              list[SimCall], int]:
    """One oracle episode; per block the MjData snapshot, and per control step the ctrl.

    Parameters
    ----------
    env : gym.Env
        A ``TiltBoardScraping`` env.
    seed : int
        The episode's seed.
    roll_deg : float
        Board roll [deg].
    block : int
        Env steps per block.

    Returns
    -------
    actions : list of ndarray
        The oracle's actions, one per env step.
    snaps : list of MjData
        The state at the start of each full block.
    ctrl_blocks : list of list of ndarray
        Per full block, the ``ctrl`` after each ``ScrapingSim.step``.
    calls : list of (pose, kwargs)
        Every ``ScrapingSim.step`` call of the episode.
    sim_seed : int
        The seed the env passed to ``ScrapingSim.reset``.
    """
    u: Any = env.unwrapped  # a TiltBoardScrapingEnv
    sim = u.sim
    m, d = sim.model, sim.data
    policy = OraclePolicy(env)
    ctrls: list[np.ndarray] = []
    calls: list[SimCall] = []
    seeds: list[int] = []
    orig, orig_reset = sim.step, sim.reset

    def spy(pose, **kwargs):
        orig(pose, **kwargs)
        ctrls.append(d.ctrl.copy())
        calls.append((pose, kwargs))

    def spy_reset(**kwargs):
        seeds.append(kwargs["seed"])
        orig_reset(**kwargs)

    sim.reset = spy_reset
    try:
        obs, _ = env.reset(seed=seed, options={"roll_deg": roll_deg})
    finally:
        del sim.reset
    actions: list[np.ndarray] = []
    snaps: list[mujoco.MjData] = []
    ctrl_blocks: list[list[np.ndarray]] = []
    sim.step = spy
    try:
        done = False
        while not done:
            if len(actions) % block == 0:
                snap = mujoco.MjData(m)
                mujoco.mj_copyData(snap, m, d)
                snaps.append(snap)
                ctrls = []
                ctrl_blocks.append(ctrls)
            a = policy(obs)
            actions.append(a)
            obs, _, term, trunc, _ = env.step(a)
            done = term or trunc
    finally:
        del sim.step  # back to the class method
    n_full = len(actions) // block
    return actions, snaps[:n_full], ctrl_blocks[:n_full], calls, seeds[0]


def time_interleaved(env: gym.Env, sim_env: gym.Env, seed: int, roll_deg: float,
                     sim_seed: int, actions: list[np.ndarray], snaps: list[mujoco.MjData],
                     ctrl_blocks: list[list[np.ndarray]], calls: list[SimCall], block: int
                     ) -> tuple[list[float], list[float], list[float]]:
    """Seconds per env step of each block: env, simulator facade alone, raw physics.

    The three run block by block in turn, so load changes on a shared machine hit all
    three alike. ``env`` replays the recorded actions (its episode retraces the
    recording); ``sim_env``'s simulator replays the recorded ``ScrapingSim.step`` calls
    (the facade alone, same trajectory); the raw replay restores each block's MjData
    snapshot into a scratch MjData and applies the recorded ``ctrl`` with
    ``mj_step(model, data, n_substeps)``. The arguments after ``roll_deg`` are
    :func:`record_episode`'s.
    """
    env.reset(seed=seed, options={"roll_deg": roll_deg})
    inner: Any = env.unwrapped  # a TiltBoardScrapingEnv
    env_step = inner.step  # the raw env, as a trainer's vector env would call it
    sim = _unwrapped(sim_env).sim
    sim.reset(roll_deg=roll_deg, seed=sim_seed)
    sim_step = sim.step
    m = inner.sim.model
    nsub = inner.sim.n_substeps
    work = mujoco.MjData(m)
    per = block * inner.substeps
    clock = time.perf_counter
    env_s, sim_s, raw_s = [], [], []
    for b, (snap, ctrls) in enumerate(zip(snaps, ctrl_blocks, strict=True)):
        chunk = actions[b * block:(b + 1) * block]
        t0 = clock()
        for a in chunk:
            env_step(a)
        env_s.append((clock() - t0) / block)
        sim_chunk = calls[b * per:(b + 1) * per]
        t0 = clock()
        for pose, kw in sim_chunk:
            sim_step(pose, **kw)
        sim_s.append((clock() - t0) / block)
        mujoco.mj_copyData(work, m, snap)
        ctrl = work.ctrl
        t0 = clock()
        for c in ctrls:
            ctrl[:] = c
            mujoco.mj_step(m, work, nsub)
        raw_s.append((clock() - t0) / block)
    return env_s, sim_s, raw_s


def compare_policies(env: gym.Env, roll_deg: float, seeds: range) -> dict[str, Any]:
    """Nominal vs oracle episodes: mean |misalignment| in primitive 3, paint, return, success.

    Parameters
    ----------
    env : gym.Env
    roll_deg : float
        Board roll [deg].
    seeds : range
        One episode per seed and policy.

    Returns
    -------
    dict
        Per policy: ``mean_abs_misalignment_prim3_deg`` [deg], ``paint_removed``,
        ``return``, ``success_rate`` (means over the episodes), ``episodes``.
    """
    out = {}
    for name in ("nominal", "oracle"):
        policy = make_policy(name, env)
        rows = []
        for seed in seeds:
            obs, info = env.reset(seed=seed, options={"roll_deg": roll_deg})
            ret, mis = 0.0, []  # return, |misalignment| [deg] in primitive 3
            while True:
                obs, r, term, trunc, info = env.step(policy(obs, info))
                ret += float(r)
                if info["primitive"] == 3:
                    mis.append(abs(info["roll_misalignment_deg"]))
                if term or trunc:
                    break
            rows.append((float(np.mean(mis)), info["paint_removed"], ret, info["is_success"]))
        a = np.array(rows, dtype=np.float64)
        out[name] = {"mean_abs_misalignment_prim3_deg": float(a[:, 0].mean()),
                     "paint_removed": float(a[:, 1].mean()), "return": float(a[:, 2].mean()),
                     "success_rate": float(a[:, 3].mean()), "episodes": len(rows)}
    return out


def bench_pusher(n_blocks: int, block: int, seed: int) -> list[float]:
    """Gymnasium's ``Pusher-v5`` steps per second with random actions, one rate per block."""
    env = gym.make("Pusher-v5")
    env.reset(seed=seed)
    env.action_space.seed(seed)
    acts = [env.action_space.sample() for _ in range(block)]
    out = []
    for _ in range(n_blocks):
        t0 = time.perf_counter()
        for a in acts:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        out.append(block / (time.perf_counter() - t0))
    env.close()
    return out


def _vector_steps_per_s(venv: gym.vector.VectorEnv, n_steps: int, seed: int) -> float:
    """Env steps per second (all envs counted) of ``venv`` at a constant action, after 20
    untimed warm-up steps (process start, first reset, numba's first calls); closes it."""
    try:
        venv.reset(seed=seed)
        a = np.full((venv.num_envs, 1), 0.3, dtype=np.float32)
        for _ in range(20):
            venv.step(a)
        t0 = time.perf_counter()
        for _ in range(n_steps):
            venv.step(a)
        return venv.num_envs * n_steps / (time.perf_counter() - t0)
    finally:
        venv.close()


def bench_async(n_steps: int, seed: int, n_envs: int = 2) -> float:
    """Env steps per second (all envs counted) of an async vector env of ``n_envs``."""
    return _vector_steps_per_s(gym.make_vec(ENV_ID, n_envs, vectorization_mode="async"),
                               n_steps, seed)


def bench_vector_entry_point(n_steps: int, seed: int, n_envs: int = 2,
                             threads: int = 1) -> float:
    """Env steps per second (all envs counted) of the ids' vector entry point: ``n_envs``
    envs in this process, stepped by ``threads`` threads (``asm_envs.envs.vector``)."""
    venv = gym.make_vec(ENV_ID, n_envs, vectorization_mode="vector_entry_point",
                        threads=threads)
    return _vector_steps_per_s(venv, n_steps, seed)


def bench_prim3_resets(n: int, seed: int) -> dict[str, float]:
    """Prim3 resets/s with and without the free-air prefix, alternating; episode steps/s.

    The tilt is drawn by the env (uniform 0-10 deg), as in training. Each env's first
    reset (the prefix probe, numba's first calls) is not timed.

    Returns
    -------
    dict
        ``reset_s_fast`` and ``reset_s_full`` (median reset times [s]), ``reset_speedup``,
        ``resets``, ``episode_steps_per_s_with_resets``.
    """
    envs = {"fast": gym.make(PRIM3_ID), "full": gym.make(PRIM3_ID, fast_lead_in=False)}
    times: dict[str, list[float]] = {k: [] for k in envs}
    for e in envs.values():
        e.reset(seed=seed)
    for i in range(n):
        for k, e in envs.items():
            t0 = time.perf_counter()
            e.reset(seed=seed + 1 + i)
            times[k].append(time.perf_counter() - t0)
    # whole episodes, resets counted (the rate an on-policy learner sees)
    env = envs["fast"]
    a = np.zeros(1, dtype=np.float32)
    steps, t0 = 0, time.perf_counter()
    for i in range(max(1, n // 4)):
        env.reset(seed=seed + 1000 + i)
        done = False
        while not done:
            _, _, term, trunc, _ = env.step(a)
            steps += 1
            done = term or trunc
    ep_rate = steps / (time.perf_counter() - t0)
    for e in envs.values():
        e.close()
    fast, full = float(np.median(times["fast"])), float(np.median(times["full"]))
    return {"reset_s_fast": fast, "reset_s_full": full, "reset_speedup": full / fast,
            "resets": n, "episode_steps_per_s_with_resets": ep_rate}


def timed_zero_action_episode(env: gym.Env, seed: int) -> tuple[float, list[float]]:
    """Reset ``env`` with ``seed`` and run its episode at zero action, timing each call.

    Returns
    -------
    (float, list of float)
        The reset's wall time and each env step's [s].
    """
    t0 = time.perf_counter()
    env.reset(seed=seed)
    reset_s = time.perf_counter() - t0
    space = env.action_space
    assert space.shape is not None  # a Box
    a = np.zeros(space.shape, dtype=space.dtype)
    steps, done = [], False
    while not done:
        t0 = time.perf_counter()
        _, _, term, trunc, _ = env.step(a)
        steps.append(time.perf_counter() - t0)
        done = term or trunc
    return reset_s, steps


def bench_reset_costs(n: int, seed: int) -> dict[str, dict[str, float]]:
    """What a ``Prim2-v2`` and a ``Prim3-v2`` reset cost against one of their env steps.

    Each id's first reset (the free-air probe, numba's first calls) is not timed; then
    ``n`` resets at env-drawn tilts, each followed by its whole zero-action episode, whose
    steps are timed one by one.

    Returns
    -------
    dict
        Per id (``"Prim2"``, ``"Prim3"``): ``reset_ms`` and ``step_ms`` (medians) and
        ``reset_in_steps`` (their ratio: how many env steps a reset costs).
    """
    out: dict[str, dict[str, float]] = {}
    for name, env_id in (("Prim2", PRIM2_ID), ("Prim3", PRIM3_ID)):
        env = gym.make(env_id)
        env.reset(seed=seed)
        resets, steps = [], []
        for i in range(n):
            reset_s, step_s = timed_zero_action_episode(env, seed + 1 + i)
            resets.append(reset_s)
            steps += step_s
        env.close()
        reset_ms, step_ms = 1e3 * float(np.median(resets)), 1e3 * float(np.median(steps))
        out[name] = {"reset_ms": reset_ms, "step_ms": step_ms,
                     "reset_in_steps": reset_ms / step_ms}
    return out


def bench_episodic(n: int, seed: int) -> float:
    """``Episodic-v2`` episodes per second with random weights (first episode untimed)."""
    env = gym.make(EPISODIC_ID)
    env.action_space.seed(seed)
    env.reset(seed=seed)
    env.step(env.action_space.sample())
    t0 = time.perf_counter()
    for i in range(n):
        env.reset(seed=seed + 1 + i)
        env.step(env.action_space.sample())
    rate = n / (time.perf_counter() - t0)
    env.close()
    return rate


def make_reference_env(env_id: str = PRIM3_ID) -> gym.Env:
    """``env_id`` on the code path before issue 15: numpy simulator, full lead-in.

    The same observations and rewards bit for bit (``tests/test_sim_accel.py``,
    ``tests/test_sim_free_air.py``); only the cost differs. The simulator is swapped
    for one with the numba kernels off right after construction (nothing has run yet).
    """
    env = gym.make(env_id, fast_lead_in=False)
    inner = _unwrapped(env)
    inner.sim = ScrapingSim(inner.sim.config, compiled=False)
    return env
