"""Collect the corrected demonstrations (dS, p, u, C_target) of the paper's step 3.

At each tilted setting the robot executes the skill's nominal plan with z force control
(1 N) and roll torque control (0 N m) on, while the scripted teacher corrects the roll;
every demo yields the sensor-trace deviation dS and the target coupling term C_target per
primitive, sampled at 100 Hz. Each finished demo is written atomically to OUT/parts/, so
an interrupted run resumes where it stopped when rerun with the same arguments; the merged
file is OUT/dataset.h5 (load it with ``asm_envs.datasets.load_dataset``).

Demos are collected one per job through asm_envs.parallel.run_jobs on --backend: serial
(this process), process (--workers spawned processes, the default) or ray (Ray tasks on a
local instance of --workers CPUs, or on the cluster at --ray-address). The dataset is the
same bit for bit on every backend. A demo that fails is reported with its arguments and
traceback while the others finish (exit status 1; rerun to retry only the failed ones).

Examples
--------
  asm-envs collect                       # 4 settings x 15 demos
  asm-envs collect --report              # plus the data card (PNG + JSON)
  asm-envs collect --nominal --out runs/nominal   # 15 nominal 0 deg demos
  asm-envs collect --backend ray --ray-address auto --workers 16
  asm-envs collect --randomize-sessions --out runs/dataset_sessions --report

With --randomize-sessions every demo runs in its own session (asm_envs.sim.session: the
electrodes' gains and resting values, the fingers' sensitivity, the grip force and the
tool's place in the grasp, drawn around the default simulator from (seed, setting, trial)
alone, so the dataset does not depend on the backend or the worker count); the dataset's
metadata records the ranges and every demo's draw, and --report adds their effect. Each
corrected demo's dS is taken against its own session's S_expected (the skill's plan
unrolled --session-expected-unrolls times at 0 deg in the session, about 0.5 s each; the
metadata records dS_reference "session"), as each real trial's is against its session's.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from asm_envs.constants import TILT_LIMIT_DEG
from asm_envs.parallel.cli import add_backend_arguments, check_backend_arguments


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``asm-envs collect``."""
    p = parser
    p.add_argument("--settings-deg", type=float, nargs="+", default=None, metavar="DEG",
                   help="board roll of each setting [deg] (default: 2.5 5 7.5 10; with "
                        "--nominal: 0)")
    p.add_argument("--demos-per-setting", type=int, default=15, metavar="K",
                   help="demos per setting, the K of leave-one-demo-out (default: 15)")
    p.add_argument("--seed", type=int, default=0, help="master seed (default: 0)")
    p.add_argument("--skill", type=Path, default=None, metavar="PATH",
                   help="skill file (default: the skill shipped with asm_envs)")
    p.add_argument("--out", type=Path, default=Path("runs/dataset"), metavar="DIR",
                   help="output directory (default: runs/dataset)")
    p.add_argument("--nominal", action="store_true",
                   help="collect the teacher's nominal demos (for fitting a skill) instead")
    p.add_argument("--minari", metavar="NAME", default=None,
                   help="also export the corrected demos as a Minari dataset NAME")
    p.add_argument("--report", action="store_true",
                   help="print per-setting statistics and the real-vs-simulated tactile "
                        "calibration table, and save the data-card plots")
    p.add_argument("--randomize-sessions", action="store_true",
                   help="run each demo in its own session (sensor gains and resting values, "
                        "finger sensitivity, grip force, blade offset; the default ranges "
                        "of asm_envs.sim.SessionRandomization)")
    # default None: collect_dataset's (3, asm_envs.demos.skill_build.DEFAULT_SESSION_UNROLLS),
    # without importing the simulator before the arguments are checked
    p.add_argument("--session-expected-unrolls", type=int, default=None, metavar="N",
                   help="with --randomize-sessions, unrolls of each demo's session's own "
                        "S_expected (>= 1; default 3, about 0.5 s each per demo)")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    add_backend_arguments(p, workers_help="demos collected at once")


def needed_extras(args: argparse.Namespace) -> tuple[str, ...]:
    """``data`` (Minari) with --minari; nothing otherwise."""
    return ("data",) if args.minari else ()


def check_arguments(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """``parser.error`` (exit status 2) for bad values, before anything heavy is imported."""
    check_backend_arguments(parser, args)
    if args.demos_per_setting < 1:
        parser.error(f"--demos-per-setting={args.demos_per_setting} must be >= 1")
    if args.session_expected_unrolls is not None and args.session_expected_unrolls < 1:
        parser.error(f"--session-expected-unrolls={args.session_expected_unrolls} must be >= 1")
    bad = [s for s in args.settings_deg or () if not -TILT_LIMIT_DEG <= s <= TILT_LIMIT_DEG]
    if bad:
        parser.error(f"--settings-deg {bad} outside the tilt stage's range "
                     f"[{-TILT_LIMIT_DEG:g}, {TILT_LIMIT_DEG:g}] deg")
    if args.nominal and (args.minari or args.report):
        parser.error("--minari and --report need a corrected dataset; drop --nominal")
    if args.skill is not None and not args.skill.exists():
        parser.error(f"--skill {args.skill}: no such file")


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Check the options, then collect (and report, export) the dataset."""
    check_arguments(parser, args)
    from asm_envs.datasets.collect_step import collect_step
    from asm_envs.errors import AsmEnvsError
    from asm_envs.parallel import JobsFailedError

    try:
        collect_step(
            args.out,
            settings_deg=args.settings_deg,
            demos_per_setting=args.demos_per_setting,
            seed=args.seed,
            nominal=args.nominal,
            skill_path=args.skill,
            report=args.report,
            minari=args.minari,
            randomize_sessions=args.randomize_sessions,
            session_expected_unrolls=args.session_expected_unrolls,
            backend=args.backend,
            workers=args.workers,
            ray_address=args.ray_address,
            progress=not args.no_progress,
            echo=print,
        )
    except JobsFailedError as exc:  # some demos failed; the others are stored
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except (AsmEnvsError, ValueError) as exc:  # locked, foreign parts, bad arguments
        # status 2, as run_locked gives a locked output directory
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0
