"""Fit the tactile model's knobs to the real trials' statistics (CMA-ES).

This is calibration against a measurement: the distance is between the statistics table of
the authors' real corrected demonstration (+2.5 deg) and that of simulated corrected demos
at 2.5 deg (pooled PCA over the dataset's settings), plus, with --objective stats+pattern
(the default), how far the simulated electrode pattern misses the targets of issue 21
(asm_envs.calibration.pattern.PATTERN_TARGETS) against BOTH real trials (+2.5 deg and
about +6.25 deg): the cosine of the mean-dS pattern, RF6 strongest and rising with its
power share, RF6 against LF16, the fluctuation share, the RMS at 6.25 deg, and no
electrode pinned at its saturation at any recorded tilt within +-10 deg. The film law's
largest rise must also exceed the largest rise above rest that a real electrode shows (a
measured lower bound on the sensor's range). No result of any learner enters it.

The physics of the recording is the default SimConfig's, with --set scene.FIELD=VALUE
overrides (e.g. the grasp: scene.blade_offset); those are not fitted here.

The physics is run once: every tactile sample of the simulated episodes logs the contact
loads it came from (pad normal forces, fingertip forces and torques,
ScrapingSim.contact_log). Each candidate electrode model is then evaluated offline on
those loads, with its own noise, drift and filter, which makes one evaluation take about a
second. S_expected is the mean trace of the nominal unrolls (the pipeline fits a DMP to
that mean; the difference is below the noise).

The fitted knobs are printed and written to OUT/fit.json; copy them into
asm_envs.sim.tactile.TactileConfig to adopt them (the defaults there record the fit).

Examples:
  asm-envs fit-tactile --out runs/fit_tactile
  asm-envs fit-tactile --out runs/fit_tactile --iterations 300 --demos 8
  asm-envs fit-tactile --out /tmp/fit --objective stats --iterations 20
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``asm-envs fit-tactile``."""
    parser.add_argument("--out", type=Path, default=Path("runs/fit_tactile"),
                        help="output directory (default: runs/fit_tactile)")
    parser.add_argument("--demos", type=int, default=6,
                        help="corrected demos per setting in the recording (default: 6)")
    parser.add_argument("--unrolls", type=int, default=8,
                        help="nominal unrolls for S_expected (default: 8)")
    parser.add_argument("--iterations", type=int, default=200,
                        help="CMA-ES generations or Nelder-Mead iterations (default: 200)")
    parser.add_argument("--seed", type=int, default=0, help="master seed (default: 0)")
    parser.add_argument("--method", choices=("cma", "nelder-mead"), default="cma",
                        help="optimiser: CMA-ES (global, the cma package) or Nelder-Mead from "
                             "the current defaults (local); default: cma")
    parser.add_argument("--popsize", type=int, default=10,
                        help="CMA-ES population (default: 10)")
    parser.add_argument("--objective", choices=("stats", "stats+pattern"),
                        default="stats+pattern",
                        help="what the fit matches: issue 10's sign-blind statistics of the "
                             "first real trial only, or also issue 21's pattern targets on "
                             "both real trials (default: stats+pattern)")
    parser.add_argument("--pattern-weight", type=float, default=1.0,
                        help="weight of the pattern penalty against the statistics distance "
                             "(default: 1)")
    parser.add_argument("--start", type=Path, default=None, metavar="FIT_JSON",
                        help="start from the knobs of an earlier fit.json instead of the "
                             "TactileConfig defaults (a longer search in steps)")
    parser.add_argument("--sigma", type=float, default=0.2,
                        help="CMA-ES initial step in the unit box of the knobs (default: 0.2)")
    parser.add_argument("--geometry", choices=("robot", "v1"), default="robot",
                        help="the grasp of the recording: the paper robot's (default; "
                             "docs/robot_grasp.md) or the -v1 scene's")
    parser.add_argument("--blade", choices=("approach", "vertical"), default="approach",
                        help="with --geometry robot: the blade along the approach axis "
                             "(default, the stated assumption) or straight down (its "
                             "ablation)")
    parser.add_argument("--tactile-average", action=argparse.BooleanOptionalAction,
                        default=True,
                        help="record the contact loads averaged over each tactile period "
                             "(SimConfig.tactile_average, the default since -v2), or with "
                             "--no-tactile-average at the sample's instant (the -v1 sensor)")
    # default None: DemonstratorConfig().push_lever, without importing the simulator
    # before the options are checked
    parser.add_argument("--push-lever", type=float, default=None,
                        help="lever of the teacher's press on the hand [m] with --geometry "
                             "robot: 0 for a pure torque (the default teacher's, "
                             "DemonstratorConfig.push_lever = 0), else within 0.025-0.075 "
                             "(knob_ranges.DEMO_KNOB_RANGES['push_lever']: the Barrett "
                             "hand's spreading fingers turn about axes 0.025 m from the "
                             "palm's centre and reach 0.05 m further out with their first "
                             "link; the candidate mechanism of the ablation, "
                             "knob_ranges.ROBOT_PUSH_LEVER = 0.04)")
    parser.add_argument("--set", action="append", default=[], metavar="scene.FIELD=VALUE",
                        help="override a numeric SceneConfig field for the recording, e.g. "
                             "scene.blade_offset=-0.005 (repeatable; not fitted)")


