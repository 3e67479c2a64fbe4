"""One variant of the drift study: every quantity it compares, computed in this process.

The study runs this in a fresh process per variant (``asm-envs drift --worker NAME``, a
hidden option), under the variant's environment (:mod:`asm_envs.studies.drift_variants`),
and reads back the ``.npz`` that :func:`run_worker` writes.
"""

from __future__ import annotations

import dataclasses
import os

import gymnasium as gym
import numpy as np

import asm_envs  # noqa: F401  (registers the ids)
from asm_envs.demos import build_skill
from asm_envs.demos.collect import collect_demo
from asm_envs.demos.records import METRIC_NAMES
from asm_envs.envs.policies import KernelWeightsPolicy, OraclePolicy
from asm_envs.sim.simulator import ScrapingSim, SimConfig
from asm_envs.skills import load_default_skill
from asm_envs.studies.drift_variants import EPISODE_KINDS, SENSITIVITY

__all__ = ["compute_quantities", "episode_quantities", "run_worker",
           "sim_config_with"]

#: Fixed kernel weights of the open-loop episode (drawn once, seed 3, as in the tests).
_WEIGHTS_SEED = 3


def sim_config_with(gain: str | None) -> SimConfig:
    """The default SimConfig, or with the :data:`~asm_envs.studies.drift_variants.
    SENSITIVITY` entry ``gain`` applied."""
    cfg = SimConfig()
    if gain is None:
        return cfg
    _, path, factor = SENSITIVITY[gain]
    group, field = path.split(".")
    sub = getattr(cfg, group)
    sub = dataclasses.replace(sub, **{field: getattr(sub, field) * factor})
    return dataclasses.replace(cfg, **{group: sub})


def episode_quantities(policy_kind: str, tilt: float, seed: int,
                       sim_config: SimConfig | None = None) -> dict[str, np.ndarray]:
    """One TiltBoardScraping-v2 episode: the misalignment per step and the paint removed.

    Parameters
    ----------
    policy_kind : {"oracle", "kernel_weights"}
        The oracle, or fixed kernel weights (uniform in +-0.3, seed 3).
    tilt : float
        Board roll [deg].
    seed : int
        The reset's seed.
    sim_config : SimConfig, optional
        The simulator's configuration (default: the env's).

    Returns
    -------
    dict
        ``misalignment_deg`` (per step [deg]) and ``paint`` (shape (1,), the fraction
        removed at the end).
    """
    env = gym.make("asm_envs/TiltBoardScraping-v2", sim_config=sim_config)
    policy: OraclePolicy | KernelWeightsPolicy
    if policy_kind == "oracle":
        policy = OraclePolicy(env)
    else:
        w = np.random.default_rng(_WEIGHTS_SEED).uniform(-0.3, 0.3, 50)
        policy = KernelWeightsPolicy(w, env)
    obs, info = env.reset(seed=seed, options={"roll_deg": tilt})
    mis, paint = [], 0.0
    done = False
    while not done:
        obs, _, term, trunc, info = env.step(policy(obs, info))
        mis.append(info["roll_misalignment_deg"])
        paint = info["paint_removed"]
        done = term or trunc
    env.close()
    return {"misalignment_deg": np.asarray(mis), "paint": np.array([paint])}


def compute_quantities(tilt_deg: float, seed: int, *, gain: str | None = None,
                       skill: bool = True) -> dict[str, np.ndarray]:
    """Every quantity the drift study compares, under this process's environment.

    Parameters
    ----------
    tilt_deg : float
        Board roll of the demo and the episodes [deg].
    seed : int
        Seed of the demo and the episodes.
    gain : str, optional
        A :data:`~asm_envs.studies.drift_variants.SENSITIVITY` key to apply.
    skill : bool
        Also regenerate the default skill (seed 0, 15 demos; about 30 s).

    Returns
    -------
    dict
        ``demo_pose`` [m, quaternion], ``demo_tactile`` [counts, float64],
        ``demo_paint`` [fraction] of a corrected demo on the shipped skill's plan;
        ``skill_pose`` and ``skill_tactile`` (``S_expected`` of primitives 1-3
        concatenated [counts]) with ``skill``; ``<kind>_misalignment_deg`` and
        ``<kind>_paint`` for each of :data:`~asm_envs.studies.drift_variants.EPISODE_KINDS`.
    """
    cfg = sim_config_with(gain)
    out: dict[str, np.ndarray] = {}
    demo = collect_demo(tilt_deg, 0, seed=seed, mode="corrected",
                        plan=load_default_skill().plan(), sim=ScrapingSim(cfg))
    out["demo_pose"] = demo.pose
    out["demo_tactile"] = demo.tactile.astype(np.float64)
    out["demo_paint"] = demo.metrics[-1:, METRIC_NAMES.index("paint_removed")]
    if skill:
        fitted = build_skill(seed=0, n_demos=15, progress=False, sim=ScrapingSim(cfg))
        out["skill_pose"] = fitted.plan().poses
        out["skill_tactile"] = np.concatenate([fitted.expected_tactile(i) for i in (1, 2, 3)])
    for kind in EPISODE_KINDS:
        ep = episode_quantities(kind, tilt_deg, seed, cfg)
        out[f"{kind}_misalignment_deg"] = ep["misalignment_deg"]
        out[f"{kind}_paint"] = ep["paint"]
    return out


def run_worker(out: str | os.PathLike[str], tilt_deg: float, seed: int, *,
               gain: str | None = None, skill: bool = True) -> None:
    """:func:`compute_quantities`, saved to ``out`` (``np.savez``)."""
    arrays = compute_quantities(tilt_deg, seed, gain=gain, skill=skill)
    np.savez(out, **arrays)  # type: ignore[arg-type]
