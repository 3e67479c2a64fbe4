"""The sim-to-real check end to end: load the inputs, train, score, write the outputs.

:func:`load_inputs` loads the real trials and the simulated datasets (collecting the
missing defaults) and the teacher's statistics at each trial's tilt;
:func:`run_sim_to_real` trains every family on every dataset, scores each prediction on
each trial's real coupling term (per trial, pooled, the goals), replays PMNN-100's
prediction open loop and writes ``results.json``, ``table.md`` and the figures. This is
what ``asm-envs sim-to-real`` runs.
"""

from __future__ import annotations

import itertools
import json
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from asm_envs.atomic import atomic_write_json
from asm_envs.calibration.real_trial import RealTrial
from asm_envs.constants import ROLL_AXIS
from asm_envs.datasets import FeedbackDataset

from ..bench import DEFAULT_BUDGET, QUICK_BUDGET
from ..registry import get_family
from .datasets import DATASET_FLAGS, load_datasets
from .figures import figure_curves, plot_figures
from .metrics import goal_checks, pooled_scores, scores, trace_stats
from .protocol import (
    GOAL_FAMILY,
    GOAL_NMSE_MAX,
    MAP_ROLES,
    PRIMS,
    REPLAY_FAMILY,
    RESULT_MAP,
    TARGETS,
)
from .replay import hold_rows, replay
from .tables import format_tables
from .teacher import teacher_near
from .training import train_and_predict
from .trials import RealTrialData, TrialSpec, load_trials, real_trial_data

__all__ = ["SimToRealInputs", "load_inputs", "run_sim_to_real"]


@dataclass(frozen=True)
class SimToRealInputs:
    """The loaded inputs of one sim-to-real check.

    Attributes
    ----------
    specs : dict of str to TrialSpec
        The trials by label, in order.
    trials : dict of str to RealTrial
        The loaded trials, by label.
    datasets : dict
        The training sets by label: ``(path, FeedbackDataset)``
        (:func:`~.datasets.load_datasets`).
    teacher : dict
        ``teacher[dataset][trial]``: :func:`~.teacher.teacher_near` of the dataset at the
        trial's tilt.
    """

    specs: dict[str, TrialSpec]
    trials: dict[str, RealTrial]
    datasets: dict[str, tuple[Path, FeedbackDataset]]
    teacher: dict[str, dict[str, dict[str, Any]]]


def load_inputs(trials: Sequence[TrialSpec], *, dataset: Path | None = None,
                randomized: Path | None = None, no_randomized: bool = False,
                wide: Path | None = None, no_wide: bool = False, collect: bool = True,
                progress: bool = True) -> SimToRealInputs:
    """Load the real trials, the simulated datasets and the teacher's statistics.

    Parameters
    ----------
    trials : sequence of TrialSpec
        The real trials (:func:`~.trials.resolve_trials`).
    dataset, randomized, no_randomized, wide, no_wide, collect, progress
        As :func:`~.datasets.load_datasets` (``--dataset``, ``--dataset-randomized``,
        ``--no-randomized``, ``--dataset-wide``, ``--no-wide``, not ``--no-collect``,
        not ``--no-progress``).

    Returns
    -------
    SimToRealInputs

    Raises
    ------
    FileNotFoundError or ValueError
        If a trial or a dataset is missing or cannot be loaded, or a dataset has no demo
        at the settings a trial's tilt picks; the message names the flag.
    """
    specs = {s.label: s for s in trials}
    loaded = load_trials(list(specs.values()))
    datasets = load_datasets(dataset, randomized=randomized, no_randomized=no_randomized,
                             wide=wide, no_wide=no_wide, collect=collect, progress=progress)
    teacher = {ds: {tr: teacher_near(data, specs[tr].tilt_deg) for tr in loaded}
               for ds, (_, data) in datasets.items()}
    return SimToRealInputs(specs=specs, trials=loaded, datasets=datasets, teacher=teacher)