def needed_extras(args: argparse.Namespace) -> tuple[str, ...]:
    """CMA-ES needs the cma package (the calibration extra); Nelder-Mead is scipy's."""
    return ("calibration",) if args.method == "cma" else ()


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Check the options, fit, print the report."""
    import dataclasses

    from asm_envs.demos.demonstrator import DemonstratorConfig
    from asm_envs.errors import ConfigError
    from asm_envs.sim.knob_ranges import DEMO_KNOB_RANGES
    from asm_envs.sim.scene import SceneConfig
    from asm_envs.studies.fit_tactile import fit_tactile, format_fit_report
    from asm_envs.studies.tactile_knobs import fit_base, read_start_config

    scene_overrides: dict[str, float] = {}
    for item in args.set:
        key, _, value = item.partition("=")
        group, _, field = key.partition(".")
        try:
            scene_overrides[field] = float(value)
        except ValueError:
            parser.error(f"--set {item!r}: VALUE must be a number")
        if group != "scene" or field not in {f.name for f in dataclasses.fields(SceneConfig)}:
            parser.error(f"--set {item!r}: allowed: scene.FIELD=NUMBER with FIELD a "
                         "SceneConfig field")
    if args.push_lever is None:
        args.push_lever = DemonstratorConfig().push_lever
    lever = DEMO_KNOB_RANGES["push_lever"]
    if args.push_lever != 0.0 and not lever.contains(args.push_lever):
        parser.error(f"--push-lever={args.push_lever} is out of range; allowed: 0 or "
                     f"[{lever.low:g}, {lever.high:g}] m")
    if not args.pattern_weight >= 0.0 or not math.isfinite(args.pattern_weight):
        parser.error(f"--pattern-weight={args.pattern_weight} must be a finite number >= 0")
    if not 0.0 < args.sigma <= 1.0:
        parser.error(f"--sigma={args.sigma} must be in (0, 1]")
    for name in ("demos", "unrolls", "iterations", "popsize"):
        if getattr(args, name) < 1:
            parser.error(f"--{name} must be >= 1, got {getattr(args, name)}")
    if args.start is not None:  # before the recording, not after it
        try:
            read_start_config(args.start, fit_base())
        except ConfigError as exc:
            parser.error(f"--start {exc}")
    result = fit_tactile(args.out, demos=args.demos, unrolls=args.unrolls,
                         iterations=args.iterations, seed=args.seed, method=args.method,
                         popsize=args.popsize, objective=args.objective,
                         pattern_weight=args.pattern_weight, start=args.start,
                         sigma=args.sigma, geometry=args.geometry, blade=args.blade,
                         tactile_average=args.tactile_average, push_lever=args.push_lever,
                         scene_overrides=scene_overrides)
    print(format_fit_report(result, args.out / "fit.json"))
    return 0
