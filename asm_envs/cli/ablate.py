"""Ablate the mechanisms behind the simulated tactile pattern at both tilt signs.

On the robot one lateral electrode, RF6, rises and carries most of the deviation, at
positive tilts and, on the authors' other trials, at negative ones too: the tilt's sign
sits in the smaller channels. This asks which physical mechanisms of the simulation
produce that pattern (issues 21 and 30): it runs the scene with all candidate mechanisms
on (the ``base`` row), then with each switched off in turn, at both tilt signs, and
measures the electrode pattern against both real trials (asm_envs.calibration.pattern).

Geometry (--geometry). ``robot`` (default, issue 30): the paper robot's own grasp,
pinching across the stroke with the hand tilted forward (docs/robot_grasp.md), matched
fingers, the edge friction at 0.3 (steel on a glossy board under dry-erase ink, within
the lubricated-to-dry glass-on-metal range 0.2-0.7), the teacher pressing on the hand
(--push-lever, 0.04 m), the contact loads averaged over each tactile period, and the
electrode model's defaults (issue 30's calibration): the -v2 simulator. ``v1``: the -v1
scene and its calibration (scene.V1_GRASP, tactile.V1_TACTILE, a pure-torque teacher,
instant loads), with issue 21's rows. Rows of the robot geometry (each
switches one thing off, or swaps an assumption for its alternative):

* ``no_press``: the teacher's push is a pure torque about y instead of a press on one
  side of the hand (DemonstratorConfig.push_lever = 0); with the press the z force loop
  lets the board carry it, whichever way the board tilts;
* ``no_protocol``: the nominal unrolls that define S_expected run the roll-torque loop
  too, as the corrected demos do (on the robot only the corrected demos ran it);
* ``linear_skin``: a film whose largest rise equals its deepest fall (divider_ratio 1),
  so compression moves an electrode no more than release does;
* ``no_shear``, ``no_torsion``: the electrode model's shear and torsion drives off;
* ``vertical_blade``: the blade leaves the adapter straight down, to meet the board
  square, instead of along the approach axis (an assumption's alternative);
* ``mirrored_mounting``: the lateral electrodes mirrored (TactileConfig.mounting), the
  mounting the finger's geometry does not give (a diagnostic, never a result);
* ``pinch_y``: the -v1 grasp, pinching along the stroke with the fingers straight down,
  with the robot row's other knobs;
* ``issue21``: the whole -v1 calibration (its scene, sensor and pure-torque teacher).

The edge meeting the board at a corner is not a row: no switch removes it without
changing the task (the teacher would have to know the tilt before contact).

Per row: a small skill (--demos nominal demos, as many unrolls) under that row gives
S_expected; --trials corrected demos at each tilt of --tilts give dS. Reported per tilt
and primitive: RF6's mean and whether it rises, the strongest electrode, RF6's power
share, the RMS of dS, the cosine of the mean-dS pattern with the real trial at that tilt
(at a negative tilt: with the real trial at the same magnitude, labelled so; over the
trial's sound channels only, so the hand-208 trial's duplicated LF channels count for
nothing), and the channels that carry the tilt's sign (the largest odd part between a
tilt and its negative). The tilt reaches the sensor only through contact physics: no row
reads it.

This is a diagnosis, not a calibration: nothing is fitted here.

Outputs in --out: results.json, table.md (also printed) and ablation.png.

Examples:
  asm-envs ablate --out runs/ablation
  asm-envs ablate --out /tmp/abl --rows base --trials 1 --demos 2
  asm-envs ablate --geometry v1 --out runs/ablation_v1
"""

from __future__ import annotations

import argparse
import shlex
from pathlib import Path

