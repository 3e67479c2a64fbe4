#!/usr/bin/env python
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
run: a second benchmark_rl.py on the same OUT fails at once (exit status 2).
The demo PMNN is --pmnn, or is trained (and cached in --cache) from --dataset, or from a
dataset collected into the cache when there is none.

Examples
--------
  python scripts/benchmark_rl.py --preset smoke --out runs/rl_smoke
  python scripts/benchmark_rl.py --preset standard --out runs/rl --dataset runs/dataset/dataset.h5
  python scripts/benchmark_rl.py --preset smoke --out /tmp/x --methods pmnn cmaes
  python scripts/benchmark_rl.py --preset full --out runs/rl --backend ray --ray-address auto
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    from baselines.config import PRESETS
    from baselines.registry import METHODS

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                epilog=__doc__.split("\n\n", 1)[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--preset", required=True, help=f"one of {', '.join(PRESETS)}")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory")
    p.add_argument("--methods", nargs="+", default=None, metavar="M",
                   help=f"subset of the methods (default: all): {', '.join(METHODS)}")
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
    from asm_envs.parallel import add_backend_arguments, check_backend_arguments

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
    args = p.parse_args(argv)
    for flag, n in (("--reps", args.reps), ("--curve-reps", args.curve_reps)):
        if n is not None and n < 1:
            p.error(f"{flag} {n}: must be >= 1")
    if args.preset not in PRESETS:
        p.error(f"--preset {args.preset!r} is not a preset; allowed: {', '.join(PRESETS)}")
    bad = [m for m in args.methods or [] if m not in METHODS]
    if bad:
        p.error(f"--methods {' '.join(bad)}: not a method; allowed: {', '.join(METHODS)}")
    for flag, path in (("--pmnn", args.pmnn), ("--dataset", args.dataset),
                       ("--hyperparams", args.hyperparams)):
        if path is not None and not path.exists():
            p.error(f"{flag} {path}: no such file or directory")
    if args.pmnn is not None and not (args.pmnn / "policy.json").is_file():
        p.error(f"--pmnn {args.pmnn}: not a CouplingPolicy bundle (no policy.json)")
    check_backend_arguments(p, args)
    return args


def main(argv: list[str] | None = None) -> int:
    """Run (or resume) the benchmark with ``--out`` locked; returns the exit status."""
    args = parse_args(argv)
    from asm_envs.output_lock import run_locked
    from asm_envs.parallel import JobsFailedError

    return run_locked(args.out, lambda: _run(args), failures={JobsFailedError: 1})


def _run(args: argparse.Namespace) -> int:
    """The work of :func:`main`, with ``args.out`` locked (one writer at a time)."""
    import os

    os.environ.setdefault("MUJOCO_GL", "egl")
    from asm_envs.atomic import atomic_write_json, atomic_write_text
    from baselines.benchmark import budgets_for, run_benchmark
    from baselines.common import set_torch_threads
    from baselines.config import get_preset
    from baselines.pmnn import resolve_demo_pmnn
    from baselines.registry import METHODS, get_method
    from baselines.stats import aggregate, format_table, plot_curves, plot_profiles

    set_torch_threads(1)
    preset = get_preset(args.preset)
    if args.no_speed:
        import dataclasses

        preset = dataclasses.replace(preset, speed_steps=0)
    methods = args.methods or list(METHODS)
    t0 = time.perf_counter()
    pmnn, dataset = (None, args.dataset)
    if any(get_method(m).needs_pmnn for m in methods):
        pmnn, dataset = resolve_demo_pmnn(preset, cache=args.cache, pmnn=args.pmnn,
                                          dataset=args.dataset, progress=not args.no_progress)
    docs = run_benchmark(preset, args.out, methods=methods, pmnn=pmnn, dataset=dataset,
                         workers=args.workers, progress=not args.no_progress,
                         hyperparams=args.hyperparams, backend=args.backend,
                         ray_address=args.ray_address)
    reps = args.reps or (200 if preset.name == "smoke" else 2000)
    stats = aggregate(docs, trained=list(preset.trained_tilts),
                      unseen=list(preset.unseen_tilts), reps=reps, curve_reps=args.curve_reps)
    budgets = budgets_for(preset, methods)
    table = format_table(stats, budgets=budgets)
    figures = [str(plot_curves(stats, args.out / "curves.png")),
               str(plot_profiles(stats, args.out / "profiles.png"))]
    doc = {"preset": preset.name, "methods": methods, "seeds": preset.seeds,
           "trained_tilts_deg": list(preset.trained_tilts),
           "unseen_tilts_deg": list(preset.unseen_tilts),
           "finetune_tilts_deg": list(preset.finetune_tilts),
           "episodic_tilts_deg": list(preset.episodic_tilts),
           "eval_seeds": preset.eval_seeds, "curve_seeds": preset.curve_seeds,
           "budgets": budgets,
           "pmnn_bundle": None if pmnn is None else str(pmnn),
           "dataset": None if dataset is None else str(dataset),
           "bootstrap_reps": reps, "statistics": stats, "table": table, "figures": figures,
           "backend": args.backend, "workers": args.workers,
           "wall_time_s": time.perf_counter() - t0}
    atomic_write_json(args.out / "results.json", doc)
    atomic_write_text(args.out / "table.md", table + "\n")
    print(table)
    print(f"wrote {args.out / 'results.json'} in {doc['wall_time_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
