"""Score simulation-trained feedback models on the authors' real trials.

Sim-to-real check: feedback models trained on the simulation, tested on real trials. Each
feedback-model family is trained on each simulated dataset given (--dataset, and
optionally --dataset-randomized: one collected with session randomisation, asm-envs
collect --randomize-sessions), with the model and budget that asm-envs benchmark uses
(feedback_models.final.fit_final_models: all demos, 85 % train, 15 % early stopping by
validation NMSE; simulated demos only). Each trained model then predicts the roll
coupling term of every real corrected demonstration given (--trial; default both shipped
trials: setting 2, +2.5 deg, and the hand-208 session at about +6.25 deg;
asm_envs.calibration.real_trial) from its real dS and phase (asm_envs.datasets.real_pairs).
Every (dataset, trial, family, primitive, finger map) is reported. The logic is
feedback_models.sim_to_real.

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
Datasets are labelled "default" (--dataset), "randomized" (--dataset-randomized) and
"wide" (--dataset-wide), trials by their file name without ".npz". The table is also
printed.

Examples
--------
  asm-envs sim-to-real --out runs/sim_to_real
  asm-envs sim-to-real --out runs/sim_to_real \
      --dataset-randomized runs/dataset_randomized/dataset.h5
  asm-envs sim-to-real --out /tmp/s2r --quick --families pmnn_100 ffnn
  asm-envs sim-to-real --out /tmp/s2r --trial my_trial.npz --trial-tilt 5.0
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from asm_envs.cli._command import command_line

#: What the help texts say of the defaults that live in feedback_models.sim_to_real
#: (``DEFAULT_DATASET``, ``DEFAULT_RANDOMIZED``, ``DEFAULT_WIDE``, ``WIDE_SETTINGS_DEG``),
#: the registered families and ``asm_envs.datasets.real_pairs.FINGER_MAPS``: this module
#: imports neither, so that ``--help`` stays fast (tests check that they agree).
HELP_DEFAULT_DATASET = "runs/dataset/dataset.h5"
HELP_DEFAULT_RANDOMIZED = "runs/dataset_sessions/dataset.h5"
HELP_DEFAULT_WIDE = "runs/dataset_wide/dataset.h5"
HELP_WIDE_SETTINGS = "-10 -7.5 -5 -2.5 2.5 5 7.5 10"
HELP_FAMILIES = "pmnn_100, pmnn_6, pmnn_0, ffnn, ffnn_phase, pca_rbf, ae_rbf"
HELP_FINGER_MAPS = "rf_first, lf_first"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``asm-envs sim-to-real``."""
    p = parser
    p.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help="output directory for results.json, table.md and the figures")
    p.add_argument("--dataset", type=Path, default=None, metavar="PATH",
                   help=f"simulated corrected dataset (default: {HELP_DEFAULT_DATASET}), "
                        "labelled 'default'; if it is missing it is collected with "
                        "asm-envs collect's defaults, unless --no-collect")
    p.add_argument("--dataset-randomized", type=Path, default=None, metavar="PATH",
                   help="second simulated dataset in the same format, collected with "
                        "session randomisation (asm-envs collect --randomize-sessions), "
                        "labelled 'randomized'; every family is trained on it too. Default: "
                        f"{HELP_DEFAULT_RANDOMIZED}, collected if missing (unless "
                        "--no-collect, which then skips it); a PATH given here is never "
                        "collected")
    p.add_argument("--no-randomized", action="store_true",
                   help="do not train on the session-randomised dataset")
    p.add_argument("--dataset-wide", type=Path, default=None, metavar="PATH",
                   help="a dataset whose settings span negative tilts too, labelled 'wide'; "
                        f"every family is trained on it too. Default: {HELP_DEFAULT_WIDE}, "
                        f"collected if missing at {HELP_WIDE_SETTINGS} deg (unless "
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
    p.add_argument("--families", nargs="+", default=None, metavar="ID",
                   help="families to train (default: all the registered families): "
                        + HELP_FAMILIES)
    p.add_argument("--finger-maps", nargs="+", default=None, metavar="MAP",
                   help="finger maps to report (default: both): " + HELP_FINGER_MAPS)
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the shuffles and the models (default: 0)")
    p.add_argument("--quick", action="store_true",
                   help="the benchmark's --quick budget (max 600 steps): a smoke run")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bars")


def needed_extras(args: argparse.Namespace) -> tuple[str, ...]:
    """torch always; matplotlib unless ``--no-figures``."""
    return ("models",) if args.no_figures else ("models", "viz")


def _check_choices(parser: argparse.ArgumentParser, flag: str, values: list[str],
                   choices: list[str]) -> None:
    """argparse's invalid-choice error for a choice list known only at run time."""
    for v in values:
        if v not in choices:
            parser.error(f"argument {flag}: invalid choice: {v!r} (choose from "
                         + ", ".join(repr(c) for c in choices) + ")")


def check_args(args: argparse.Namespace, parser: argparse.ArgumentParser) -> None:
    """Fill the defaults that need the libraries and validate, as a usage error (exit 2).

    Sets ``args.dataset``, ``args.families`` and ``args.finger_maps`` when not given,
    ``args.trial`` (default: both shipped trials) and ``args.trials`` (a list of
    :class:`feedback_models.sim_to_real.TrialSpec`).
    """
    from asm_envs.datasets.real_pairs import FINGER_MAPS
    from feedback_models.registry import family_ids
    from feedback_models.sim_to_real import DEFAULT_DATASET, default_trials, resolve_trials

    if args.families is None:
        args.families = list(family_ids())
    _check_choices(parser, "--families", args.families, list(family_ids()))
    if args.finger_maps is None:
        args.finger_maps = list(FINGER_MAPS)
    _check_choices(parser, "--finger-maps", args.finger_maps, list(FINGER_MAPS))
    if args.dataset is None:
        args.dataset = DEFAULT_DATASET
    if args.seed < 0:
        parser.error(f"--seed={args.seed} must be >= 0")
    if args.trial is None:
        args.trial = default_trials()
    try:
        args.trials = resolve_trials(args.trial, args.trial_tilt)
    except ValueError as exc:
        parser.error(str(exc))
    if args.dataset_randomized is not None:
        same = (args.dataset_randomized.exists() and args.dataset.exists()
                and os.path.samefile(args.dataset_randomized, args.dataset))
        if same or args.dataset_randomized.resolve() == args.dataset.resolve():
            parser.error(f"--dataset-randomized {str(args.dataset_randomized)!r} is the same "
                         "file as --dataset; give the dataset collected with "
                         "--randomize-sessions")


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Validate, then run the check with ``--out`` locked (one writer at a time)."""
    command = command_line(parser, args)
    check_args(args, parser)
    from asm_envs.output_lock import run_locked

    return run_locked(args.out, lambda: _run(args, command))


def _run(args: argparse.Namespace, command: str) -> int:
    """Load the inputs (a missing or bad one: ``error: ...``, exit 2), run, print."""
    t_start = time.perf_counter()
    from feedback_models.sim_to_real import format_tables, load_inputs, run_sim_to_real

    try:
        inputs = load_inputs(args.trials, dataset=args.dataset,
                             randomized=args.dataset_randomized,
                             no_randomized=args.no_randomized, wide=args.dataset_wide,
                             no_wide=args.no_wide, collect=not args.no_collect,
                             progress=not args.no_progress)
    except (FileNotFoundError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    doc = run_sim_to_real(args.out, inputs, families=args.families,
                          finger_maps=args.finger_maps, seed=args.seed, quick=args.quick,
                          figures=not args.no_figures, progress=not args.no_progress,
                          command=command, t_start=t_start)
    print(format_tables(doc))
    print(f"wall time {doc['wall_time_s']:.1f} s; wrote", *doc["files"].values(), sep="\n  ")
    return 0