def run_sim_to_real(out: Path, inputs: SimToRealInputs, *, families: Sequence[str],
                    finger_maps: Sequence[str], seed: int = 0, quick: bool = False,
                    figures: bool = True, progress: bool = True, command: str | None = None,
                    t_start: float | None = None) -> dict[str, Any]:
    """Train, score and report; write ``results.json``, ``table.md`` and the figures.

    Sets torch to one thread (a shared machine: one thread per training). The real
    coupling term is only scored against: no fit reads it.

    Parameters
    ----------
    out : Path
        Output directory (created).
    inputs : SimToRealInputs
        :func:`load_inputs`.
    families : sequence of str
        Family ids to train.
    finger_maps : sequence of str
        Finger maps to report (keys of :data:`asm_envs.datasets.real_pairs.FINGER_MAPS`);
        the goals are checked for :data:`~.protocol.RESULT_MAP` only.
    seed : int, default 0
        Seed of the shuffles and the models.
    quick : bool, default False
        The benchmark's quick budget (a smoke run) instead of its default one.
    figures : bool, default True
        Write the PNG figures (needs matplotlib).
    progress : bool, default True
        Show progress bars.
    command : str, optional
        The command line, recorded in ``results.json``.
    t_start : float, optional
        ``time.perf_counter()`` when the run started (default: now), for the wall time.

    Returns
    -------
    dict
        The results document (what ``results.json`` holds, before its JSON round trip);
        ``doc["files"]`` names the files written.
    """
    t_start = time.perf_counter() if t_start is None else t_start
    import torch
    from tqdm import tqdm

    torch.set_num_threads(1)  # a shared 2-core machine: one thread per training
    specs, trials, datasets = inputs.specs, inputs.trials, inputs.datasets
    out.mkdir(parents=True, exist_ok=True)

    # Each real trial: targets (independent of the finger map) and pairs per finger map.
    # They are computed once and only scored against: no fit below reads them.
    data = {tr: real_trial_data(trial, finger_maps)
            for tr, trial in tqdm(trials.items(), desc="real trials", disable=not progress)}
    targets = {tr: d.targets for tr, d in data.items()}

    budget = QUICK_BUDGET if quick else DEFAULT_BUDGET
    preds, wall = train_and_predict({ds: d for ds, (_, d) in datasets.items()}, families,
                                    data, finger_maps, seed=seed, budget=budget,
                                    progress=progress)

    runs: dict[str, dict[str, dict[str, Any]]] = {}
    replay_curves: dict[str, dict[str, dict[str, dict[int, dict[str, np.ndarray]]]]] = {}
    for ds in datasets:
        runs[ds], replay_curves[ds] = {}, {}
        for tr, trial in trials.items():
            p = preds[ds][tr]
            sc = {tid: {fmap: {fam: {str(prim): scores(p[fmap][fam][prim],
                                                       targets[tr][tid][prim])
                                     for prim in PRIMS} for fam in families}
                        for fmap in finger_maps} for tid in TARGETS}
            rdoc, rcurves = _replays(p, data[tr], trial, families, finger_maps)
            runs[ds][tr] = {"scores": sc, "teacher": inputs.teacher[ds][tr], "replay": rdoc}
            replay_curves[ds][tr] = rcurves
    # The paper's way of scoring several sessions: one pooled NMSE, each trial weighted
    # equally (issue 30, item 6), beside the per-trial numbers.
    pooled = {ds: {fmap: {fam: {str(prim): pooled_scores(
        [preds[ds][tr][fmap][fam][prim] for tr in trials],
        [targets[tr]["primary"][prim] for tr in trials]) for prim in PRIMS}
        for fam in families} for fmap in finger_maps} for ds in datasets}
    real = {tr: {tid: {str(prim): trace_stats(data[tr].cts[tid][prim].t[data[tr].rows[prim]],
                                              data[tr].cts[tid][prim].duration,
                                              targets[tr][tid][prim])
                       for prim in PRIMS} for tid in TARGETS} for tr in trials}
    tilts = {tr: specs[tr].tilt_deg for tr in trials}
    # The goals are stated for the geometric map only: the swapped map is a diagnostic, and
    # choosing a map by its score would be tuning (issue 30, item 2).
    goals = ({ds: {fmap: goal_checks({tr: runs[ds][tr]["scores"]["primary"][fmap][GOAL_FAMILY]
                                      for tr in trials}, tilts,
                                     pooled=pooled[ds][fmap][GOAL_FAMILY])
                   for fmap in finger_maps if fmap == RESULT_MAP} for ds in datasets}
             if GOAL_FAMILY in families else {})

    labels = {fam: get_family(fam).label for fam in families}
    ds0, tr0 = next(iter(datasets)), next(iter(trials))
    doc: dict[str, Any] = {
        "note": "The real C_target is a test set: no model, knob or selection saw it.",
        "command": command,
        "seed": seed,
        "budget": vars(budget) if hasattr(budget, "__dict__") else str(budget),
        "quick": bool(quick), "families": list(families), "family_labels": labels,
        "finger_maps": list(finger_maps), "result_map": RESULT_MAP,
        "map_roles": {f: MAP_ROLES.get(f, f) for f in finger_maps},
        "datasets": {ds: {"path": str(path), "flag": DATASET_FLAGS[ds],
                          "n_demos": len(dset.demos),
                          "settings_deg": sorted({float(d.roll_deg) for d in dset.demos})}
                     for ds, (path, dset) in datasets.items()},
        "trials": {tr: {"path": str(s.path), "source": trials[tr].source,
                        "tilt_deg": s.tilt_deg, "tilt_source": s.tilt_source,
                        "shipped": s.shipped} for tr, s in specs.items()},
        "targets": {tid: {"convention": c, "smoothing": s} for tid, (c, s) in TARGETS.items()},
        "primary_target": "primary", "roll_axis": ROLL_AXIS,
        "runs": runs, "real": real, "pooled": pooled,
        "goal_family": GOAL_FAMILY, "goal_target": "primary", "goal_nmse_max": GOAL_NMSE_MAX,
        "goals": goals,
        # The one-trial layout of earlier versions, for its readers: the scores of the
        # first dataset on the first trial (the same numbers as in "runs").
        "reference_run": {"dataset": ds0, "trial": tr0},
        "scores": runs[ds0][tr0]["scores"],
        "wall_time_train_s": wall,
    }
    files = {"results": str(out / "results.json"), "table": str(out / "table.md")}
    if figures:
        for ds, tr in itertools.product(datasets, trials):
            curves = figure_curves(data[tr], finger_maps, preds[ds][tr], replay_curves[ds][tr])
            files.update(plot_figures(out, doc, curves, ds, tr))
    doc["files"] = files
    doc["wall_time_s"] = time.perf_counter() - t_start
    (out / "table.md").write_text(format_tables(doc) + "\n")
    atomic_write_json(out / "results.json", json.loads(json.dumps(doc, default=float)))
    return doc


