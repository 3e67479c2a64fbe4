"""RL benchmark: from-scratch RL, episodic policy search and PMNN fine-tuning, with rliable.

Runs every method of baselines.registry under a preset (smoke: every method for one tiny
iteration, for CI, under 2 minutes; standard: 3 seeds; full: 10 seeds), evaluates every
run with asm_envs.evaluation at the trained tilts (2.5-10 deg) and the unseen ones (1.25,
6.25, 8.75, 12, -5 deg) on the preset's eval_seeds env seeds per (method, seed, tilt)
(standard: 10; the same env seeds for every method and for the PMNN before fine-tuning),
fine-tunes the demo PMNN at the novel tilts, and writes OUT/results.json, OUT/table.md,
OUT/curves.png (the learning curves: misalignment vs training episodes, one panel per
tilt, IQM over seeds x episodes with 95 % bands, the PMNN before fine-tuning as a dashed
line) and OUT/profiles.png (performance profiles). The score is 1 - misalignment /
nominal misalignment at the same env, tilt and env seed; IQMs (of the score and of the
misalignment) carry rliable's stratified-bootstrap 95 % CIs over seeds x episodes.

Each run writes OUT/units/.../result.json atomically when it finishes: rerunning the
same command resumes, skipping finished runs (an unfinished one restarts from scratch).
The runs (units) are jobs of asm_envs.parallel.run_jobs on --backend: serial (one after
the other in this process, each evaluating with --workers processes), process (--workers
units at once in spawned processes, the default) or ray (Ray tasks on a local instance
of --workers CPUs, or on the cluster at --ray-address). The numbers do not depend on the
backend. A run that raises is reported with its arguments and traceback while the others
finish (exit status 1; rerun to retry only the failed ones). OUT is locked for the whole
run: a second asm-envs rl benchmark on the same OUT fails at once (exit status 2).
The demo PMNN is --pmnn, or is trained (and cached in --cache) from --dataset, or from a
dataset collected into the cache when there is none. The work is in
baselines.benchmark_run.

Examples
--------
  asm-envs rl benchmark --preset smoke --out runs/rl_smoke
  asm-envs rl benchmark --preset standard --out runs/rl --dataset runs/dataset/dataset.h5
  asm-envs rl benchmark --preset smoke --out /tmp/x --methods pmnn cmaes
  asm-envs rl benchmark --preset full --out runs/rl --backend ray --ray-address auto
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from asm_envs.cli.rl import METHOD_NAMES, PRESET_NAMES
from asm_envs.parallel.cli import add_backend_arguments, check_backend_arguments


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``asm-envs rl benchmark``."""
    p = parser
    p.add_argument("--preset", required=True, help=f"one of {', '.join(PRESET_NAMES)}")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory")
    p.add_argument("--methods", nargs="+", default=None, metavar="M",
                   help=f"subset of the methods (default: all): {', '.join(METHOD_NAMES)}")
    p.add_argument("--pmnn", type=Path, default=None, metavar="DIR",
                   help="demo PMNN CouplingPolicy bundle (default: trained into --cache)")
    p.add_argument("--dataset", type=Path, default=None, metavar="PATH",
                   help="corrected demo dataset (default: runs/dataset/dataset.h5 if it "
                        "exists, else one collected into --cache)")
    p.add_argument("--cache", type=Path, default=Path("runs/baselines_cache"), metavar="DIR",
                   help="cache of the demo dataset and PMNN (default: runs/baselines_cache)")
    p.add_argument("--hyperparams", type=Path, default=None, metavar="YAML",
                   help="RL-Zoo-format hyperparameter overrides, merged over each method's "
                        "own (default: baselines/hyperparams.yml)")
    add_backend_arguments(p, workers_help="runs at once (serial: evaluation processes "
                                          "of each run)")
    p.add_argument("--reps", type=int, default=None,
                   help="bootstrap replications (default: 200 smoke, 2000 otherwise)")
    p.add_argument("--curve-reps", type=int, default=500,
                   help="bootstrap replications of each learning-curve point (at most "
                        "--reps; default: 500)")
    p.add_argument("--no-speed", action="store_true",
                   help="skip the steps-per-second probe against Pendulum-v1")
    p.add_argument("--no-progress", action="store_true", help="hide progress bars")


def check_arguments(args: argparse.Namespace, parser: argparse.ArgumentParser) -> None:
    """``parser.error`` (exit status 2) for a bad preset, method, path or backend option."""
    from baselines.config import PRESETS
    from baselines.registry import METHODS

    for flag, n in (("--reps", args.reps), ("--curve-reps", args.curve_reps)):
        if n is not None and n < 1:
            parser.error(f"{flag} {n}: must be >= 1")
    if args.preset not in PRESETS:
        parser.error(f"--preset {args.preset!r} is not a preset; allowed: "
                     f"{', '.join(PRESETS)}")
    bad = [m for m in args.methods or [] if m not in METHODS]
    if bad:
        parser.error(f"--methods {' '.join(bad)}: not a method; allowed: "
                     f"{', '.join(METHODS)}")
    for flag, path in (("--pmnn", args.pmnn), ("--dataset", args.dataset),
                       ("--hyperparams", args.hyperparams)):
        if path is not None and not path.exists():
            parser.error(f"{flag} {path}: no such file or directory")
    if args.pmnn is not None and not (args.pmnn / "policy.json").is_file():
        parser.error(f"--pmnn {args.pmnn}: not a CouplingPolicy bundle (no policy.json)")
    check_backend_arguments(parser, args)


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Run (or resume) the benchmark with ``--out`` locked; the exit status."""
    check_arguments(args, parser)
    from asm_envs.output_lock import run_locked
    from asm_envs.parallel import JobsFailedError

    return run_locked(args.out, lambda: _run(args), failures={JobsFailedError: 1})


def _run(args: argparse.Namespace) -> int:
    """The work of :func:`run`, with ``args.out`` locked (one writer at a time)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    from baselines.benchmark_run import run_rl_benchmark

    doc = run_rl_benchmark(args.preset, args.out, methods=args.methods, pmnn=args.pmnn,
                           dataset=args.dataset, cache=args.cache,
                           hyperparams=args.hyperparams, backend=args.backend,
                           workers=args.workers, ray_address=args.ray_address,
                           reps=args.reps, curve_reps=args.curve_reps,
                           speed=not args.no_speed, progress=not args.no_progress)
    print(doc["table"])
    print(f"wrote {args.out / 'results.json'} in {doc['wall_time_s']:.0f} s")
    return 0
