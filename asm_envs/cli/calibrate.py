"""Compare the simulated touch with the authors' real robot trials: tables, figure.

The real trial (Sutanto et al., ICRA 2018; setting 2, board roll +2.5 deg, one corrected
demo, shipped with asm_envs) and the simulated corrected demos at 2.5 deg of a dataset go
through the same statistics (asm_envs.calibration.tactile_stats): RMS of dS, power share of
the 6 strongest electrodes, first-component share and PCA dimensions for 99 % (one demo;
pooled: the real trial's one demo vs every demo of the dataset, the PCA the PCA+RBF family
sees), white noise, strongest electrodes, primitive-1 loading, and the roll coupling
term's std (real: the authors' published var_ground_truth values; simulated: every demo
of the dataset). Simulated channels are named with the calibration's finger mapping
(simulated finger 0 = real RF, finger 1 = real LF).

Then the pattern rows (asm_envs.calibration.pattern; the targets of issue 21, item 3), for
each real trial (--trial, repeatable; default both shipped trials: setting 2 at +2.5 deg
and the second session's hand-208 trial at about +6.25 deg) against the simulated demos at
that trial's tilt, taken from --dataset or else from the first --sim-dataset that holds the
tilt (none holding it: the rows say "no simulated demos at this tilt"; nothing is
interpolated): the cosine of the per-electrode mean-dS pattern with the real trial (the
real column: the cosine between the real trials), the strongest electrode by |mean dS|
and its sign, RF6's share of the dS power, RF6 against its mirror image LF16, the top
electrode's share of fluctuation above 1 Hz, the RMS of dS (banded at 0.5-2x the real
trial's away from 2.5 deg, where issue 10's bands hold) and the largest pinned fraction
over channels (primitives 2-3 within 2 % of the film law's saturation, read from the
dataset's recorded TactileConfig). The pinned fraction is also listed for every setting of
every dataset (the target holds at any tilt).

The calibration bands (asm_envs.calibration.tactile_stats.BANDS) and the pattern targets
(asm_envs.calibration.pattern.PATTERN_TARGETS) apply to the simulated values; they are
reported, not enforced: the exit status is 0 whenever the comparison ran, unless --strict
(then 1 if any band of the first table is missed) or --strict-pattern (1 if any pattern
target is missed). A missing or unreadable dataset or trial exits 2.

Outputs in --out: results.json (real, simulated, rows, all_inside; pattern,
pattern_all_inside) and calibration.png (top: dS of the strongest electrodes over
primitives 2-3, real trial vs the first simulated 2.5 deg demo; middle: cumulative PCA
variance vs components per primitive 2 and 3, real vs pooled simulated and one simulated
demo; then one row per real trial: the 38-electrode mean-dS pattern of primitives 2 and 3,
real vs simulated at its tilt, as bars labelled by channel name). The tables are also
printed.

Settings the pattern rows need and no given dataset holds (--pattern-settings: by default
the second real trial's 6.25 deg, and the negative tilts -2.5, -5 and -10 deg of the
pinning target and of RF6 rising at negative tilts, issue 30) are collected with the
default skill, --pattern-demos corrected demos each (seed 0), into OUT/pattern_demos/ and
searched after the --sim-dataset files; --no-collect skips that (their rows then say "no
simulated demos at this tilt").

Examples:
  asm-envs collect                                   # the dataset, if not there yet
  asm-envs calibrate --out runs/calibration
  asm-envs calibrate --out /tmp/cal --no-collect
  asm-envs calibrate --out /tmp/cal --dataset /tmp/tiny/dataset.h5 --strict
  asm-envs collect --settings-deg 6.25 --out runs/dataset_6p25
  asm-envs calibrate --out runs/calibration --sim-dataset runs/dataset_6p25/dataset.h5
  asm-envs calibrate --out /tmp/cal --trial my_trial.npz@3.75
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``asm-envs calibrate``."""
    parser.add_argument("--out", type=Path, required=True, metavar="DIR",
                        help="output directory for results.json and calibration.png")
    parser.add_argument("--dataset", type=Path, default=None, metavar="PATH",
                        help="simulated corrected dataset (default: runs/dataset/dataset.h5); "
                             "make it with asm-envs collect")
    parser.add_argument("--strict", action="store_true",
                        help="exit 1 if any simulated statistic is outside its calibration "
                             "band")
    parser.add_argument("--trial", action="append", default=None, metavar="PATH[@DEG]",
                        help="real trial for the pattern rows (repeatable; default: both "
                             "shipped trials). A shipped trial (recognised by its SHA-256, "
                             "wherever it lies) knows its tilt; any other file needs it as "
                             "PATH@DEG")
    parser.add_argument("--sim-dataset", action="append", default=[], type=Path,
                        metavar="PATH",
                        help="further simulated dataset(s), searched in order for demos at a "
                             "trial's tilt that --dataset does not hold (e.g. one collected "
                             "with asm-envs collect --settings-deg 6.25)")
    parser.add_argument("--pattern-settings", type=float, nargs="*",
                        default=[6.25, -2.5, -5.0, -10.0], metavar="DEG",
                        help="board rolls [deg] the pattern and pinning rows need; those no "
                             "dataset holds are collected into OUT/pattern_demos (default: "
                             "6.25 -2.5 -5 -10)")
    parser.add_argument("--pattern-demos", type=int, default=5, metavar="N",
                        help="corrected demos per collected pattern setting (default: 5)")
    parser.add_argument("--no-collect", action="store_true",
                        help="collect nothing: settings no dataset holds get no simulated "
                             "rows")
    parser.add_argument("--strict-pattern", action="store_true",
                        help="exit 1 if any simulated pattern value misses its target (a "
                             "trial without simulated demos at its tilt counts as missed)")


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Check the options, then run the comparison (0; 1 for a missed band or target under
    --strict or --strict-pattern; 2 for a missing input or a locked --out)."""
    if args.pattern_demos < 1:
        parser.error(f"--pattern-demos={args.pattern_demos} is out of range; allowed: >= 1")
    bad = [v for v in args.pattern_settings if not -20.0 <= v <= 20.0]
    if bad:
        parser.error(f"--pattern-settings {bad} is out of range; allowed: -20 .. 20 deg")
    from asm_envs.studies.calibrate import run_calibration

    return run_calibration(args.out, args.dataset, strict=args.strict, trial=args.trial,
                           sim_dataset=args.sim_dataset,
                           pattern_settings=args.pattern_settings,
                           pattern_demos=args.pattern_demos, collect=not args.no_collect,
                           strict_pattern=args.strict_pattern)