#: The row ids per geometry, as :data:`asm_envs.studies.ablation_rows.ROWS_BY_GEOMETRY`
#: orders them (a test holds the two equal): ``--help`` lists them without importing the
#: studies.
ROW_IDS: dict[str, tuple[str, ...]] = {
    "robot": ("base", "no_press", "no_protocol", "linear_skin", "no_shear", "no_torsion",
              "vertical_blade", "mirrored_mounting", "pinch_y", "issue21"),
    "v1": ("base", "no_asymmetry", "no_low_friction", "equal_fingers", "no_shear",
           "no_torsion", "no_protocol", "issue10"),
}
#: Every row id of either geometry (the choices of --rows).
ALL_ROWS: tuple[str, ...] = tuple(dict.fromkeys(r for rows in ROW_IDS.values() for r in rows))
#: Default tilts [deg]: both real trials' and two negative ones
#: (:data:`asm_envs.studies.ablation_rows.DEFAULT_TILTS`).
DEFAULT_TILTS = (2.5, 6.25, -2.5, -5.0)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``asm-envs ablate``."""
    parser.add_argument("--out", type=Path, default=Path("runs/ablation"),
                        help="output directory (default runs/ablation)")
    parser.add_argument("--geometry", choices=list(ROW_IDS), default="robot",
                        help="the grasp of the base row (default robot: the paper robot's)")
    parser.add_argument("--rows", nargs="+", default=None, choices=list(ALL_ROWS),
                        metavar="ROW",
                        help="rows to run (default: all of the geometry's; robot: "
                             f"{', '.join(ROW_IDS['robot'])}; v1: "
                             f"{', '.join(ROW_IDS['v1'])})")
    parser.add_argument("--tilts", nargs="+", type=float, default=list(DEFAULT_TILTS),
                        metavar="DEG", help="board rolls of the corrected demos [deg] (default "
                                            f"{' '.join(f'{t:g}' for t in DEFAULT_TILTS)})")
    # default None: asm_envs.sim.knob_ranges.ROBOT_PUSH_LEVER, without importing the
    # simulator before the options are checked
    parser.add_argument("--push-lever", type=float, default=None,
                        help="lever of the teacher's press in the robot rows [m] (default "
                             "0.04, knob_ranges.ROBOT_PUSH_LEVER; within 0.025-0.075, "
                             "knob_ranges.DEMO_KNOB_RANGES['push_lever'])")
    parser.add_argument("--offset-mm", type=float, default=None,
                        help="blade offset along the pinch axis of the base row [mm] "
                             "(negative: toward finger 0 = RF; within +-6; default: the "
                             "geometry's)")
    parser.add_argument("--edge-friction", type=float, default=None,
                        help="edge-board friction of the base row (default: the geometry's)")
    parser.add_argument("--set", action="append", default=[], metavar="GROUP.FIELD=VALUE",
                        help="override a numeric knob in every row, e.g. "
                             "tactile.normal_gain=120 or scene.grip_force=4 (GROUP: scene or "
                             "tactile; repeatable)")
    parser.add_argument("--demos", type=int, default=3,
                        help="nominal demos (and unrolls) of each variant's skill (default 3)")
    parser.add_argument("--trials", type=int, default=2,
                        help="corrected demos per tilt and variant (default 2)")
    parser.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    parser.add_argument("--no-figures", action="store_true", help="write no PNG")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def _overrides(args: argparse.Namespace, parser: argparse.ArgumentParser
               ) -> dict[tuple[str, str], float]:
    """``--set GROUP.FIELD=VALUE`` items -> ``{(group, field): value}``."""
    overrides: dict[tuple[str, str], float] = {}
    for item in args.set:
        key, _, value = item.partition("=")
        group, _, field = key.partition(".")
        try:
            overrides[(group, field)] = float(value)
        except ValueError:
            parser.error(f"--set {item!r} is out of range; allowed: GROUP.FIELD=NUMBER")
        if group not in ("scene", "tactile") or not field:
            parser.error(f"--set {item!r} is out of range; allowed: scene.FIELD or "
                         "tactile.FIELD")
    return overrides


def command_line(args: argparse.Namespace) -> str:
    """The ``asm-envs ablate`` command that repeats this run, every option spelled out."""
    words = ["asm-envs", "ablate", "--out", str(args.out), "--geometry", args.geometry,
             "--rows", *args.rows, "--tilts", *(f"{t:g}" for t in args.tilts),
             "--push-lever", f"{args.push_lever:g}"]
    if args.offset_mm is not None:
        words += ["--offset-mm", f"{args.offset_mm:g}"]
    if args.edge_friction is not None:
        words += ["--edge-friction", f"{args.edge_friction:g}"]
    for item in args.set:
        words += ["--set", item]
    words += ["--demos", str(args.demos), "--trials", str(args.trials), "--seed",
              str(args.seed)]
    words += ["--no-figures"] * args.no_figures + ["--no-progress"] * args.no_progress
    return shlex.join(words)


def needed_extras(args: argparse.Namespace) -> tuple[str, ...]:
    """The figure needs matplotlib (the viz extra); --no-figures needs nothing more."""
    return () if args.no_figures else ("viz",)


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Check the options, then run the rows and write the outputs (0; 2 for a locked
    --out)."""
    if args.rows is None:
        args.rows = list(ROW_IDS[args.geometry])
    wrong = [r for r in args.rows if r not in ROW_IDS[args.geometry]]
    if wrong:
        parser.error(f"--rows {' '.join(wrong)} is out of range; allowed for --geometry "
                     f"{args.geometry}: {', '.join(ROW_IDS[args.geometry])}")
    if args.offset_mm is not None and not -6.0 <= args.offset_mm <= 6.0:
        parser.error(f"--offset-mm={args.offset_mm} is out of range; allowed: [-6, 6] (the "
                     "adapter)")
    if args.edge_friction is not None and not 0.0 <= args.edge_friction <= 10.0:
        parser.error(f"--edge-friction={args.edge_friction} is out of range; allowed: "
                     "[0, 10]")
    from asm_envs.sim.knob_ranges import DEMO_KNOB_RANGES, ROBOT_PUSH_LEVER

    if args.push_lever is None:
        args.push_lever = ROBOT_PUSH_LEVER
    lever = DEMO_KNOB_RANGES["push_lever"]
    if not lever.contains(args.push_lever):
        parser.error(f"--push-lever={args.push_lever} is out of range; allowed: "
                     f"[{lever.low:g}, {lever.high:g}] m")
    if any(not -20.0 <= t <= 20.0 for t in args.tilts):
        parser.error(f"--tilts {args.tilts} is out of range; allowed: each in [-20, 20] deg")
    for name in ("demos", "trials"):
        if getattr(args, name) < 1:
            parser.error(f"--{name}={getattr(args, name)} is out of range; allowed: >= 1")
    overrides = _overrides(args, parser)
    from asm_envs.studies.ablate import run_ablation
    from asm_envs.studies.ablation_variant import AblationOptions

    opts = AblationOptions(geometry=args.geometry, rows=tuple(args.rows),
                           tilts=tuple(args.tilts), push_lever=args.push_lever,
                           offset_mm=args.offset_mm, edge_friction=args.edge_friction,
                           overrides=overrides, demos=args.demos, trials=args.trials,
                           seed=args.seed)
    return run_ablation(args.out, opts, figures=not args.no_figures,
                        progress=not args.no_progress, command=command_line(args))
