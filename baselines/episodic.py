"""Episodic policy search per tilt on ``TiltBoardScrapingEpisodic-v2``: CMA-ES and PI-BB.

Each run learns, at one tilt, the 50 phase-kernel weights of the roll coupling term
(25 per coupled primitive) from the episodic env's return: the classic DMP policy search,
an open-loop correction that needs no touch. The result is evaluated in the step-wise env
by :class:`~asm_envs.envs.policies.KernelWeightsPolicy` (re-exported here), which applies
``a(t) = sum_i K_i(p(t)) w_i`` from the observed phase: the episodic env runs the same
class inside its one step, so a search scores the same in both envs.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from asm_envs.envs.policies import KernelWeightsPolicy
from asm_envs.envs.task import task_of
from asm_envs.errors import DataError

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

STEP_ENV = "asm_envs/TiltBoardScraping-v2"


@dataclass(frozen=True)
class KernelWeightsFactory:
    """Picklable factory of a :class:`KernelWeightsPolicy`."""

    weights: tuple[float, ...]

    def __call__(self, env: Any) -> KernelWeightsPolicy:
        # the policy only converts units: it needs the env's task, not the env
        return KernelWeightsPolicy(np.asarray(self.weights), task_of(env))


class _Randn:
    """``randn(*shape)`` drawing from a Generator (CMA-ES's sampler hook)."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def __call__(self, *shape: int) -> np.ndarray:
        return self.rng.standard_normal(shape)


def _new_cmaes(n: int, knobs: dict[str, Any], rng: np.random.Generator) -> Any:
    """A CMA-ES at the zero weights that samples through ``rng``."""
    import cma

    # CMA-ES samples through our generator: no global RNG is seeded or used
    opts = {"popsize": int(knobs.get("popsize", 8)), "bounds": [-1.0, 1.0],
            "seed": math.nan, "verbose": -9, "randn": _Randn(rng)}
    return cma.CMAEvolutionStrategy(np.zeros(n), float(knobs.get("sigma0", 0.2)), opts)


def _replay_cmaes(path: Path, state: dict[str, Any], n: int, knobs: dict[str, Any]) -> Any:
    """The CMA-ES of a checkpoint, rebuilt by replaying its generations.

    The checkpoint holds no CMA-ES object (that would be a pickle), only the generator's
    initial state and every generation's samples and costs. The ES is built anew from that
    state and each generation's ``ask()`` / ``tell()`` replayed, with the episode seeds
    drawn in between, so the ES and ``state["rng"]`` end exactly where the run stopped.
    The generator the new ES samples through becomes ``state["rng"]``.

    Raises
    ------
    DataError
        If a replayed generation's samples, or the generator at the end, differ from the
        recorded ones (a checkpoint of other options or another ``cma`` version).
    """
    rng = copy.deepcopy(state["rng_init"])
    es = _new_cmaes(n, knobs, rng)
    for g, gen in enumerate(state["generations"]):
        xs = es.ask()
        samples = np.asarray(gen["samples"], dtype=np.float64)
        if len(samples) > len(xs) or not np.array_equal(np.asarray(xs[:len(samples)]),
                                                        samples):
            raise DataError(path, "CMA-ES does not replay to the recorded samples (other "
                                  "options or another cma version?); start afresh",
                            field=f"generations[{g}]")
        for _ in samples:  # the episode seeds drawn in the generation
            rng.integers(2**31)
        if len(samples) == es.popsize:
            es.tell(xs, [float(c) for c in gen["costs"]])
    if rng.bit_generator.state != state["rng"].bit_generator.state:
        raise DataError(path, "the generator does not replay to its recorded state; start "
                              "afresh", field="rng")
    state["rng"] = rng
    return es


def _factory(w: np.ndarray) -> KernelWeightsFactory:
    # float32, as the episodic env's action that the search scored: the step-wise env
    # then replays the same episode bit for bit
    return KernelWeightsFactory(tuple(float(x) for x in
                                      np.clip(w, -1.0, 1.0).astype(np.float32)))


def _rollout_cost(env: Any, w: np.ndarray, tilt: float, seed: int) -> tuple[float, dict]:
    """Cost (minus the episodic return) of one episode of the episodic env."""
    env.reset(seed=int(seed), options={"roll_deg": float(tilt)})
    _, reward, _, _, info = env.step(np.clip(w, -1.0, 1.0).astype(np.float32))
    return -float(reward), info


def _run_search(ctx: RunContext, kind: str) -> TrainOutput:
    """CMA-ES or PI-BB at ``ctx.tilt_deg`` with a checkpoint after every generation.

    The checkpoint (``OUT/checkpoint.npz``, :func:`~baselines.common.save_checkpoint`)
    holds arrays, JSON and generator states only; a resumed run gives the same result,
    bit for bit, as an uninterrupted one.
    """
    from tqdm.auto import tqdm

    if ctx.tilt_deg is None:
        raise ValueError(f"method {ctx.method!r} runs per tilt; tilt_deg=None")
    tilt = float(ctx.tilt_deg)
    budget = int(ctx.episodes if ctx.episodes is not None else ctx.hp["n_timesteps"])
    knobs = dict(ctx.hp.get("method", {}))
    env = make_step_env(ctx.env_id)
    n = int(np.prod(env.action_space.shape))
    rng = ctx.rng("search", repr(tilt))
    ckpt_path = ctx.out_dir / "checkpoint.npz"
    state = load_checkpoint(ckpt_path) if ctx.resume else None
    schedule = ctx.curve_schedule(budget, start=False)
    es: Any = None
    if state is None:
        state = {"episodes": 0, "steps": 0, "curve": [], "best": (math.inf, np.zeros(n)),
                 "history": [], "rng": rng}
        if kind == "cmaes":
            # what a resume replays the ES from (see _replay_cmaes)
            state["rng_init"] = copy.deepcopy(rng)
            state["generations"] = []
            es = _new_cmaes(n, knobs, rng)
        else:
            state["theta"] = np.zeros(n)
            state["sigma"] = float(knobs.get("sigma", 0.2))
    elif kind == "cmaes":
        es = _replay_cmaes(ckpt_path, state, n, knobs)
    rng = state["rng"]  # one generator: the CMA sampler draws from it too
    logger = make_logger(ctx.out_dir)
    t0 = time.perf_counter()
    with tqdm(total=budget, initial=state["episodes"], disable=not ctx.progress,
              desc=f"{ctx.method} {tilt:g} deg", unit="episode") as bar:
        while state["episodes"] < budget:
            left = budget - state["episodes"]
            if kind == "cmaes":
                xs = es.ask()
                xs = xs[:left] if len(xs) > left else xs
                samples = np.array(xs, dtype=np.float64)  # as asked, before tell()
                costs = []
                for x in xs:
                    c, info = _rollout_cost(env, np.asarray(x), tilt, int(rng.integers(2**31)))
                    costs.append(c)
                    state["steps"] += int(info["episode_length"])
                    bar.update(1)
                if len(xs) == es.popsize:
                    es.tell(xs, costs)
                state["generations"].append({"samples": samples, "costs": list(costs)})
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
    mean = np.asarray(es.mean if kind == "cmaes" else state["theta"])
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
