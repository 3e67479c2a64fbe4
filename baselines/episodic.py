"""Episodic policy search per tilt on ``TiltBoardScrapingEpisodic-v0``: CMA-ES and PI-BB.

Each run learns, at one tilt, the 50 phase-kernel weights of the roll coupling term
(25 per coupled primitive) from the episodic env's return: the classic DMP policy search,
an open-loop correction that needs no touch. The result is evaluated in the step-wise env
by :class:`KernelWeightsPolicy`, which applies ``a(t) = sum_i K_i(p(t)) w_i`` from the
observed phase, as the episodic env does inside its one step.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from .common import (
    RunContext,
    TrainOutput,
    curve_point,
    load_checkpoint,
    make_logger,
    make_step_env,
    save_checkpoint,
)
from .pi2 import pi2_bb_update

__all__ = ["KernelWeightsFactory", "KernelWeightsPolicy", "train_cmaes", "train_pi2_bb"]

STEP_ENV = "asm_envs/TiltBoardScraping-v0"


class KernelWeightsPolicy:
    """Open-loop coupling from phase-kernel weights, for the step-wise env.

    Parameters
    ----------
    weights : array_like, shape (n_prim * n_basis,), or None
        Ordered (primitive, kernel), as the episodic env's action (roll coupling);
        None is all zeros (the nominal plan).
    env : gymnasium.Env
        A step-wise ``TiltBoardScraping`` env (or a wrapper).
    """

    def __init__(self, weights: Any, env: Any) -> None:
        base = env.unwrapped
        if tuple(base.action_space.shape) != (1,):
            raise ValueError(f"env action shape {base.action_space.shape}; allowed: (1,) "
                             "(coupling='roll')")
        self.env = base
        self.prims = tuple(p for p in (1, 2, 3) if p in base.coupled_primitives)
        self.n_basis = base.skill.primitives[0].canonical.n_basis
        n_w = len(self.prims) * self.n_basis
        w = np.zeros(n_w) if weights is None else np.asarray(weights, np.float64).reshape(-1)
        if w.size != len(self.prims) * self.n_basis:
            raise ValueError(f"weights has {w.size} entries; allowed: "
                             f"{len(self.prims) * self.n_basis}")
        self.w = {p: np.clip(w[i * self.n_basis:(i + 1) * self.n_basis], -1.0, 1.0)
                  for i, p in enumerate(self.prims)}
        self._zero = np.zeros(1, dtype=np.float32)

    def basis(self, obs: Any) -> tuple[int, np.ndarray]:
        """The primitive and its normalised kernel activations ``K_i(p)`` (n_basis,)."""
        _, p, _, prim = self.env.decode_observation(obs)
        canon = self.env.skill.primitives[prim - 1].canonical
        return prim, canon.normalized_basis(np.array([p], dtype=np.float64))[0]

    def __call__(self, obs: Any, info: dict | None = None) -> np.ndarray:
        """The action ``sum_i K_i(p) w_i`` (0 outside the coupled primitives)."""
        prim, k = self.basis(obs)
        if prim not in self.w:
            return self._zero.copy()
        return np.array([np.clip(k @ self.w[prim], -1.0, 1.0)], dtype=np.float32)


@dataclass(frozen=True)
class KernelWeightsFactory:
    """Picklable factory of a :class:`KernelWeightsPolicy`."""

    weights: tuple[float, ...]

    def __call__(self, env: Any) -> KernelWeightsPolicy:
        return KernelWeightsPolicy(np.asarray(self.weights), env)


class _Randn:
    """Picklable ``randn(*shape)`` drawing from a Generator (CMA-ES's sampler hook)."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def __call__(self, *shape: int) -> np.ndarray:
        return self.rng.standard_normal(shape)


def _factory(w: np.ndarray) -> KernelWeightsFactory:
    return KernelWeightsFactory(tuple(float(x) for x in np.clip(w, -1.0, 1.0)))


def _rollout_cost(env: Any, w: np.ndarray, tilt: float, seed: int) -> tuple[float, dict]:
    """Cost (minus the episodic return) of one episode of the episodic env."""
    env.reset(seed=int(seed), options={"roll_deg": float(tilt)})
    _, reward, _, _, info = env.step(np.clip(w, -1.0, 1.0).astype(np.float32))
    return -float(reward), info


def _run_search(ctx: RunContext, kind: str) -> TrainOutput:
    """CMA-ES or PI-BB at ``ctx.tilt_deg`` with a checkpoint after every generation."""
    from tqdm.auto import tqdm

    if ctx.tilt_deg is None:
        raise ValueError(f"method {ctx.method!r} runs per tilt; tilt_deg=None")
    tilt = float(ctx.tilt_deg)
    budget = int(ctx.episodes if ctx.episodes is not None else ctx.hp["n_timesteps"])
    knobs = dict(ctx.hp.get("method", {}))
    env = make_step_env(ctx.env_id)
    n = int(np.prod(env.action_space.shape))
    rng = ctx.rng("search", repr(tilt))
    ckpt_path = ctx.out_dir / "checkpoint.pkl"
    state = load_checkpoint(ckpt_path) if ctx.resume else None
    schedule = ctx.curve_schedule(budget, start=False)
    if state is None:
        state = {"episodes": 0, "curve": [], "best": (math.inf, np.zeros(n)), "history": []}
        if kind == "cmaes":
            import cma

            # CMA-ES samples through our generator: no global RNG is seeded or used
            opts = {"popsize": int(knobs.get("popsize", 8)), "bounds": [-1.0, 1.0],
                    "seed": math.nan, "verbose": -9, "randn": _Randn(rng)}
            state["es"] = cma.CMAEvolutionStrategy(np.zeros(n), float(knobs.get("sigma0", 0.2)),
                                                   opts)
        else:
            state["theta"] = np.zeros(n)
            state["sigma"] = float(knobs.get("sigma", 0.2))
        state["rng"] = rng
    rng = state["rng"]  # one pickle: the CMA sampler's generator is this same object
    state.setdefault("steps", 0)
    logger = make_logger(ctx.out_dir)
    t0 = time.perf_counter()
    with tqdm(total=budget, initial=state["episodes"], disable=not ctx.progress,
              desc=f"{ctx.method} {tilt:g} deg", unit="episode") as bar:
        while state["episodes"] < budget:
            left = budget - state["episodes"]
            if kind == "cmaes":
                es = state["es"]
                xs = es.ask()
                xs = xs[:left] if len(xs) > left else xs
                costs = []
                for x in xs:
                    c, info = _rollout_cost(env, np.asarray(x), tilt, int(rng.integers(2**31)))
                    costs.append(c)
                    state["steps"] += int(info["episode_length"])
                    bar.update(1)
                if len(xs) == es.popsize:
                    es.tell(xs, costs)
                mean = np.asarray(es.mean, dtype=np.float64)
                pop = [np.asarray(x) for x in xs]
            else:
                k = min(int(knobs.get("samples", 8)), left)
                theta, sigma = state["theta"], state["sigma"]
                eps = rng.standard_normal((k, n)) * sigma
                costs = []
                for e in eps:
                    c, info = _rollout_cost(env, theta + e, tilt, int(rng.integers(2**31)))
                    costs.append(c)
                    state["steps"] += int(info["episode_length"])
                    bar.update(1)
                if k >= 2:
                    state["theta"] = np.clip(
                        pi2_bb_update(theta, eps, np.asarray(costs),
                                      kl_bound=float(knobs.get("kl_bound", 1.0))), -1.0, 1.0)
                    state["sigma"] = sigma * float(knobs.get("sigma_decay", 0.9))
                mean = state["theta"]
                pop = [theta + e for e in eps]
            before = state["episodes"]
            state["episodes"] += len(costs)
            j = int(np.argmin(costs))
            if costs[j] < state["best"][0]:
                state["best"] = (float(costs[j]), np.asarray(pop[j]).copy())
            state["history"].append({"episodes": state["episodes"],
                                     "cost_mean": float(np.mean(costs)),
                                     "cost_min": float(np.min(costs))})
            logger.record("train/cost_mean", float(np.mean(costs)))
            logger.record("train/cost_min", float(np.min(costs)))
            logger.dump(state["episodes"])
            # one point per generation, however many scheduled counts it passed (the
            # policy only changes between generations)
            if any(before < p <= state["episodes"] for p in schedule):
                state["curve"].append(curve_point(
                    _factory(mean), env_id=STEP_ENV, tilts=[tilt], seeds=ctx.curve_seeds,
                    episodes=state["episodes"], steps=state["steps"]))
            save_checkpoint(ckpt_path, state)
    env.close()
    logger.close()
    mean = np.asarray(state["es"].mean if kind == "cmaes" else state["theta"])
    np.save(ctx.out_dir / "weights.npy", np.clip(mean, -1.0, 1.0))
    return TrainOutput(factory=_factory(mean), env_id=STEP_ENV, episodes=state["episodes"],
                       steps=state["steps"], curve=state["curve"],
                       extra={"history": state["history"], "tilt_deg": tilt,
                              "train_wall_s": time.perf_counter() - t0})


def train_cmaes(ctx: RunContext) -> TrainOutput:
    """CMA-ES (the ``cma`` package) on the 50 kernel weights at ``ctx.tilt_deg``.

    The cost is minus the episodic return; the evaluated policy is the final mean.
    """
    return _run_search(ctx, "cmaes")


def train_pi2_bb(ctx: RunContext) -> TrainOutput:
    """PI-BB (:func:`baselines.pi2.pi2_bb_update`) on the 50 kernel weights at one tilt."""
    return _run_search(ctx, "pi2")
