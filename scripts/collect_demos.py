#!/usr/bin/env python
"""Collect the corrected-demonstration dataset (dS, p, u, C_target) of the paper's step 3.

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
  python scripts/collect_demos.py                       # 4 settings x 15 demos
  python scripts/collect_demos.py --report              # plus the data card (PNG + JSON)
  python scripts/collect_demos.py --nominal --out runs/nominal   # 15 nominal 0 deg demos
  python scripts/collect_demos.py --backend ray --ray-address auto --workers 16
  python scripts/collect_demos.py --randomize-sessions --out runs/dataset_sessions --report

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
import time
from pathlib import Path


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        epilog=__doc__.split("\n\n", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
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
    from asm_envs.parallel import add_backend_arguments, check_backend_arguments

    add_backend_arguments(p, workers_help="demos collected at once")
    args = p.parse_args(argv)
    check_backend_arguments(p, args)
    if args.demos_per_setting < 1:
        p.error(f"--demos-per-setting={args.demos_per_setting} must be >= 1")
    if args.session_expected_unrolls is not None and args.session_expected_unrolls < 1:
        p.error(f"--session-expected-unrolls={args.session_expected_unrolls} must be >= 1")
    if args.settings_deg is None:
        args.settings_deg = [0.0] if args.nominal else [2.5, 5.0, 7.5, 10.0]
    bad = [s for s in args.settings_deg if not -20.0 <= s <= 20.0]
    if bad:
        p.error(f"--settings-deg {bad} outside the tilt stage's range [-20, 20] deg")
    if args.nominal and (args.minari or args.report):
        p.error("--minari and --report need a corrected dataset; drop --nominal")
    if args.skill is not None and not args.skill.exists():
        p.error(f"--skill {args.skill}: no such file")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    from asm_envs.atomic import atomic_write_json
    from asm_envs.datasets.collection import collect_dataset
    from asm_envs.errors import AsmEnvsError
    from asm_envs.parallel import JobsFailedError

    skill = None
    if not args.nominal:
        from asm_envs.skills import SkillMemory, load_default_skill

        skill = SkillMemory.load(args.skill) if args.skill else load_default_skill()
    t0 = time.perf_counter()
    try:
        path = collect_dataset(
            args.out,
            settings_deg=args.settings_deg,
            demos_per_setting=args.demos_per_setting,
            seed=args.seed,
            mode="nominal" if args.nominal else "corrected",
            skill=skill,
            progress=not args.no_progress,
            backend=args.backend,
            workers=args.workers,
            ray_address=args.ray_address,
            randomize_sessions=args.randomize_sessions,
            **({} if args.session_expected_unrolls is None
               else {"session_expected_unrolls": args.session_expected_unrolls}),
        )
    except JobsFailedError as exc:  # some demos failed; the others are stored
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except (AsmEnvsError, ValueError) as exc:  # locked, foreign parts, bad arguments
        print(f"error: {exc}", file=sys.stderr)
        return 2
    wall = time.perf_counter() - t0
    n = len(args.settings_deg) * args.demos_per_setting
    print(f"wrote {path} ({n} demos) in {wall:.1f} s")
    summary: dict[str, object] = {"dataset": str(path), "demos": n, "wall_time_s": wall,
                                  "settings_deg": args.settings_deg, "seed": args.seed,
                                  "backend": args.backend, "workers": args.workers}
    if args.randomize_sessions:
        summary["randomize_sessions"] = True
    if args.report:
        from asm_envs.calibration.dataset_stats import format_comparison
        from asm_envs.datasets.datacard import (
            calibration_table,
            electrode_span,
            format_pca_spectrum,
            format_phase_statistics,
            format_session_statistics,
            format_statistics,
            pca_spectrum,
            phase_statistics,
            plot_datacard,
            session_statistics,
            setting_statistics,
        )
        from asm_envs.datasets.hdf5 import load_dataset

        ds = load_dataset(path)
        rows = setting_statistics(ds)
        print(format_statistics(rows))
        phase_rows = phase_statistics(ds)
        print()
        print(format_phase_statistics(phase_rows))
        summary["phase_statistics"] = phase_rows
        spectrum = pca_spectrum(ds)
        summary["pca_spectrum"] = spectrum
        print()
        print(format_pca_spectrum(spectrum))
        span = electrode_span(ds)
        summary["electrode_span"] = span
        print(f"\noffset-removed electrode values over primitives 2-3: {span['low']:.0f} .. "
              f"{span['high']:.0f} counts (0.5-99.5 %, median over demos; extremes "
              f"{span['min']:.0f} .. {span['max']:.0f}); target (docs/architecture.md): "
              "about -40 .. +110")
        try:
            calibration = calibration_table(ds)
        except ValueError as exc:
            print(f"\nreal-vs-simulated calibration table skipped: {exc}")
        else:
            summary["calibration_table"] = calibration
            print("\nreal trial (+2.5 deg) vs the simulated 2.5 deg demos (bands apply to the "
                  "simulated values):")
            print(format_comparison(calibration))
        session = session_statistics(ds)
        if session is not None:  # only a dataset collected with --randomize-sessions
            summary["session_randomization"] = session
            print()
            print(format_session_statistics(session))
        pngs = plot_datacard(ds, args.out / "datacard")
        summary["statistics"] = rows
        summary["figures"] = [str(p) for p in pngs]
        print("figures:", *pngs, sep="\n  ")
    if args.minari:
        from asm_envs.datasets.minari_export import export_minari

        name = export_minari(path, args.minari, skill=skill)
        summary["minari_dataset"] = name
        print(f"exported Minari dataset {name}")
    atomic_write_json(args.out / "collect_summary.json", summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
