"""Fit the deployable feedback models on all of a dataset's demos (paper pipeline step 3).

The leave-one-demo-out benchmark measures generalization; the model that then drives the
robot is trained on every demo. Rows are shuffled (seeded) and 85 % train it while 15 %
serve early stopping, as in the benchmark's train/validation split.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from asm_envs.constants import ROLL_AXIS

from .bench.protocol import DEFAULT_BUDGET, Budget, make_model
from .data import SupervisedSet
from .model import FeedbackModel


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


__all__ = ["fit_final_models"]