def _replays(preds: Mapping[str, Mapping[str, Mapping[int, np.ndarray]]],
             data: RealTrialData, trial: RealTrial, families: Sequence[str],
             finger_maps: Sequence[str]) -> tuple[dict[str, dict[str, Any]],
                                                  dict[str, dict[int, dict[str, np.ndarray]]]]:
    """The open-loop replay of :data:`~.protocol.REPLAY_FAMILY`'s prediction, per map.

    Returns the summaries (``[finger map][str(prim)]``) and the curves (``[finger
    map][prim]``: phase ``s``, ``roll_deg``, ``human_deg``); both empty when the family is
    not among ``families``.
    """
    rdoc: dict[str, dict[str, Any]] = {}
    rcurves: dict[str, dict[int, dict[str, np.ndarray]]] = {}
    if REPLAY_FAMILY in families:
        for fmap in finger_maps:
            rdoc[fmap], rcurves[fmap] = {}, {}
            for prim in PRIMS:
                ct = data.cts["primary"][prim]
                c_rows = hold_rows(preds[fmap][REPLAY_FAMILY][prim], data.rows[prim],
                                   trial.primitive(prim).n_rows)
                r = replay(ct, c_rows)
                rcurves[fmap][prim] = {"s": ct.t / ct.duration,
                                       "roll_deg": r.pop("roll_deg"),
                                       "human_deg": r.pop("human_deg")}
                rdoc[fmap][str(prim)] = r
    return rdoc, rcurves
