"""Fit the deployable feedback models on all of a dataset's demos (paper pipeline step 3).

The leave-one-demo-out benchmark measures generalization; the model that then drives the
robot is trained on every demo. Rows are shuffled (seeded) and 85 % train it while 15 %
serve early stopping, as in the benchmark's train/validation split
(:func:`fit_final_models`). :func:`train_policy` fits them on a dataset file and saves them
as a :class:`~feedback_models.policy.CouplingPolicy` bundle (``asm-envs train-policy``).
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import asm_envs  # noqa: F401  (registers the env ids)
from asm_envs.constants import ROLL_AXIS
from asm_envs.datasets.hdf5 import load_dataset

from .bench.protocol import DEFAULT_BUDGET, Budget, make_model
from .data import SupervisedSet
from .model import FeedbackModel
from .policy import CouplingPolicy

#: The env a trained policy bundle is made for.
POLICY_ENV_ID = "asm_envs/TiltBoardScraping-v2"


def fit_final_models(
    dataset: Any,
    *,
    family: str = "pmnn_100",
    prims: Sequence[int] = (2, 3),
    seed: int = 0,
    budget: Budget = DEFAULT_BUDGET,
    val_fraction: float = 0.15,
) -> dict[int, FeedbackModel]:
    """One fitted roll-coupling model per primitive, trained on all demos.

    Parameters
    ----------
    dataset : FeedbackDataset
        A corrected dataset (:func:`asm_envs.datasets.load_dataset`).
    family : str
        Family id (one of :data:`feedback_models.registry.FAMILIES`).
    prims : sequence of int
        Primitives to fit (the coupled ones).
    seed : int
        Seed of the shuffle and of the models.
    budget : Budget
        Training budget.
    val_fraction : float
        Share of rows held out for early stopping, in (0, 0.5].

    Returns
    -------
    dict of int to FeedbackModel
    """
    if not 0 < val_fraction <= 0.5:
        raise ValueError(f"val_fraction={val_fraction!r} is out of range; allowed: (0, 0.5]")
    models = {}
    for prim in prims:
        rows = dataset.primitive(int(prim))
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), int(prim), 9]))
        order = rng.permutation(rows.dS.shape[0])
        n_val = max(1, round(val_fraction * len(order)))
        val_idx, train_idx = order[:n_val], order[n_val:]

        def subset(idx: np.ndarray, rows: Any = rows) -> SupervisedSet:
            return SupervisedSet(rows.dS[idx], rows.p[idx], rows.u[idx],
                                 rows.C[idx, ROLL_AXIS:ROLL_AXIS + 1])

        model = make_model(family, budget, seed=int(seed) * 10 + int(prim))
        model.fit(subset(train_idx), subset(val_idx))
        models[int(prim)] = model
    return models


@dataclass(frozen=True)
class TrainedPolicy:
    """What :func:`train_policy` wrote.

    Attributes
    ----------
    path : Path
        The bundle directory.
    models : dict of int to FeedbackModel
        The fitted model of each primitive.
    skill_mismatch : str or None
        A warning when the dataset was recorded with another skill than the env runs.
    wall_s : float
        Wall time of the load, fit and save [s].
    """

    path: Path
    models: dict[int, FeedbackModel]
    skill_mismatch: str | None
    wall_s: float

    def describe(self) -> str:
        """One line per primitive (class, best validation NMSE) and where it went."""
        lines = []
        for prim, model in sorted(self.models.items()):
            h = model.history
            best = None if h is None else h.best_val_nmse
            lines.append(f"primitive {prim}: {type(model).__name__}, best validation NMSE "
                         f"{best}")
        lines.append(f"wrote {self.path} in {self.wall_s:.1f} s")
        return "\n".join(lines)


def train_policy(dataset_path: str | os.PathLike[str], out: str | os.PathLike[str], *,
                 family: str = "pmnn_100", skill: str | os.PathLike[str] | None = None,
                 seed: int = 0) -> TrainedPolicy:
    """Fit ``family`` on every demo of a dataset file and save it as a policy bundle.

    Parameters
    ----------
    dataset_path : path-like
        A corrected dataset (:func:`asm_envs.datasets.load_dataset`).
    out : path-like
        The bundle directory to write (:meth:`CouplingPolicy.save`).
    family : str
        Family id (:data:`feedback_models.registry.FAMILIES`).
    skill : path-like, optional
        The skill the dataset was recorded with (default: the shipped one).
    seed : int
        Seed of the shuffle and of the models.

    Returns
    -------
    TrainedPolicy
    """
    import gymnasium as gym

    t0 = time.perf_counter()
    dataset = load_dataset(dataset_path)
    models = fit_final_models(dataset, family=family, seed=seed)
    env = gym.make(POLICY_ENV_ID, skill=None if skill is None else str(skill))
    base: Any = env.unwrapped
    digest = dataset.metadata.get("skill_digest")
    mismatch = None
    if digest is not None and digest != base.skill.digest():
        mismatch = (f"{dataset_path} was recorded with skill {digest[:12]}, the env runs "
                    f"{base.skill.digest()[:12]}; pass --skill")
    path = CouplingPolicy(models, env).save(out)
    env.close()
    return TrainedPolicy(Path(path), models, mismatch, time.perf_counter() - t0)


__all__ = ["POLICY_ENV_ID", "TrainedPolicy", "fit_final_models", "train_policy"]
