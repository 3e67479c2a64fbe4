"""Training on the simulation and predicting on the real trials.

Each family is trained on each simulated dataset with the model and budget of the
benchmark (:func:`feedback_models.final.fit_final_models`: all demos, 85 % train, 15 %
early stopping by validation NMSE; simulated demos only), then predicts the roll coupling
term of every real trial, under every finger map, from the trial's real dS and phase. No
fit reads the real coupling term.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Mapping, Sequence

import numpy as np

from asm_envs.datasets import FeedbackDataset

from ..bench import Budget
from ..final import fit_final_models
from .protocol import PRIMS
from .trials import RealTrialData

__all__ = ["Predictions", "train_and_predict"]

#: ``preds[dataset][trial][finger map][family][prim]``: the predicted roll coupling term
#: on the trial's electrode updates, rad.
Predictions = dict[str, dict[str, dict[str, dict[str, dict[int, np.ndarray]]]]]


def train_and_predict(datasets: Mapping[str, FeedbackDataset], families: Sequence[str],
                      trial_data: Mapping[str, RealTrialData], finger_maps: Sequence[str],
                      *, seed: int, budget: Budget, progress: bool = True
                      ) -> tuple[Predictions, dict[str, dict[str, float]]]:
    """Train every family on every dataset; predict every trial under every finger map.

    The fits run in the order of ``itertools.product(datasets, families)``, each seeded
    with ``seed`` (the order and the seeds make the numbers).

    Parameters
    ----------
    datasets : mapping of str to FeedbackDataset
        The simulated training sets by label.
    families : sequence of str
        Family ids (:mod:`feedback_models.registry`).
    trial_data : mapping of str to RealTrialData
        The real trials by label (:func:`~.trials.real_trial_data`); their ``pairs``
        are the models' inputs.
    finger_maps : sequence of str
        The finger maps predicted under (each a key of every trial's ``pairs``).
    seed : int
        Seed of the shuffles and the models.
    budget : Budget
        The training budget (:data:`feedback_models.bench.DEFAULT_BUDGET` or
        :data:`~feedback_models.bench.QUICK_BUDGET`).
    progress : bool, default True
        Show a progress bar.

    Returns
    -------
    preds : Predictions
        ``preds[dataset][trial][finger map][family][prim]``, rad.
    wall : dict
        ``wall[dataset][family]``: wall time of the fits, s.
    """
    from tqdm import tqdm

    preds: Predictions = {
        ds: {tr: {f: {} for f in finger_maps} for tr in trial_data} for ds in datasets}
    wall: dict[str, dict[str, float]] = {ds: {} for ds in datasets}
    jobs = list(itertools.product(datasets, families))
    bar = tqdm(jobs, desc="train on simulation", disable=not progress)
    for ds, fam in bar:
        bar.set_postfix_str(f"{ds}: {fam}")
        t0 = time.perf_counter()
        models = fit_final_models(datasets[ds], family=fam, prims=PRIMS, seed=seed,
                                  budget=budget)
        wall[ds][fam] = time.perf_counter() - t0
        for tr, data in trial_data.items():
            for fmap in finger_maps:
                pp = data.pairs[fmap]
                preds[ds][tr][fmap][fam] = {
                    prim: models[prim].predict(pp[prim].dS, pp[prim].p, pp[prim].u)[:, 0]
                    for prim in PRIMS}
    bar.close()
    return preds, wall
