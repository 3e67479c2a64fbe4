"""Benchmark the scraping env: steps/s, overhead over raw physics, a Gymnasium peer, vector env.

Measures, in one run:

* ``env_steps_per_s``: ``TiltBoardScraping-v2`` steps per second over whole episodes at
  5 deg, median over ``--episodes`` timed episodes (the oracle's actions of a recording
  episode are replayed, so no policy time is counted).
* ``overhead_ratio``: env time / raw ``mujoco.mj_step`` time for the same physics substeps
  (3 control steps x ``n_substeps`` per env step) over a whole episode, median over the
  episodes. The raw replay starts each block of ``--block-steps`` env steps from the
  MjData snapshot of a recording episode and applies the PD targets (``ctrl``) that the
  env computed there: same model, substeps, trajectory and contacts. The env is
  deterministic, so the timed episodes retrace the recording bit for bit. Env, simulator
  and raw blocks alternate, so load changes on a shared machine hit all three alike.
  ``overhead_ratio_block_median`` is the median of the per-block ratios; it is higher,
  because most blocks are cheap in-air or light-contact physics, where the fixed Python
  cost weighs more.
* ``sim_only_overhead_ratio``: the same for the simulator facade alone (3 x
  ``ScrapingSim.step`` with the poses the env commanded), which shows how much of the
  overhead is the env's (DMP integration, observation, reward, info) and how much the
  simulator's (controllers, tactile model, paint, metrics).
* ``pusher_v5_steps_per_s``: Gymnasium's ``Pusher-v5`` with random actions, median over
  blocks, in the same process.
* ``policies``: the reference ``nominal`` and ``oracle`` policies at ``--policy-roll-deg``
  (10 deg): mean |roll misalignment| over primitive 3, paint removed, return, success rate.
* ``async_vec_steps_per_s``: env steps per second (all envs counted) of
  ``gym.make_vec(id, n, vectorization_mode="async")`` at 1 and 2 workers, and their
  ratio ``async_vec_scaling`` (target >= 1.7 on 2 cores); ``async_vec2_steps_per_s`` is
  the 2-worker rate.
* ``prim3_resets``: ``TiltBoardScrapingPrim3-v2`` resets per second (the lead-in:
  primitives 1 and 2) with the cached free-air prefix (``fast_lead_in=True``, the
  default) and without it, alternating, in one process; and the steps per second of
  whole Prim3 episodes counting their resets.
* ``episodic_episodes_per_s``: ``TiltBoardScrapingEpisodic-v2`` episodes (one reset and
  one step, the whole skill) per second with random weights.
* ``rl_probe`` (``--rl-steps``, 0 skips it): SB3 PPO (``MlpPolicy``, ``n_steps=1024``)
  and SAC training steps per second on ``TiltBoardScrapingPrim3-v2`` and on Gymnasium's
  ``Pendulum-v1``, the same ``[64, 64]`` network, ``torch.set_num_threads(1)``, side by
  side in one process; ``ratio`` = Pendulum's rate / ours (target for PPO <= 1.5).
  ``baselines.speed.speed_probe`` measures the same pair with ``n_steps=256``; this
  probe keeps the issue's ``n_steps=1024``.

Writes ``DIR/results.json`` atomically and prints a table.

Example::

    python scripts/bench_env.py --out runs/bench/env
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

import asm_envs  # noqa: F401  (registers the ids)
from asm_envs.atomic import atomic_write_json
from asm_envs.envs import OraclePolicy, make_policy
from asm_envs.sim import ScrapingSim

RESULTS_VERSION = 2
ENV_ID = "asm_envs/TiltBoardScraping-v2"
PRIM3_ID = "asm_envs/TiltBoardScrapingPrim3-v2"
EPISODIC_ID = "asm_envs/TiltBoardScrapingEpisodic-v2"
TARGET_OVERHEAD = 1.2
TARGET_PPO_RATIO = 1.5
TARGET_VEC_SCALING = 1.7


def record_episode(env, seed: int, roll_deg: float, block: int):
    """Oracle episode; per block the MjData snapshot, and per control step the ctrl."""
    u = env.unwrapped
    sim = u.sim
    m, d = sim.model, sim.data
    policy = OraclePolicy(env)
    ctrls: list[np.ndarray] = []
    calls: list[tuple] = []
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
    actions, snaps, ctrl_blocks = [], [], []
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


def time_interleaved(env, sim_env, seed: int, roll_deg: float, sim_seed: int, actions,
                     snaps, ctrl_blocks, calls, block: int
                     ) -> tuple[list[float], list[float], list[float]]:
    """Seconds per env step of each block: env, simulator facade alone, raw physics.

    The three run block by block in turn, so load changes on a shared machine hit all
    three alike. ``env`` replays the recorded actions (its episode retraces the
    recording); ``sim_env``'s simulator replays the recorded ``ScrapingSim.step`` calls
    (the facade alone, same trajectory); the raw replay restores each block's MjData
    snapshot into a scratch MjData and applies the recorded ``ctrl`` with
    ``mj_step(model, data, n_substeps)``.
    """
    env.reset(seed=seed, options={"roll_deg": roll_deg})
    env_step = env.unwrapped.step  # the raw env, as a trainer's vector env would call it
    sim = sim_env.unwrapped.sim
    sim.reset(roll_deg=roll_deg, seed=sim_seed)
    sim_step = sim.step
    m = env.unwrapped.sim.model
    nsub = env.unwrapped.sim.n_substeps
    work = mujoco.MjData(m)
    per = block * env.unwrapped.substeps
    clock = time.perf_counter
    env_s, sim_s, raw_s = [], [], []
    for b, (snap, ctrls) in enumerate(zip(snaps, ctrl_blocks, strict=True)):
        chunk = actions[b * block:(b + 1) * block]
        t0 = clock()
        for a in chunk:
            env_step(a)
        env_s.append((clock() - t0) / block)
        chunk = calls[b * per:(b + 1) * per]
        t0 = clock()
        for pose, kw in chunk:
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


def compare_policies(env, roll_deg: float, seeds: range) -> dict:
    """Nominal vs oracle episodes: mean |misalignment| in primitive 3, paint, return, success."""
    out = {}
    for name in ("nominal", "oracle"):
        policy = make_policy(name, env)
        rows = []
        for seed in seeds:
            obs, info = env.reset(seed=seed, options={"roll_deg": roll_deg})
            ret, mis = 0.0, []
            while True:
                obs, r, term, trunc, info = env.step(policy(obs, info))
                ret += r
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


def bench_async(n_steps: int, seed: int, n_envs: int = 2) -> float:
    """Env steps per second (all envs counted) of an async vector env of ``n_envs``."""
    venv = gym.make_vec(ENV_ID, n_envs, vectorization_mode="async")
    try:
        venv.reset(seed=seed)
        a = np.full((n_envs, 1), 0.3, dtype=np.float32)
        for _ in range(20):  # warm-up (process start, first reset)
            venv.step(a)
        t0 = time.perf_counter()
        for _ in range(n_steps):
            venv.step(a)
        return n_envs * n_steps / (time.perf_counter() - t0)
    finally:
        venv.close()


def bench_prim3_resets(n: int, seed: int) -> dict[str, float]:
    """Prim3 resets/s with and without the free-air prefix, alternating; episode steps/s.

    The tilt is drawn by the env (uniform 0-10 deg), as in training. Each env's first
    reset (the prefix probe, numba's first calls) is not timed.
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
    inner = env.unwrapped
    inner.sim = ScrapingSim(inner.sim.config, compiled=False)
    return env


def rl_probe(steps: int, sac_steps: int, seed: int) -> dict[str, Any]:
    """SB3 PPO and SAC training steps/s on Prim3-v2 and Pendulum-v1, side by side.

    PPO: ``MlpPolicy``, ``n_steps=1024``; SAC: ``MlpPolicy``, 100 warm-up steps; both
    with a ``[64, 64]`` network, on CPU, ``torch.set_num_threads(1)``. Per algorithm the
    envs train back to back, so the ratios see the same load. PPO also trains on
    :func:`make_reference_env` (``reference_steps_per_s``): the speed-up of this issue's
    changes, measured in the same run.
    """
    from stable_baselines3 import PPO, SAC

    from baselines.common import set_torch_threads

    set_torch_threads(1)
    out: dict[str, Any] = {"env_id": PRIM3_ID, "peer": "Pendulum-v1"}
    for name, cls, n, kw in (("ppo", PPO, steps, {"n_steps": 1024, "batch_size": 64}),
                             ("sac", SAC, sac_steps, {"learning_starts": 100,
                                                      "batch_size": 128})):
        if n < 1:
            continue
        rates = {}
        envs = [("ours", PRIM3_ID), ("pendulum", "Pendulum-v1")]
        if name == "ppo":
            envs.append(("reference", ""))
        for key, eid in envs:
            env = make_reference_env() if key == "reference" else gym.make(eid)
            model = cls("MlpPolicy", env, policy_kwargs={"net_arch": [64, 64]}, seed=seed,
                        device="cpu", verbose=0, **kw)
            t0 = time.perf_counter()
            model.learn(total_timesteps=int(n))
            rates[key] = int(n) / (time.perf_counter() - t0)
            env.close()
        out[name] = {"steps": int(n), "ours_steps_per_s": rates["ours"],
                     "pendulum_steps_per_s": rates["pendulum"],
                     "ratio": rates["pendulum"] / rates["ours"]}
        if "reference" in rates:
            out[name]["reference_steps_per_s"] = rates["reference"]
            out[name]["speedup_over_reference"] = rates["ours"] / rates["reference"]
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, type=Path, help="output directory")
    ap.add_argument("--episodes", type=int, default=5, help="timed env episodes (default 5)")
    ap.add_argument("--block-steps", type=int, default=50, help="env steps per block")
    ap.add_argument("--pusher-blocks", type=int, default=20, help="Pusher-v5 timing blocks")
    ap.add_argument("--vec-steps", type=int, default=500, help="async vector env steps")
    ap.add_argument("--resets", type=int, default=8,
                    help="timed Prim3 resets per lead-in mode (default 8)")
    ap.add_argument("--episodic-episodes", type=int, default=3,
                    help="timed Episodic-v2 episodes (default 3)")
    ap.add_argument("--rl-steps", type=int, default=2048,
                    help="PPO training steps per env in the RL probe; 0 skips the probe")
    ap.add_argument("--sac-steps", type=int, default=600,
                    help="SAC training steps per env in the RL probe; 0 skips SAC")
    ap.add_argument("--roll-deg", type=float, default=5.0, help="board roll [deg]")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--policy-roll-deg", type=float, default=10.0,
                    help="board roll of the nominal-vs-oracle comparison [deg]")
    ap.add_argument("--policy-episodes", type=int, default=3,
                    help="episodes per policy in the comparison (seeds 0..n-1)")
    args = ap.parse_args(argv)
    for name in ("episodes", "block_steps", "pusher_blocks", "vec_steps", "policy_episodes",
                 "resets", "episodic_episodes"):
        if getattr(args, name) < 1:
            ap.error(f"--{name.replace('_', '-')} must be >= 1")
    for name in ("rl_steps", "sac_steps"):
        if getattr(args, name) < 0:
            ap.error(f"--{name.replace('_', '-')} must be >= 0")

    env = gym.make(ENV_ID)
    actions, snaps, ctrl_blocks, calls, sim_seed = record_episode(
        env, args.seed, args.roll_deg, args.block_steps)
    sim_env = gym.make(ENV_ID)  # a second simulator for the facade-only replay
    per_episode = []
    for _ in range(args.episodes):
        per_episode.append(time_interleaved(env, sim_env, args.seed, args.roll_deg, sim_seed,
                                            actions, snaps, ctrl_blocks, calls,
                                            args.block_steps))
    sim_env.close()
    ep = np.array(per_episode)  # (episodes, 3, blocks): env, sim, raw seconds per env step
    step_s, sim_s, raw_s = (ep[:, i].ravel() for i in range(3))
    # whole-episode totals (all blocks weigh by their time), median over the episodes
    tot = ep.sum(axis=2)
    ratio_episodes = tot[:, 0] / tot[:, 2]
    sim_ratio_episodes = tot[:, 1] / tot[:, 2]
    ratio_blocks = step_s / raw_s
    policies = compare_policies(env, args.policy_roll_deg, range(args.policy_episodes))
    pusher = bench_pusher(args.pusher_blocks, 500, args.seed)
    vec1 = bench_async(args.vec_steps, args.seed, 1)
    vec2 = bench_async(args.vec_steps, args.seed, 2)
    env.close()
    prim3 = bench_prim3_resets(args.resets, args.seed)
    episodic = bench_episodic(args.episodic_episodes, args.seed)
    rl = rl_probe(args.rl_steps, args.sac_steps, args.seed) if args.rl_steps > 0 else None

    step_med = float(np.median(step_s))
    raw_med = float(np.median(raw_s))
    nsub = env.unwrapped.sim.n_substeps * env.unwrapped.substeps
    results = {
        "version": RESULTS_VERSION,
        "env_id": ENV_ID,
        "env_steps_per_s": float(np.median(ep.shape[2] / tot[:, 0])),
        "overhead_ratio": float(np.median(ratio_episodes)),
        "overhead_ratio_per_episode": ratio_episodes.tolist(),
        "overhead_ratio_block_median": float(np.median(ratio_blocks)),
        "overhead_ratio_block_range": [float(ratio_blocks.min()), float(ratio_blocks.max())],
        "pusher_v5_steps_per_s": float(np.median(pusher)),
        "async_vec2_steps_per_s": vec2,
        "async_vec_steps_per_s": {"1": vec1, "2": vec2},
        "async_vec_scaling": vec2 / vec1,
        "prim3_resets": prim3,
        "episodic_episodes_per_s": episodic,
        "rl_probe": rl,
        "sim_only_overhead_ratio": float(np.median(sim_ratio_episodes)),
        "sim_only_overhead_ratio_block_median": float(np.median(sim_s / raw_s)),
        "env_step_us": step_med * 1e6,
        "sim_step_us_per_env_step": float(np.median(sim_s)) * 1e6,
        "raw_mj_step_us_per_env_step": raw_med * 1e6,
        "python_us_per_env_step": (step_med - raw_med) * 1e6,
        "physics_substeps_per_env_step": nsub,
        "policies": {"roll_deg": args.policy_roll_deg, **policies},
        "blocks": len(step_s),
        "block_steps": args.block_steps,
        "roll_deg": args.roll_deg,
        "targets": {"overhead_ratio": f"<= {TARGET_OVERHEAD}",
                    "rl_probe.ppo.ratio": f"<= {TARGET_PPO_RATIO}",
                    "async_vec_scaling": f">= {TARGET_VEC_SCALING}"},
        "mujoco": mujoco.__version__,
        "gymnasium": gym.__version__,
        "python": sys.version.split()[0],
        "machine": platform.machine(),
        "cpu_count": os.cpu_count(),
    }
    atomic_write_json(args.out / "results.json", results)
    rows = [
        ("env_steps_per_s (median episode)", f"{results['env_steps_per_s']:.0f}", ""),
        ("overhead_ratio (env / raw mj_step, episode)", f"{results['overhead_ratio']:.2f}",
         f"<= {TARGET_OVERHEAD}"),
        ("  ScrapingSim alone (sim / raw, episode)",
         f"{results['sim_only_overhead_ratio']:.2f}", ""),
        ("  median over blocks (env / raw)", f"{results['overhead_ratio_block_median']:.2f}",
         ""),
        ("env step [us] (median block)", f"{step_med * 1e6:.0f}", ""),
        ("3 x ScrapingSim.step [us] (median block)",
         f"{results['sim_step_us_per_env_step']:.0f}", ""),
        (f"raw mj_step x{nsub} [us] (median block)", f"{raw_med * 1e6:.0f}", ""),
        ("pusher_v5_steps_per_s (median block)", f"{results['pusher_v5_steps_per_s']:.0f}", ""),
        ("async vec steps/s, 1 worker", f"{vec1:.0f}", ""),
        ("async vec steps/s, 2 workers", f"{vec2:.0f}", ""),
        ("  scaling 2 / 1 workers", f"{vec2 / vec1:.2f}", f">= {TARGET_VEC_SCALING}"),
        ("Prim3 reset [ms], free-air prefix (median)", f"{prim3['reset_s_fast'] * 1e3:.0f}",
         ""),
        ("Prim3 reset [ms], full lead-in (median)", f"{prim3['reset_s_full'] * 1e3:.0f}", ""),
        ("  reset speed-up", f"{prim3['reset_speedup']:.2f}", ""),
        ("Prim3 episode steps/s, resets counted",
         f"{prim3['episode_steps_per_s_with_resets']:.0f}", ""),
        ("Episodic-v2 episodes/s", f"{episodic:.2f}", ""),
    ]
    if rl is not None:
        for algo in ("ppo", "sac"):
            if algo in rl:
                r = rl[algo]
                rows += [
                    (f"{algo.upper()} train steps/s, Prim3-v2", f"{r['ours_steps_per_s']:.0f}",
                     ""),
                    (f"{algo.upper()} train steps/s, Pendulum-v1",
                     f"{r['pendulum_steps_per_s']:.0f}", ""),
                    (f"  {algo.upper()} ratio Pendulum / ours", f"{r['ratio']:.2f}",
                     f"<= {TARGET_PPO_RATIO}" if algo == "ppo" else ""),
                ]
                if "reference_steps_per_s" in r:
                    rows += [
                        (f"{algo.upper()} train steps/s, Prim3-v2 before (numpy sim, full "
                         "lead-in)", f"{r['reference_steps_per_s']:.0f}", ""),
                        (f"  {algo.upper()} speed-up over before",
                         f"{r['speedup_over_reference']:.2f}", ""),
                    ]
    w = max(len(r[0]) for r in rows)
    print(f"{'metric':<{w}}  {'value':>8}  target")
    for name, val, tgt in rows:
        print(f"{name:<{w}}  {val:>8}  {tgt}")
    print(f"\npolicies at {args.policy_roll_deg:g} deg ({args.policy_episodes} episodes each)")
    print(f"{'policy':<10}{'|mis| prim3 [deg]':>19}{'paint':>8}{'return':>9}{'success':>9}")
    for name in ("nominal", "oracle"):
        r = policies[name]
        print(f"{name:<10}{r['mean_abs_misalignment_prim3_deg']:>19.2f}{r['paint_removed']:>8.3f}"
              f"{r['return']:>9.2f}{r['success_rate']:>9.2f}")
    print(f"wrote {args.out / 'results.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
