"""The authors' PI2 + retraining loop (Sutanto et al., arXiv 2007.00450), at one novel tilt.

Each iteration:

1. run the closed loop with the current PMNN at the tilt;
2. fit the open-loop-equivalent DMP coupling: least-squares phase-kernel weights ``w``
   (25 per coupled primitive, the episodic env's parametrisation) of the roll coupling
   the PMNN applied;
3. improve ``w`` with per-time-step PI2 (:func:`baselines.pi2.pi2_time_update`: the
   relative-entropy temperature, the cost-to-go of every step, ``samples`` rollouts per
   update), the cost of a step being minus the env's reward;
4. run the improved DMP and retrain the PMNN, starting from its current weights and
   normalisation (:func:`~baselines.pmnn.warm_start_copy`, then ``fit(...,
   warm_start=True)``), on the demos plus the improved rollouts' ``(dS, p, u, C)``, the
   rollouts' rows repeated ``rollout_repeat`` times;
5. repeat, within the episode budget.

The PMNN after every iteration is saved as a ``CouplingPolicy`` bundle.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from asm_envs.constants import ROLL_AXIS
from asm_envs.envs.task import ScrapingTask, task_of
from feedback_models.closed_loop import bundle_factory
from feedback_models.data import SupervisedSet
from feedback_models.policy import CouplingPolicy
from feedback_models.training import TrainingConfig

from .common import (
    RunContext,
    TrainOutput,
    curve_point,
    load_checkpoint,
    make_logger,
    make_step_env,
    save_checkpoint,
)
from .episodic import KernelWeightsPolicy
from .pi2 import pi2_time_update
from .pmnn import load_pmnns, warm_start_copy

__all__ = ["fit_kernel_weights", "record_rollout", "train_pi2_retrain"]


def record_rollout(env: Any, policy: Any, *, tilt_deg: float, seed: int) -> dict[str, np.ndarray]:
    """One episode with per-step observations, actions, rewards and primitives.

    Returns
    -------
    dict
        ``obs`` (T, 43): the observation each action was chosen from; ``action`` (T,);
        ``reward`` (T,); ``prim`` (T,) int.
    """
    obs, info = env.reset(seed=int(seed), options={"roll_deg": float(tilt_deg)})
    rows: dict[str, list] = {"obs": [], "action": [], "reward": [], "prim": []}
    done = False
    while not done:
        a = np.asarray(policy(obs, info), dtype=np.float32).reshape(1)
        nxt, r, term, trunc, info = env.step(a)
        rows["obs"].append(np.asarray(obs, dtype=np.float64))
        rows["action"].append(float(np.clip(a[0], -1.0, 1.0)))
        rows["reward"].append(float(r))
        rows["prim"].append(int(info["primitive"]))
        obs, done = nxt, bool(term or trunc)
    return {k: np.asarray(v) for k, v in rows.items()}


def _activations(kp: KernelWeightsPolicy, obs: np.ndarray) -> np.ndarray:
    """Kernel activations (T, n_prim * n_basis) of every step (0 outside coupled prims)."""
    n = kp.n_basis
    g = np.zeros((len(obs), len(kp.prims) * n))
    for t, o in enumerate(obs):
        prim, k = kp.basis(o)
        if prim in kp.prims:
            i = kp.prims.index(prim)
            g[t, i * n:(i + 1) * n] = k
    return g


def fit_kernel_weights(kp: KernelWeightsPolicy, obs: np.ndarray, action: np.ndarray,
                       ridge: float = 1e-6) -> np.ndarray:
    """Least-squares kernel weights reproducing ``action`` (the open-loop-equivalent DMP).

    Parameters
    ----------
    kp : KernelWeightsPolicy
        Supplies the kernels and the primitive order.
    obs : ndarray, shape (T, 43)
    action : ndarray, shape (T,)
    ridge : float
        Tikhonov term (kernels far from any sample stay near 0).

    Returns
    -------
    ndarray, shape (n_prim * n_basis,), clipped to [-1, 1]
    """
    g = _activations(kp, obs)
    a = np.asarray(action, dtype=np.float64)
    w = np.linalg.solve(g.T @ g + ridge * np.eye(g.shape[1]), g.T @ a)
    return np.clip(w, -1.0, 1.0)


def _pairs(task: ScrapingTask, roll: dict[str, np.ndarray], prim: int
           ) -> SupervisedSet | None:
    sel = roll["prim"] == prim
    if not sel.any():
        return None
    dec = [task.decode_observation(o.astype(np.float32)) for o in roll["obs"][sel]]
    ds = np.stack([d[0] for d in dec])
    p = np.array([d[1] for d in dec])
    u = np.array([d[2] for d in dec])
    c = roll["action"][sel] * task.orientation_scale  # the roll coupling term applied [rad]
    return SupervisedSet(ds, p, u, c[:, None])


def _retrain(models: dict[int, Any], demos: Any, rollouts: list[SupervisedSet | None],
             prim: int, knobs: dict[str, Any], rng: np.random.Generator, seed: int) -> Any:
    rows = demos.primitive(prim)
    sets = [SupervisedSet(rows.dS, rows.p, rows.u, rows.C[:, ROLL_AXIS:ROLL_AXIS + 1])]
    for s in rollouts:
        if s is not None:
            sets.extend([s] * int(knobs.get("rollout_repeat", 10)))
    data = SupervisedSet.concatenate(sets)
    order = rng.permutation(data.n)
    n_val = max(1, round(0.15 * data.n))
    steps = int(knobs.get("retrain_steps", 500))
    cfg = TrainingConfig(lr=float(knobs.get("retrain_lr", 1e-3)), max_steps=steps,
                         eval_every=max(1, steps // 10), patience=10)
    model = warm_start_copy(models[prim], training=cfg, seed=seed)
    model.fit(data.subset(order[n_val:]), data.subset(order[:n_val]), warm_start=True)
    return model


def train_pi2_retrain(ctx: RunContext) -> TrainOutput:
    """The PI2 + retraining loop at ``ctx.tilt_deg`` from the demo PMNN.

    Returns
    -------
    TrainOutput
        Its factory runs the last iteration's bundle (``OUT/iter{k}/bundle``).
    """
    from tqdm.auto import tqdm

    from asm_envs.datasets.hdf5 import load_dataset

    if ctx.tilt_deg is None:
        raise ValueError("pi2_retrain fine-tunes at one tilt; tilt_deg=None")
    if ctx.dataset is None:
        raise ValueError("pi2_retrain retrains on the demos; dataset=None")
    tilt = float(ctx.tilt_deg)
    bundle0 = ctx.require_pmnn()
    knobs = dict(ctx.hp.get("method", {}))
    budget = int(ctx.episodes if ctx.episodes is not None else ctx.hp["n_timesteps"])
    samples, updates = int(knobs.get("samples", 38)), int(knobs.get("updates", 1))
    improved = int(knobs.get("improved_rollouts", 2))
    per_iter = 1 + samples * updates + improved
    iterations = max(1, min(int(knobs.get("iterations", 4)), budget // per_iter))
    sigma, kl = float(knobs.get("sigma", 0.1)), float(knobs.get("kl_bound", 1.0))
    env = make_step_env(ctx.env_id, tilt_deg=tilt)
    task = task_of(env)  # the unit conversions of the policies and the pairs
    ckpt = ctx.out_dir / "checkpoint.npz"  # arrays, JSON, generator state: no pickle
    state = load_checkpoint(ckpt) if ctx.resume else None
    if state is None:
        state = {"iteration": 0, "episodes": 0, "steps": 0, "bundle": str(bundle0),
                 "rng": ctx.rng("loop", repr(tilt)), "history": [],
                 "curve": [curve_point(bundle_factory(bundle0), env_id=ctx.env_id,
                                       tilts=[tilt], seeds=ctx.curve_seeds, episodes=0,
                                       steps=0)]}
    rng: np.random.Generator = state["rng"]
    demos = load_dataset(ctx.dataset)
    logger = make_logger(ctx.out_dir)
    t0 = time.perf_counter()
    with tqdm(total=iterations * per_iter, initial=state["episodes"], unit="episode",
              disable=not ctx.progress, desc=f"pi2_retrain {tilt:g} deg") as bar:
        while state["iteration"] < iterations:
            it = state["iteration"]
            policy = CouplingPolicy.load(state["bundle"], task)
            roll = record_rollout(env, policy, tilt_deg=tilt, seed=int(rng.integers(2**31)))
            n_ep, n_st = 1, len(roll["action"])
            kp = KernelWeightsPolicy(None, task)
            w = fit_kernel_weights(kp, roll["obs"], roll["action"])
            cost0 = -float(roll["reward"].sum())
            bar.update(1)
            for _ in range(updates):
                eps = rng.standard_normal((samples, w.size)) * sigma
                costs, acts = [], []
                for e in eps:
                    r = record_rollout(env, KernelWeightsPolicy(w + e, task), tilt_deg=tilt,
                                       seed=int(rng.integers(2**31)))
                    costs.append(-r["reward"])
                    acts.append(_activations(kp, r["obs"]))
                    n_ep, n_st = n_ep + 1, n_st + len(r["reward"])
                    bar.update(1)
                T = max(len(c) for c in costs)
                c_mat = np.zeros((samples, T))
                for k, c in enumerate(costs):
                    c_mat[k, :len(c)] = c
                g = np.zeros((T, w.size))
                for a in acts:  # the steps' activations agree across samples (same skill)
                    g[:len(a)] = np.maximum(g[:len(a)], a)
                w = np.clip(pi2_time_update(w, eps, c_mat, g, kl_bound=kl), -1.0, 1.0)
            pairs: dict[int, list] = {2: [], 3: []}
            costs_imp = []
            for _ in range(improved):
                r = record_rollout(env, KernelWeightsPolicy(w, task), tilt_deg=tilt,
                                   seed=int(rng.integers(2**31)))
                costs_imp.append(-float(r["reward"].sum()))
                n_ep, n_st = n_ep + 1, n_st + len(r["reward"])
                bar.update(1)
                for prim in pairs:
                    pairs[prim].append(_pairs(task, r, prim))
            models = load_pmnns(state["bundle"])
            new = {prim: _retrain(models, demos, pairs[prim], prim, knobs, rng,
                                  seed=int(ctx.seed) * 100 + it * 10 + prim)
                   if prim in models else None for prim in pairs}
            new = {k: v for k, v in new.items() if v is not None}
            out = CouplingPolicy(new, task).save(ctx.out_dir / f"iter{it + 1}" / "bundle")
            state["bundle"] = str(out)
            state["episodes"] += n_ep
            state["steps"] += n_st
            state["iteration"] = it + 1
            state["history"].append({"iteration": it + 1, "closed_loop_cost": cost0,
                                     "improved_cost": float(np.mean(costs_imp)) if costs_imp
                                     else None})
            logger.record("loop/closed_loop_cost", cost0)
            if costs_imp:
                logger.record("loop/improved_cost", float(np.mean(costs_imp)))
            logger.dump(state["episodes"])
            state["curve"].append(curve_point(bundle_factory(out), env_id=ctx.env_id,
                                              tilts=[tilt], seeds=ctx.curve_seeds,
                                              episodes=state["episodes"],
                                              steps=state["steps"]))
            save_checkpoint(ckpt, state)
    env.close()
    logger.close()
    return TrainOutput(factory=bundle_factory(state["bundle"]), env_id=ctx.env_id,
                       episodes=state["episodes"], steps=state["steps"], curve=state["curve"],
                       extra={"history": state["history"], "iterations": iterations,
                              "tilt_deg": tilt, "train_wall_s": time.perf_counter() - t0})
