#!/usr/bin/env python
"""Sim-to-real check: feedback models trained on the simulation, tested on real trials.

Each feedback-model family is trained on each simulated dataset given (--dataset, and
optionally --dataset-randomized: one collected with session randomisation,
scripts/collect_demos.py --randomize-sessions), with the model and budget that
scripts/benchmark_models.py uses (feedback_models.final.fit_final_models: all demos,
85 % train, 15 % early stopping by validation NMSE; simulated demos only). Each trained
model then predicts the roll coupling term of every real corrected demonstration given
(--trial; default both shipped trials: setting 2, +2.5 deg, and the hand-208 session at
about +6.25 deg; asm_envs.calibration.real_trial) from its real dS and phase
(asm_envs.datasets.real_pairs). Every (dataset, trial, family, primitive, finger map)
is reported.

The real coupling term is a TEST SET: no model, knob or selection sees it. It only
enters the metrics below.

Trials and their tilt. The board tilt of a shipped trial is known (recognised by its
path or its SHA-256). Another file needs --trial-tilt, one value per --trial file in the
same order (a shipped trial's value must then be its known tilt). The tilt orders the
trials for the goals and picks the teacher's demos it is compared with.

Targets. The real C_target is extracted three ways (asm_envs.datasets.real_pairs):
"primary" is our convention (tau = T, the quantity our models learn) on the orientation
smoothed by the authors' 1.5 Hz filter; "authors" is the authors' convention (tau = 2 T,
their derivatives and forcing term; the one their published spread is in); "ours_10hz"
is our convention on our 10 Hz filter. The primary target was fixed before any model was
scored.

Channel mapping. The real fingers are mapped onto the simulated ones both ways
(--finger-maps): rf_first (simulated finger 0 = RF, the calibration's choice) and
lf_first (swapped). Every number is reported under each, but rf_first is the result: it
is the map the robot's geometry gives (docs/robot_grasp.md), and the goals are checked
for it only. The swapped map is a diagnostic; choosing a map by its score is tuning.

Metrics per dataset, trial, family, primitive (2, 3) and finger map: NMSE against the
real C_target (mean squared error / variance of the target), the MSE of the model and
the MSE of predicting zero, the NMSE of predicting zero, the Pearson correlation over
time, the mean predicted and real correction, whether their signs agree and their
ratio. The real C_target is also set against the teacher's in each simulated dataset at
the trial's tilt (or at the two settings around it: mean, peak, phase of the peak, mean
+- std over demos).

Pooled over the trials given (issue 30, item 6), as the paper scores several sessions:
per dataset, finger map, family and primitive, the mean of the trials' MSEs over the
variance of the pooled target with each trial weighted equally (the mean within-trial
variance plus the variance of the trial means; feedback_models.metrics.pooled_nmse), with
the zero predictor's pooled NMSE as the floor and 1 as the goal.

Goals (issues 21 and 30), per dataset, for PMNN-100 on the primary target under the
geometric finger map: on every trial and both primitives NMSE < 1 (better than
predicting the real mean), MSE < the zero predictor's MSE and the sign of the mean
correction right; per primitive the mean predicted correction rises with the trial's
tilt (the +6.25 deg trial's above the +2.5 deg trial's, as on the robot); and per
primitive the pooled NMSE below the zero predictor's (the floor) and below 1 (the goal).
Each check is printed as measured, pass or fail; nothing is tuned to pass them.

Training sets: the default dataset (the paper's 2.5-10 deg), the session-randomised one,
and a wide one spanning -10 to 10 deg (--dataset-wide; runs/dataset_wide, collected if
missing), since simulation makes negative tilts free; the goals are reported for each.

The anchor: the authors' own PMNNs, trained on real demonstrations of three sessions,
transfer across sessions with a pooled primitive-2 NMSE of 1.4-5.8 over four real trials
(worse than predicting zero) and the wrong sign at a negative tilt
(shared/data/robot_geometry.md); a simulation-trained model that gets every sign right
with a pooled NMSE below 1 transfers better than the robot's own models do.

Open-loop replay. PMNN-100's prediction from the real dS drives our quaternion DMP (tau =
T, the nominal forcing term of the published DMP, from the human's start state of each
primitive); the roll it would have produced is compared with the human's, per dataset
and trial.

Outputs in --out: results.json, table.md, and per dataset and trial
sim_to_real_<dataset>_<trial>.png (the paper's robot figure: C_target and each family's
prediction over the phase, the real dS of RF6 below) and replay_<dataset>_<trial>.png.
Datasets are labelled "default" (--dataset) and "randomized" (--dataset-randomized),
trials by their file name without ".npz". The table is also printed.

Examples
--------
  python scripts/sim_to_real.py --out runs/sim_to_real
  python scripts/sim_to_real.py --out runs/sim_to_real \
      --dataset-randomized runs/dataset_randomized/dataset.h5
  python scripts/sim_to_real.py --out /tmp/s2r --quick --families pmnn_100 ffnn
  python scripts/sim_to_real.py --out /tmp/s2r --trial my_trial.npz --trial-tilt 5.0
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import shlex
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

DEFAULT_DATASET = Path("runs/dataset/dataset.h5")
#: The session-randomised training set when --dataset-randomized is not given: collected
#: like ``collect_demos.py --randomize-sessions --out runs/dataset_sessions`` if missing.
DEFAULT_RANDOMIZED = Path("runs/dataset_sessions/dataset.h5")
#: Default path of the wide training set (issue 30, item 6): the paper's tilts are all
#: positive; simulation makes negative ones free.
DEFAULT_WIDE = Path("runs/dataset_wide/dataset.h5")
#: Its settings [deg]: -10 to 10 in the paper's 2.5 deg steps, without the nominal 0.
WIDE_SETTINGS_DEG: tuple[float, ...] = (-10.0, -7.5, -5.0, -2.5, 2.5, 5.0, 7.5, 10.0)
#: Label of each training dataset in the outputs, by its flag.
DATASET_FLAGS: dict[str, str] = {"default": "--dataset", "randomized": "--dataset-randomized",
                                 "wide": "--dataset-wide"}
#: Extraction of the real C_target: (convention, smoothing) per target id, primary first.
TARGETS: dict[str, tuple[str, str]] = {
    "primary": ("ours", "authors"),
    "authors": ("authors", "authors"),
    "ours_10hz": ("ours", "ours"),
}
PRIMS: tuple[int, ...] = (2, 3)
#: The family of the open-loop replay (the paper's model).
REPLAY_FAMILY = "pmnn_100"
#: The family the goals are stated for (issue 21: PMNN-100).
GOAL_FAMILY = "pmnn_100"
#: The finger map that is the result: simulated finger 0 sits where the robot's RF does
#: (docs/robot_grasp.md). The other map is reported as a diagnostic only.
RESULT_MAP = "rf_first"
#: How the outputs name each map's role.
MAP_ROLES: dict[str, str] = {"rf_first": "geometric: the result",
                             "lf_first": "swapped: a diagnostic only"}
#: NMSE bound of the goals: 1 is the NMSE of predicting the real mean.
GOAL_NMSE_MAX = 1.0
#: The electrode the paper's robot figure plots: the right finger's #6.
PLOTTED_ELECTRODE = "RF6"
#: Two tilts closer than this are the same setting, deg.
TILT_ATOL_DEG = 1e-6


# ---------------------------------------------------------------------------- trials
@dataclass(frozen=True)
class TrialSpec:
    """One real trial to test on, with its board tilt.

    Attributes
    ----------
    label : str
        Its name in the outputs (the file name without ``.npz``; made unique).
    path : Path
        The ``.npz`` file.
    tilt_deg : float
        Board roll, deg.
    tilt_source : str
        ``"shipped"`` (from :data:`asm_envs.calibration.real_trial.SHIPPED_TRIALS`) or
        ``"--trial-tilt"``.
    shipped : str or None
        The shipped trial's file name if the file is one (by path or SHA-256), else None.
    """

    label: str
    path: Path
    tilt_deg: float
    tilt_source: str
    shipped: str | None


def default_trials() -> list[Path]:
    """The shipped real trials: +2.5 deg (the default trial) first, then hand 208."""
    from asm_envs.calibration.real_trial import DEFAULT_TRIAL_PATH, HAND208_TRIAL_PATH

    return [DEFAULT_TRIAL_PATH, HAND208_TRIAL_PATH]


def shipped_trial(path: Path) -> tuple[str, float] | None:
    """The shipped trial ``path`` is (by resolved path or SHA-256), as (name, tilt [deg]).

    A byte-for-byte copy elsewhere (e.g. ``../shared/data/real_robot/``) is the same
    trial, so the checksum recognises it too. Returns None for any other file.
    """
    from asm_envs.calibration.real_trial import SHIPPED_TRIALS
    from asm_envs.safe_io import file_sha256

    resolved = path.resolve()
    for name, (ship_path, _, tilt) in SHIPPED_TRIALS.items():
        if resolved == ship_path.resolve():
            return name, float(tilt)
    sha = file_sha256(path)
    for name, (_, ship_sha, tilt) in SHIPPED_TRIALS.items():
        if sha == ship_sha:
            return name, float(tilt)
    return None


def resolve_trials(paths: Sequence[Path], tilts_deg: Sequence[float] | None, *,
                   tilt_limit_deg: float | None = None) -> list[TrialSpec]:
    """Pair each ``--trial`` file with its board tilt.

    Parameters
    ----------
    paths : sequence of Path
        The real trial files, in order.
    tilts_deg : sequence of float or None
        ``--trial-tilt``: one board roll per file (deg), or None to use the shipped
        tilts (then every file must be a shipped trial).
    tilt_limit_deg : float, optional
        Largest allowed ``|tilt|``, deg (default
        :data:`asm_envs.constants.TILT_LIMIT_DEG`).

    Returns
    -------
    list of TrialSpec

    Raises
    ------
    ValueError
        If a file is missing or listed twice, a non-shipped file has no tilt, the
        number of tilts differs from the number of files, a tilt is not finite or out
        of range, or a tilt contradicts a shipped trial's; the message names the flag,
        the value and what is allowed.
    """
    from asm_envs.calibration.real_trial import SHIPPED_TRIALS
    from asm_envs.constants import TILT_LIMIT_DEG
    from asm_envs.safe_io import file_sha256

    limit = TILT_LIMIT_DEG if tilt_limit_deg is None else float(tilt_limit_deg)
    paths = [Path(p) for p in paths]
    if not paths:
        raise ValueError("--trial needs at least one file")
    for p in paths:
        if not p.is_file():
            raise ValueError(f"--trial {str(p)!r}: no such file (a real trial .npz)")
    shas: dict[str, Path] = {}
    for p in paths:
        sha = file_sha256(p)
        if sha in shas:
            raise ValueError(f"--trial lists the same trial twice: {str(shas[sha])!r} and "
                             f"{str(p)!r} (equal SHA-256); give each trial once")
        shas[sha] = p
    if tilts_deg is not None and len(tilts_deg) != len(paths):
        raise ValueError(f"--trial-tilt got {len(tilts_deg)} value(s) for {len(paths)} "
                         "--trial file(s); give one tilt per --trial file, in the same order")
    known = ", ".join(f"{name} ({tilt:+g} deg)" for name, (_, _, tilt) in SHIPPED_TRIALS.items())
    specs: list[TrialSpec] = []
    labels: set[str] = set()
    for k, p in enumerate(paths):
        ship = shipped_trial(p)
        if tilts_deg is None:
            if ship is None:
                raise ValueError(
                    f"--trial {str(p)!r} is not a shipped trial, so its board tilt is "
                    "unknown; give --trial-tilt with one tilt per --trial file, in the same "
                    f"order (deg, within +-{limit:g}). Shipped trials: {known}")
            tilt, source = ship[1], "shipped"
        else:
            tilt = float(tilts_deg[k])
            if not math.isfinite(tilt) or abs(tilt) > limit:
                raise ValueError(f"--trial-tilt {tilts_deg[k]!r} (for {str(p)!r}) must be a "
                                 f"finite tilt within +-{limit:g} deg")
            if ship is not None and abs(tilt - ship[1]) > TILT_ATOL_DEG:
                raise ValueError(f"--trial-tilt {tilt:g} for {str(p)!r} contradicts the "
                                 f"shipped trial {ship[0]}'s tilt, {ship[1]:g} deg; give "
                                 f"{ship[1]:g} for it")
            source = "shipped" if ship is not None else "--trial-tilt"
        stem = p.name[:-4] if p.name.endswith(".npz") else p.name
        label, n = stem, 2
        while label in labels:  # two files of one name in different folders
            label, n = f"{stem}_{n}", n + 1
        labels.add(label)
        specs.append(TrialSpec(label=label, path=p, tilt_deg=tilt, tilt_source=source,
                               shipped=None if ship is None else ship[0]))
    return specs


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """Parse the command line (see the module docstring).

    Besides the flags, the namespace carries ``trials`` (list of :class:`TrialSpec`).
    """
    from asm_envs.datasets.real_pairs import FINGER_MAPS
    from feedback_models.registry import family_ids

    p = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        epilog=__doc__.split("\n\n", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help="output directory for results.json, table.md and the figures")
    p.add_argument("--dataset", type=Path, default=DEFAULT_DATASET, metavar="PATH",
                   help=f"simulated corrected dataset (default: {DEFAULT_DATASET}), labelled "
                        "'default'; if it is missing it is collected with "
                        "scripts/collect_demos.py's defaults, unless --no-collect")
    p.add_argument("--dataset-randomized", type=Path, default=None, metavar="PATH",
                   help="second simulated dataset in the same format, collected with "
                        "session randomisation (scripts/collect_demos.py "
                        "--randomize-sessions), labelled 'randomized'; every family is "
                        f"trained on it too. Default: {DEFAULT_RANDOMIZED}, collected if "
                        "missing (unless --no-collect, which then skips it); a PATH given "
                        "here is never collected")
    p.add_argument("--no-randomized", action="store_true",
                   help="do not train on the session-randomised dataset")
    p.add_argument("--dataset-wide", type=Path, default=None, metavar="PATH",
                   help="a dataset whose settings span negative tilts too, labelled 'wide'; "
                        f"every family is trained on it too. Default: {DEFAULT_WIDE}, "
                        "collected if missing at "
                        f"{' '.join(f'{t:g}' for t in WIDE_SETTINGS_DEG)} deg (unless "
                        "--no-collect, which then skips it); a PATH given here is never "
                        "collected")
    p.add_argument("--no-wide", action="store_true",
                   help="do not train on the wide dataset")
    p.add_argument("--no-collect", action="store_true",
                   help="fail instead of collecting a missing --dataset, and skip a missing "
                        "default randomised dataset")
    p.add_argument("--trial", type=Path, nargs="+", default=None, metavar="PATH",
                   help="real trial .npz files, each reported (default: both shipped "
                        "trials, +2.5 deg and hand 208 at about +6.25 deg)")
    p.add_argument("--trial-tilt", type=float, nargs="+", default=None, metavar="DEG",
                   help="board roll of each --trial file, deg, one per file in the same "
                        "order; needed when a file is not a shipped trial (a shipped "
                        "trial's value must be its known tilt)")
    p.add_argument("--families", nargs="+", default=list(family_ids()), choices=family_ids(),
                   metavar="ID", help="families to train (default: all): "
                   + ", ".join(family_ids()))
    p.add_argument("--finger-maps", nargs="+", default=list(FINGER_MAPS),
                   choices=list(FINGER_MAPS), metavar="MAP",
                   help="finger maps to report (default: both): " + ", ".join(FINGER_MAPS))
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the shuffles and the models (default: 0)")
    p.add_argument("--quick", action="store_true",
                   help="the benchmark's --quick budget (max 600 steps): a smoke run")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bars")
    args = p.parse_args(argv)
    if args.seed < 0:
        p.error(f"--seed={args.seed} must be >= 0")
    if args.trial is None:
        args.trial = default_trials()
    try:
        args.trials = resolve_trials(args.trial, args.trial_tilt)
    except ValueError as exc:
        p.error(str(exc))
    if args.dataset_randomized is not None:
        same = (args.dataset_randomized.exists() and args.dataset.exists()
                and os.path.samefile(args.dataset_randomized, args.dataset))
        if same or args.dataset_randomized.resolve() == args.dataset.resolve():
            p.error(f"--dataset-randomized {str(args.dataset_randomized)!r} is the same file "
                    "as --dataset; give the dataset collected with --randomize-sessions")
    return args


# ---------------------------------------------------------------------------- metrics
def scores(pred: np.ndarray, target: np.ndarray) -> dict[str, Any]:
    """NMSE, MSE against the zero predictor's, correlation and mean correction.

    Parameters
    ----------
    pred, target : ndarray, shape (n,)
        Predicted and real roll coupling term, rad.

    Returns
    -------
    dict
        ``nmse``, ``nmse_zero`` (NMSE of predicting 0), ``mse`` and ``mse_zero`` (mean
        squared error of the prediction and of predicting 0, rad^2), ``corr`` (Pearson
        over time; NaN for a constant prediction), ``mean_pred``, ``mean_real`` (rad),
        ``sign_agrees`` and ``ratio`` (``mean_pred / mean_real``).
    """
    from feedback_models.metrics import nmse

    pred = np.asarray(pred, dtype=np.float64)
    target = np.asarray(target, dtype=np.float64)
    if pred.shape != target.shape or pred.ndim != 1 or pred.size == 0:
        raise ValueError(f"pred and target must be equal non-empty 1-D arrays; got shapes "
                         f"{pred.shape} and {target.shape}")
    corr = (float(np.corrcoef(pred, target)[0, 1])
            if np.std(pred) > 0 and np.std(target) > 0 else float("nan"))
    mp, mr = float(pred.mean()), float(target.mean())
    return {"nmse": float(nmse(pred, target)[0]),
            "nmse_zero": float(nmse(np.zeros_like(target), target)[0]),
            "mse": float(np.mean((pred - target) ** 2)),
            "mse_zero": float(np.mean(target ** 2)),
            "corr": corr, "mean_pred": mp, "mean_real": mr,
            "sign_agrees": bool(np.sign(mp) == np.sign(mr) and mr != 0),
            "ratio": mp / mr if mr != 0 else float("nan")}


def pooled_scores(preds: Sequence[np.ndarray], targets: Sequence[np.ndarray]
                  ) -> dict[str, Any]:
    """Pooled NMSE over trials, each weighted equally, against the zero predictor's.

    Parameters
    ----------
    preds, targets : sequence of ndarray, shape (n_i,)
        Per trial, the predicted and real roll coupling term, rad.

    Returns
    -------
    dict
        ``nmse`` and ``nmse_zero`` (:func:`feedback_models.metrics.pooled_nmse` of the
        prediction and of predicting 0), ``below_zero`` (the floor: better than 0) and
        ``below_one`` (the goal), ``n_trials``.
    """
    from feedback_models.metrics import pooled_nmse

    nm = float(pooled_nmse(preds, targets)[0])
    nz = float(pooled_nmse([np.zeros_like(np.asarray(t, dtype=np.float64))
                            for t in targets], targets)[0])
    return {"nmse": nm, "nmse_zero": nz, "below_zero": bool(nm < nz),
            "below_one": bool(nm < 1.0), "n_trials": len(targets)}


def goal_checks(trial_scores: Mapping[str, Mapping[str, Mapping[str, float]]],
                tilts_deg: Mapping[str, float], *, prims: Sequence[int] = PRIMS,
                nmse_max: float = GOAL_NMSE_MAX,
                pooled: Mapping[str, Mapping[str, Any]] | None = None) -> dict[str, Any]:
    """The sim-to-real goals of issues 21 and 30 on one model family's scores, as measured.

    On every trial and primitive (1) ``nmse < nmse_max`` and (2) ``mse < mse_zero``
    (better than predicting zero), and, where the scores hold ``mean_real``, (3) the sign
    of the mean correction right (issue 30); (4) per primitive, for every pair of trials of
    different tilts, the higher tilt's ``mean_pred`` is the larger (signed), as on the
    robot, where the real correction grows with the tilt; and with ``pooled`` (issue 30),
    per primitive (5) the pooled NMSE below the zero predictor's (the floor) and (6) below
    1 (the goal). A NaN fails its check. Nothing is fitted here: the verdict is read off
    the numbers.

    Parameters
    ----------
    trial_scores : mapping
        ``trial_scores[trial][str(prim)]`` holds ``nmse``, ``mse``, ``mse_zero`` and
        ``mean_pred`` (rad) of one family on the primary target (:func:`scores`).
    tilts_deg : mapping of str to float
        Board roll of each trial, deg; every trial of ``trial_scores`` needs one.
    prims : sequence of int, default (2, 3)
        The primitives checked.
    nmse_max : float, default 1.0
        Bound of goal 1 (1 is the NMSE of predicting the real mean).
    pooled : mapping, optional
        ``pooled[str(prim)]``: :func:`pooled_scores` of the family over the trials.

    Returns
    -------
    dict
        ``checks``: one dict per check with ``goal`` (``"nmse_below"``,
        ``"mse_below_zero_predictor"`` or ``"mean_pred_rises_with_tilt"``), ``prim``,
        ``trial`` (or ``trials``, low tilt first), ``value`` and ``bound`` (or
        ``values`` and ``tilts_deg``) and ``passed`` (bool, or None where a primitive
        has no two trials of different tilts); ``passed`` (all checks passed; None if
        one could not be evaluated), ``n_checks``, ``n_failed``, ``n_not_evaluated``.

    Raises
    ------
    ValueError
        If there is no trial, or a trial has no tilt or lacks a primitive or a score.
    """
    if not trial_scores:
        raise ValueError("trial_scores is empty; the goals need at least one trial")
    missing = [t for t in trial_scores if t not in tilts_deg]
    if missing:
        raise ValueError(f"tilts_deg has no tilt for trial(s) {missing}")
    need = ("nmse", "mse", "mse_zero", "mean_pred")
    for t, per in trial_scores.items():
        for prim in prims:
            row = per.get(str(prim))
            if row is None or any(k not in row for k in need):
                raise ValueError(f"trial_scores[{t!r}][{str(prim)!r}] must hold {need}")
    checks: list[dict[str, Any]] = []
    for t, per in trial_scores.items():
        for prim in prims:
            s = per[str(prim)]
            nm, mse, mz = float(s["nmse"]), float(s["mse"]), float(s["mse_zero"])
            checks.append({"goal": "nmse_below", "trial": t, "prim": int(prim),
                           "value": nm, "bound": float(nmse_max),
                           "passed": bool(nm < nmse_max)})
            checks.append({"goal": "mse_below_zero_predictor", "trial": t, "prim": int(prim),
                           "value": mse, "bound": mz, "passed": bool(mse < mz)})
            if "mean_real" in s:
                mp, mr = float(s["mean_pred"]), float(s["mean_real"])
                checks.append({"goal": "sign_right", "trial": t, "prim": int(prim),
                               "value": mp, "bound": mr,
                               "passed": bool(mr != 0.0 and np.sign(mp) == np.sign(mr))})
    by_tilt = sorted(trial_scores, key=lambda t: float(tilts_deg[t]))
    for prim in prims:
        pairs = [(lo, hi) for lo, hi in itertools.combinations(by_tilt, 2)
                 if float(tilts_deg[hi]) - float(tilts_deg[lo]) > TILT_ATOL_DEG]
        if not pairs:
            checks.append({"goal": "mean_pred_rises_with_tilt", "prim": int(prim),
                           "trials": list(by_tilt), "passed": None,
                           "note": "needs two trials of different tilts"})
        for lo, hi in pairs:
            v_lo = float(trial_scores[lo][str(prim)]["mean_pred"])
            v_hi = float(trial_scores[hi][str(prim)]["mean_pred"])
            checks.append({"goal": "mean_pred_rises_with_tilt", "prim": int(prim),
                           "trials": [lo, hi],
                           "tilts_deg": [float(tilts_deg[lo]), float(tilts_deg[hi])],
                           "values": [v_lo, v_hi], "passed": bool(v_hi > v_lo)})
    for prim in prims if pooled is not None else ():
        ps = pooled[str(prim)]
        nm, nz = float(ps["nmse"]), float(ps["nmse_zero"])
        checks.append({"goal": "pooled_below_zero_predictor", "prim": int(prim),
                       "trial": "pooled", "value": nm, "bound": nz, "passed": bool(nm < nz)})
        checks.append({"goal": "pooled_below_one", "prim": int(prim), "trial": "pooled",
                       "value": nm, "bound": float(nmse_max), "passed": bool(nm < nmse_max)})
    verdicts = [c["passed"] for c in checks]
    n_none = sum(v is None for v in verdicts)
    n_failed = sum(v is False for v in verdicts)
    return {"checks": checks, "passed": None if n_none else n_failed == 0,
            "n_checks": len(checks), "n_failed": n_failed, "n_not_evaluated": n_none}


def trace_stats(t: np.ndarray, duration: float, c: np.ndarray) -> dict[str, float]:
    """Mean, signed peak (largest magnitude) and phase of the peak of one roll trace.

    ``t`` in s since the primitive's start, ``duration`` in s, ``c`` in rad; the phase of
    the peak is ``t / duration`` there (0 at the start, 1 at the end).
    """
    k = int(np.argmax(np.abs(c)))
    return {"mean": float(np.mean(c)), "peak": float(c[k]),
            "peak_phase": float(t[k] / duration)}


def teacher_settings(settings_deg: Sequence[float], tilt_deg: float, *,
                     atol_deg: float = TILT_ATOL_DEG) -> list[float]:
    """The dataset settings the teacher is compared at, for a trial at ``tilt_deg``.

    The setting equal to the tilt if there is one (within ``atol_deg``), else the
    nearest setting below and the nearest above it (one of them at the ends of the
    range): a real tilt of 6.25 deg on settings 2.5-10 in 2.5 deg steps is set against
    the teacher at 5 and at 7.5 deg, with no interpolation between demos.

    Parameters
    ----------
    settings_deg : sequence of float
        The dataset's board rolls, deg.
    tilt_deg : float
        The real trial's board roll, deg.
    atol_deg : float, default 1e-6
        Tolerance of "equal", deg.

    Returns
    -------
    list of float
        One or two settings, ascending.
    """
    s = sorted({float(v) for v in settings_deg})
    if not s:
        raise ValueError("settings_deg is empty: the dataset has no demo")
    exact = [v for v in s if abs(v - tilt_deg) <= atol_deg]
    if exact:
        return exact[:1]
    below = [v for v in s if v < tilt_deg]
    above = [v for v in s if v > tilt_deg]
    return ([below[-1]] if below else []) + ([above[0]] if above else [])


def teacher_stats(dataset: Any, roll_deg: float) -> dict[str, dict[str, Any]]:
    """:func:`trace_stats` of the teacher's roll coupling term at ``roll_deg``, per prim.

    Returns mean and std over the demos of each statistic, and the demos' mean trace on
    101 points of normalised time (for the figure), keyed by the primitive as a string.
    """
    from asm_envs.constants import ROLL_AXIS

    demos = [d for d in dataset.demos if abs(d.roll_deg - roll_deg) < TILT_ATOL_DEG]
    if not demos:
        raise ValueError(f"the dataset has no demo at {roll_deg} deg; settings "
                         f"{sorted({d.roll_deg for d in dataset.demos})}")
    out: dict[str, dict[str, Any]] = {}
    grid = np.linspace(0.0, 1.0, 101)
    for prim in PRIMS:
        rows, curves = [], []
        for d in demos:
            pp = d.primitives[prim]
            dur = float(pp.t[-1]) if pp.t[-1] > 0 else 1.0
            c = pp.C_target[:, ROLL_AXIS]
            rows.append(trace_stats(pp.t, dur, c))
            curves.append(np.interp(grid, pp.t / dur, c))
        row = {k: {"mean": float(np.mean([r[k] for r in rows])),
                   "std": float(np.std([r[k] for r in rows]))}
               for k in ("mean", "peak", "peak_phase")}
        row["n_demos"] = len(demos)
        row["curve_grid"] = grid.tolist()
        row["curve_mean"] = np.mean(curves, axis=0).tolist()
        row["curve_std"] = np.std(curves, axis=0).tolist()
        out[str(prim)] = row
    return out


def teacher_near(dataset: Any, tilt_deg: float) -> dict[str, dict[str, dict[str, Any]]]:
    """:func:`teacher_stats` at each of :func:`teacher_settings`, keyed by ``f"{s:g}"``."""
    return {f"{s:g}": teacher_stats(dataset, s)
            for s in teacher_settings([d.roll_deg for d in dataset.demos], tilt_deg)}


# ---------------------------------------------------------------------------- replay
def hold_rows(values: np.ndarray, update_rows: np.ndarray, n_rows: int) -> np.ndarray:
    """Hold one value per electrode update over the 300 Hz rows until the next update."""
    runs = np.diff(np.append(update_rows, n_rows))
    return np.repeat(values, runs, axis=0)


def replay(ct: Any, roll_c_rows: np.ndarray) -> dict[str, Any]:
    """Integrate our quaternion DMP with a predicted roll coupling term (open loop).

    Parameters
    ----------
    ct : RealCouplingTarget
        The primary target of the primitive (our convention): its ``forcing`` is the
        nominal forcing term, its start state the human's.
    roll_c_rows : ndarray, shape (n,)
        Roll coupling term on the 300 Hz rows, rad.

    Returns
    -------
    dict
        ``roll_deg`` (replayed roll relative to the nominal unroll, deg), ``human_deg``
        (the human's), and summaries: final and mean roll of both, RMS difference (deg).
    """
    from asm_envs.constants import ROLL_AXIS
    from asm_envs.datasets.real_pairs import relative_rotation
    from asm_envs.dmp import QuaternionDMP

    n = ct.t.shape[0]
    C = np.zeros((n, 3))
    C[:, ROLL_AXIS] = roll_c_rows
    traj = QuaternionDMP().rollout(n, float(ct.t[1] - ct.t[0]), Q0=ct.Q[0], goal=ct.goal,
                                   tau=ct.tau, omega0=ct.omega[0], domega0=ct.domega[0],
                                   coupling=ct.forcing + C)
    roll = np.degrees(relative_rotation(traj.Q, ct.Q_nominal)[:, ROLL_AXIS])
    human = ct.roll_deviation_deg
    return {"roll_deg": roll, "human_deg": human,
            "final_replay_deg": float(roll[-1]), "final_human_deg": float(human[-1]),
            "mean_replay_deg": float(roll.mean()), "mean_human_deg": float(human.mean()),
            "rms_diff_deg": float(np.sqrt(np.mean((roll - human) ** 2)))}


# ---------------------------------------------------------------------------- report
def _f(v: Any, digits: int = 2) -> str:
    if isinstance(v, bool):
        return "yes" if v else "**no**"
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{digits}f}"


def _verdict(passed: bool | None, *, bold: bool = True) -> str:
    fail = "**FAIL**" if bold else "FAIL"
    return {True: "pass", False: fail, None: "not evaluated"}[passed]


def format_goals(goals: Mapping[str, Any], label: str) -> list[str]:
    """Markdown lines of one :func:`goal_checks` result, headed by ``label``."""
    lines = [f"**Goals, {label}: {_verdict(goals['passed'], bold=False)}** "
             f"({goals['n_failed']} of {goals['n_checks']} checks failed, "
             f"{goals['n_not_evaluated']} not evaluated)",
             "", "| goal | trial | prim | measured | bound | result |", "|---|---|---|---|---|---|"]
    for c in goals["checks"]:
        if c["goal"] == "mean_pred_rises_with_tilt":
            trials = " < ".join(c["trials"])
            if c["passed"] is None:
                lines.append(f"| mean pred rises with tilt | {trials} | {c['prim']} | - | - | "
                             f"not evaluated ({c['note']}) |")
                continue
            lo, hi = c["values"]
            t_lo, t_hi = c["tilts_deg"]
            lines.append(f"| mean pred rises with tilt | {c['trials'][0]} ({t_lo:+g} deg) < "
                         f"{c['trials'][1]} ({t_hi:+g} deg) | {c['prim']} | {_f(hi)} "
                         f"(high tilt) | > {_f(lo)} (low tilt) | {_verdict(c['passed'])} |")
        else:
            name = {"nmse_below": "NMSE", "mse_below_zero_predictor": "MSE vs zero predictor",
                    "sign_right": "sign of the mean correction (pred vs real)",
                    "pooled_below_zero_predictor": "pooled NMSE vs zero predictor's",
                    "pooled_below_one": "pooled NMSE"}[c["goal"]]
            lines.append(f"| {name} | {c['trial']} | {c['prim']} | {_f(c['value'], 3)} | "
                         f"< {_f(c['bound'], 3)} | {_verdict(c['passed'])} |")
    return lines + [""]


def format_tables(doc: dict[str, Any]) -> str:
    """The Markdown tables of ``results.json``."""
    fams = doc["families"]
    labels = doc["family_labels"]
    trials = doc["trials"]
    lines: list[str] = []
    for ds, ds_info in doc["datasets"].items():
        runs = doc["runs"][ds]
        lines += [f"## Trained on the `{ds}` dataset ({ds_info['flag']} {ds_info['path']}, "
                  f"{ds_info['n_demos']} demos)", ""]
        goals = doc["goals"].get(ds) or {}
        if not goals:
            lines += [f"Goals not evaluated: {doc['goal_family']} is not among --families.", ""]
        for fmap, g in goals.items():
            lines += format_goals(g, f"{labels.get(doc['goal_family'], doc['goal_family'])}, "
                                     f"dataset `{ds}`, finger map `{fmap}`")
        if doc.get("pooled"):
            lines += [f"**Pooled over the {len(trials)} trials, dataset `{ds}`** (primary "
                      "target; each trial weighted equally: the mean MSE over the mean "
                      "within-trial variance plus the variance of the trial means)", "",
                      "| family | finger map | prim | pooled NMSE | pooled NMSE of zero | "
                      "below zero's | below 1 |", "|---|---|---|---|---|---|---|"]
            for fmap in doc["finger_maps"]:
                for fam in fams:
                    for prim in PRIMS:
                        s = doc["pooled"][ds][fmap][fam][str(prim)]
                        lines.append(f"| {labels[fam]} | {fmap} | {prim} | {_f(s['nmse'])} | "
                                     f"{_f(s['nmse_zero'])} | {_verdict(s['below_zero'])} | "
                                     f"{_verdict(s['below_one'])} |")
            lines.append("")
        for fmap in doc["finger_maps"]:
            lines += [f"**Primary target, dataset `{ds}`, finger map `{fmap}` "
                      f"({MAP_ROLES.get(fmap, fmap)})** (real "
                      "C_target: our convention, the authors' 1.5 Hz smoothing; MSE in rad^2)",
                      "", "| trial | tilt [deg] | family | prim | NMSE | NMSE of zero | MSE | "
                      "MSE of zero | mean pred | mean real | corr | sign | ratio |",
                      "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
            for tr, run in runs.items():
                for fam in fams:
                    for prim in PRIMS:
                        s = run["scores"]["primary"][fmap][fam][str(prim)]
                        lines.append(
                            f"| {tr} | {trials[tr]['tilt_deg']:+g} | {labels[fam]} | {prim} | "
                            f"{_f(s['nmse'])} | {_f(s['nmse_zero'])} | {_f(s['mse'])} | "
                            f"{_f(s['mse_zero'])} | {_f(s['mean_pred'])} | "
                            f"{_f(s['mean_real'])} | {_f(s['corr'])} | "
                            f"{_f(s['sign_agrees'])} | {_f(s['ratio'])} |")
            lines.append("")
        lines += [f"**Other extractions of the real C_target, dataset `{ds}`** (NMSE / NMSE "
                  "of zero / corr / ratio)", "",
                  "| trial | family | finger map | target | prim 2 | prim 3 |",
                  "|---|---|---|---|---|---|"]
        for tr, run in runs.items():
            for fam in fams:
                for fmap in doc["finger_maps"]:
                    for tid in TARGETS:
                        if tid == "primary":
                            continue
                        cells = []
                        for prim in PRIMS:
                            s = run["scores"][tid][fmap][fam][str(prim)]
                            cells.append(f"{_f(s['nmse'])} / {_f(s['nmse_zero'])} / "
                                         f"{_f(s['corr'])} / {_f(s['ratio'])}")
                        lines.append(f"| {tr} | {labels[fam]} | {fmap} | {tid} | {cells[0]} | "
                                     f"{cells[1]} |")
        lines += ["", f"**Real C_target against the teacher's, dataset `{ds}`** (rad; phase "
                  "= t / duration; the teacher at the trial's tilt or the settings around it)",
                  "", "| trial | prim | statistic | real (primary) | real (authors) | "
                  "real (ours, 10 Hz) | teacher, mean +- std over demos |",
                  "|---|---|---|---|---|---|---|"]
        for tr, run in runs.items():
            for prim in PRIMS:
                for k in ("mean", "peak", "peak_phase"):
                    r = [doc["real"][tr][tid][str(prim)][k] for tid in TARGETS]
                    t = "; ".join(f"{s} deg: {_f(per[str(prim)][k]['mean'])} +- "
                                  f"{_f(per[str(prim)][k]['std'])}"
                                  for s, per in run["teacher"].items())
                    lines.append(f"| {tr} | {prim} | {k} | {_f(r[0])} | {_f(r[1])} | "
                                 f"{_f(r[2])} | {t} |")
        if any(run.get("replay") for run in runs.values()):
            lines += ["", f"**Open-loop replay, dataset `{ds}` "
                      f"({labels.get(REPLAY_FAMILY, REPLAY_FAMILY)} drives our DMP; roll "
                      "relative to the nominal unroll, deg)**", "",
                      "| trial | finger map | prim | final, replay | final, human | "
                      "mean, replay | mean, human | RMS difference |",
                      "|---|---|---|---|---|---|---|---|"]
            for tr, run in runs.items():
                for fmap, per in run["replay"].items():
                    for prim in PRIMS:
                        r = per[str(prim)]
                        lines.append(f"| {tr} | {fmap} | {prim} | {_f(r['final_replay_deg'])} "
                                     f"| {_f(r['final_human_deg'])} | "
                                     f"{_f(r['mean_replay_deg'])} | {_f(r['mean_human_deg'])} "
                                     f"| {_f(r['rms_diff_deg'])} |")
        lines.append("")
    return "\n".join(lines).rstrip("\n")


def plot_figures(out: Path, doc: dict[str, Any], curves: dict[str, Any], dataset: str,
                 trial: str) -> dict[str, str]:
    """Write the figure and the replay figure of one (dataset, trial) pair.

    Files ``sim_to_real_<dataset>_<trial>.png`` and ``replay_<dataset>_<trial>.png``;
    returns their paths, keyed ``figure:<dataset>:<trial>`` and
    ``replay_figure:<dataset>:<trial>``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fmaps = doc["finger_maps"]
    fams = doc["families"]
    tilt = doc["trials"][trial]["tilt_deg"]
    teacher = doc["runs"][dataset][trial]["teacher"]
    files = {}
    fig, axes = plt.subplots(len(fmaps) + 1, 2, figsize=(12, 3.2 * (len(fmaps) + 1)),
                             sharex=True, squeeze=False)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    greys = ("0.8", "0.65")
    for col, prim in enumerate(PRIMS):
        c = curves["real"][prim]
        for row, fmap in enumerate(fmaps):
            ax = axes[row, col]
            ax.plot(c["s"], c["primary"], "k", lw=2.2, label="real C_target (primary)")
            ax.plot(c["s"], c["authors"], "k--", lw=1.2, label="real, authors' convention")
            for j, (setting, per) in enumerate(teacher.items()):
                tp = per[str(prim)]
                g = np.asarray(tp["curve_grid"])
                m, sd = np.asarray(tp["curve_mean"]), np.asarray(tp["curve_std"])
                ax.fill_between(g, m - sd, m + sd, color=greys[j % len(greys)], alpha=0.7,
                                label=f"teacher {setting} deg, mean +- std")
            for k, fam in enumerate(fams):
                ax.plot(c["s"], curves["pred"][fmap][fam][prim], color=colors[k % len(colors)],
                        lw=1.0, label=doc["family_labels"][fam])
            ax.axhline(0.0, color="0.5", lw=0.5)
            ax.set_title(f"primitive {prim}, finger map {fmap}")
            ax.set_ylabel("roll coupling term [rad]")
        ax = axes[-1, col]
        ax.plot(c["s"], c["ds_plotted"], "k")
        ax.set_ylabel(f"dS of {PLOTTED_ELECTRODE} [counts]")
        ax.set_xlabel("phase (t / duration)")
    axes[0, 0].legend(fontsize=7, loc="best")
    fig.suptitle(f"Feedback models trained on the {dataset} simulated dataset, on the real "
                 f"trial {trial} ({tilt:+g} deg)")
    fig.tight_layout()
    path = out / f"sim_to_real_{dataset}_{trial}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    files[f"figure:{dataset}:{trial}"] = str(path)
    if curves.get("replay"):
        fig, axes = plt.subplots(1, 2, figsize=(12, 3.6), squeeze=False)
        for col, prim in enumerate(PRIMS):
            ax = axes[0, col]
            first = next(iter(curves["replay"].values()))[prim]
            ax.plot(first["s"], first["human_deg"], "k", lw=2.2, label="human (real trial)")
            for k, (fmap, per) in enumerate(curves["replay"].items()):
                ax.plot(per[prim]["s"], per[prim]["roll_deg"], color=colors[k % len(colors)],
                        lw=1.2, label=f"replay, {REPLAY_FAMILY}, {fmap}")
            ax.axhline(0.0, color="0.5", lw=0.8, label="nominal")
            ax.set_title(f"primitive {prim}: roll relative to the nominal plan")
            ax.set_xlabel("phase (t / duration)")
            ax.set_ylabel("roll [deg]")
        axes[0, 0].legend(fontsize=8)
        fig.suptitle(f"Open-loop replay: {dataset} dataset, real trial {trial} ({tilt:+g} deg)")
        fig.tight_layout()
        path = out / f"replay_{dataset}_{trial}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        files[f"replay_figure:{dataset}:{trial}"] = str(path)
    return files


# ---------------------------------------------------------------------------- main
def main(argv: list[str] | None = None) -> int:
    """Run the sim-to-real check; returns the exit status."""
    args = parse_args(argv)
    from asm_envs.output_lock import run_locked

    return run_locked(args.out, lambda: _run(args, argv))


def _extra_dataset(label: str, given: Path | None, skip: bool, default: Path,
                   collect_kw: dict[str, Any], flags: str, name: str,
                   args: argparse.Namespace) -> tuple[Path, Any] | None:
    """One extra training set: ``given`` (never collected), else ``default``, collected
    with ``collect_kw`` if missing (unless ``--no-collect``, which skips it), else None.

    Raises FileNotFoundError naming the flag if ``given`` does not exist.
    """
    from asm_envs.datasets import load_dataset

    if given is not None:
        if not given.exists():
            raise FileNotFoundError(
                f"{DATASET_FLAGS[label]} {str(given)!r}: no such file; collect it with "
                f"python scripts/collect_demos.py {flags} --out {str(given.parent)!r}")
        return given, load_dataset(given)
    if skip:
        return None
    if default.exists():
        return default, load_dataset(default)
    if args.no_collect:
        print(f"note: {default} is missing and --no-collect is set: skipping the {name} "
              "dataset", file=sys.stderr)
        return None
    from asm_envs.datasets.collection import collect_dataset
    from asm_envs.skills import load_default_skill

    print(f"collecting the {name} dataset into {default.parent} (as collect_demos.py "
          f"{flags})", file=sys.stderr)
    path = Path(collect_dataset(default.parent, skill=load_default_skill(),
                                progress=not args.no_progress, **collect_kw))
    return path, load_dataset(path)


def _load_datasets(args: argparse.Namespace) -> dict[str, tuple[Path, Any]]:
    """The training datasets by label: ``(path, FeedbackDataset)``.

    ``--dataset`` is collected if missing (unless ``--no-collect``);
    ``--dataset-randomized`` never is, since the default collection has no session
    randomisation. Raises FileNotFoundError or ValueError with a message naming the flag.
    """
    from asm_envs.datasets import load_dataset
    from feedback_models.bench import ensure_dataset

    out: dict[str, tuple[Path, Any]] = {}
    path = ensure_dataset(args.dataset, collect=not args.no_collect,
                          progress=not args.no_progress)
    out["default"] = (path, load_dataset(path))
    wide = " ".join(f"{t:g}" for t in WIDE_SETTINGS_DEG)
    extras = (
        ("randomized", args.dataset_randomized, args.no_randomized, DEFAULT_RANDOMIZED,
         {"randomize_sessions": True}, "--randomize-sessions", "session-randomised"),
        ("wide", args.dataset_wide, args.no_wide, DEFAULT_WIDE,
         {"settings_deg": WIDE_SETTINGS_DEG}, f"--settings-deg {wide}", "wide"),
    )
    for label, given, skip, default, collect_kw, flags, name in extras:
        got = _extra_dataset(label, given, skip, default, collect_kw, flags, name, args)
        if got is not None:
            out[label] = got
    return out


def _run(args: argparse.Namespace, argv: list[str] | None) -> int:
    """The work of :func:`main`, with ``args.out`` locked (one writer at a time)."""
    t_start = time.perf_counter()
    import torch
    from tqdm import tqdm

    from asm_envs.atomic import atomic_write_json
    from asm_envs.calibration import load_real_trial
    from asm_envs.calibration.real_trial import CHANNEL_NAMES
    from asm_envs.constants import ROLL_AXIS
    from asm_envs.datasets.real_pairs import (
        channel_permutation,
        real_coupling_target,
        real_pairs,
    )
    from feedback_models.bench import DEFAULT_BUDGET, QUICK_BUDGET
    from feedback_models.final import fit_final_models
    from feedback_models.registry import get_family

    torch.set_num_threads(1)  # a shared 2-core machine: one thread per training
    specs = {s.label: s for s in args.trials}
    trials = {}
    for label, spec in specs.items():
        try:
            trials[label] = load_real_trial(spec.path)
        except (FileNotFoundError, ValueError) as exc:
            print(f"error: --trial {str(spec.path)!r}: {exc}", file=sys.stderr)
            return 2
    try:
        datasets = _load_datasets(args)
        teacher = {ds: {tr: teacher_near(data, specs[tr].tilt_deg) for tr in trials}
                   for ds, (_, data) in datasets.items()}
    except (FileNotFoundError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)

    # Each real trial: targets (independent of the finger map) and pairs per finger map.
    # They are computed once and only scored against: no fit below reads them.
    cts, pairs, rows, targets = {}, {}, {}, {}
    for tr, trial in tqdm(trials.items(), desc="real trials", disable=args.no_progress):
        cts[tr] = {tid: {prim: real_coupling_target(trial.primitive(prim), convention=conv,
                                                    smoothing=sm) for prim in PRIMS}
                   for tid, (conv, sm) in TARGETS.items()}
        pairs[tr] = {fmap: real_pairs(trial, finger_map=fmap, primitives=PRIMS)
                     for fmap in args.finger_maps}
        rows[tr] = {prim: trial.primitive(prim).update_rows for prim in PRIMS}
        targets[tr] = {tid: {prim: cts[tr][tid][prim].roll[rows[tr][prim]] for prim in PRIMS}
                       for tid in TARGETS}

    budget = QUICK_BUDGET if args.quick else DEFAULT_BUDGET
    # preds[dataset][trial][finger map][family][prim]: roll term on the electrode updates.
    preds: dict[str, dict[str, dict[str, dict[str, dict[int, np.ndarray]]]]] = {
        ds: {tr: {f: {} for f in args.finger_maps} for tr in trials} for ds in datasets}
    wall: dict[str, dict[str, float]] = {ds: {} for ds in datasets}
    jobs = list(itertools.product(datasets, args.families))
    bar = tqdm(jobs, desc="train on simulation", disable=args.no_progress)
    for ds, fam in bar:
        bar.set_postfix_str(f"{ds}: {fam}")
        t0 = time.perf_counter()
        models = fit_final_models(datasets[ds][1], family=fam, prims=PRIMS, seed=args.seed,
                                  budget=budget)
        wall[ds][fam] = time.perf_counter() - t0
        for tr in trials:
            for fmap in args.finger_maps:
                pp = pairs[tr][fmap]
                preds[ds][tr][fmap][fam] = {
                    prim: models[prim].predict(pp[prim].dS, pp[prim].p, pp[prim].u)[:, 0]
                    for prim in PRIMS}
    bar.close()

    runs: dict[str, dict[str, dict[str, Any]]] = {}
    replay_curves: dict[str, dict[str, dict[str, dict[int, dict[str, np.ndarray]]]]] = {}
    for ds in datasets:
        runs[ds], replay_curves[ds] = {}, {}
        for tr, trial in trials.items():
            p = preds[ds][tr]
            sc = {tid: {fmap: {fam: {str(prim): scores(p[fmap][fam][prim],
                                                       targets[tr][tid][prim])
                                     for prim in PRIMS} for fam in args.families}
                        for fmap in args.finger_maps} for tid in TARGETS}
            rdoc: dict[str, dict[str, Any]] = {}
            rcurves: dict[str, dict[int, dict[str, np.ndarray]]] = {}
            if REPLAY_FAMILY in args.families:
                for fmap in args.finger_maps:
                    rdoc[fmap], rcurves[fmap] = {}, {}
                    for prim in PRIMS:
                        ct = cts[tr]["primary"][prim]
                        c_rows = hold_rows(p[fmap][REPLAY_FAMILY][prim], rows[tr][prim],
                                           trial.primitive(prim).n_rows)
                        r = replay(ct, c_rows)
                        rcurves[fmap][prim] = {"s": ct.t / ct.duration,
                                               "roll_deg": r.pop("roll_deg"),
                                               "human_deg": r.pop("human_deg")}
                        rdoc[fmap][str(prim)] = r
            runs[ds][tr] = {"scores": sc, "teacher": teacher[ds][tr], "replay": rdoc}
            replay_curves[ds][tr] = rcurves
    # The paper's way of scoring several sessions: one pooled NMSE, each trial weighted
    # equally (issue 30, item 6), beside the per-trial numbers.
    pooled = {ds: {fmap: {fam: {str(prim): pooled_scores(
        [preds[ds][tr][fmap][fam][prim] for tr in trials],
        [targets[tr]["primary"][prim] for tr in trials]) for prim in PRIMS}
        for fam in args.families} for fmap in args.finger_maps} for ds in datasets}
    real = {tr: {tid: {str(prim): trace_stats(cts[tr][tid][prim].t[rows[tr][prim]],
                                              cts[tr][tid][prim].duration,
                                              targets[tr][tid][prim])
                       for prim in PRIMS} for tid in TARGETS} for tr in trials}
    tilts = {tr: specs[tr].tilt_deg for tr in trials}
    # The goals are stated for the geometric map only: the swapped map is a diagnostic, and
    # choosing a map by its score would be tuning (issue 30, item 2).
    goals = ({ds: {fmap: goal_checks({tr: runs[ds][tr]["scores"]["primary"][fmap][GOAL_FAMILY]
                                      for tr in trials}, tilts,
                                     pooled=pooled[ds][fmap][GOAL_FAMILY])
                   for fmap in args.finger_maps if fmap == RESULT_MAP} for ds in datasets}
             if GOAL_FAMILY in args.families else {})

    labels = {fam: get_family(fam).label for fam in args.families}
    ds0, tr0 = next(iter(datasets)), next(iter(trials))
    doc: dict[str, Any] = {
        "note": "The real C_target is a test set: no model, knob or selection saw it.",
        "command": shlex.join([Path(sys.argv[0]).name,
                               *(argv if argv is not None else sys.argv[1:])]),
        "seed": args.seed,
        "budget": vars(budget) if hasattr(budget, "__dict__") else str(budget),
        "quick": bool(args.quick), "families": list(args.families), "family_labels": labels,
        "finger_maps": list(args.finger_maps), "result_map": RESULT_MAP,
        "map_roles": {f: MAP_ROLES.get(f, f) for f in args.finger_maps},
        "datasets": {ds: {"path": str(path), "flag": DATASET_FLAGS[ds],
                          "n_demos": len(data.demos),
                          "settings_deg": sorted({float(d.roll_deg) for d in data.demos})}
                     for ds, (path, data) in datasets.items()},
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
    files = {"results": str(args.out / "results.json"), "table": str(args.out / "table.md")}
    if not args.no_figures:
        plotted = CHANNEL_NAMES.index(PLOTTED_ELECTRODE)
        # Back from the simulator's channel order to the trial's, to find RF6.
        inverse = np.argsort(channel_permutation(args.finger_maps[0]))
        for ds, tr in itertools.product(datasets, trials):
            curves: dict[str, Any] = {"real": {}, "pred": preds[ds][tr],
                                      "replay": replay_curves[ds][tr]}
            for prim in PRIMS:
                ct = cts[tr]["primary"][prim]
                r = rows[tr][prim]
                ds_real = pairs[tr][args.finger_maps[0]][prim].dS[:, inverse]
                curves["real"][prim] = {"s": ct.t[r] / ct.duration,
                                        "primary": targets[tr]["primary"][prim],
                                        "authors": targets[tr]["authors"][prim],
                                        "ds_plotted": ds_real[:, plotted]}
            files.update(plot_figures(args.out, doc, curves, ds, tr))
    doc["files"] = files
    doc["wall_time_s"] = time.perf_counter() - t_start
    table = format_tables(doc)
    (args.out / "table.md").write_text(table + "\n")
    atomic_write_json(args.out / "results.json", json.loads(json.dumps(doc, default=float)))
    print(table)
    print(f"wall time {doc['wall_time_s']:.1f} s; wrote", *files.values(), sep="\n  ")
    return 0


if __name__ == "__main__":
    sys.exit(main())
