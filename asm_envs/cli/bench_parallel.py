"""Scaling of the execution layer (asm_envs.parallel), measured and projected.

Measured, in one run, on real jobs of the feedback-model benchmark (feedback_models.bench:
one (family, primitive, fold) fit each, by default the 7 families x primitive 2 x fold 0 at
the --quick budget):

* the serial time (backend serial, in this process) and each job's own time (the
  per-job time distribution);
* the process pool and Ray at 1 and 2 workers (--workers-list), as a speedup over that
  serial time; every configuration starts from an empty output directory, so nothing is
  resumed, and its results must equal the serial ones bit for bit;
* the fixed start-up and the per-job overhead of each backend, from a probe run of
  --probe-jobs no-op jobs on 1 worker (each job imports the benchmark's job module, so
  the first one pays the worker's imports): start-up = time to the first job's end
  (for Ray: ray.init, worker start and imports; for the pool: spawn and imports),
  per-job overhead = median gap between the ends of consecutive jobs, shut-down = from
  the last job's end to run_jobs returning (counted with the start-up);
* the serial share of the full benchmark: loading the dataset, building all its jobs
  (7 families x 2 primitives x K folds) and hashing their data, in this process.

Projected, from those figures only: the wall time of the full model benchmark (210 jobs
for K = 15) and of the RL benchmark's `full` preset (baselines.benchmark.plan_units) on
16, 64 and 256 workers (--project). Model: Amdahl's law with the measured serial share s,
the backend's fixed start-up c and per-job overhead o, the parallel part scheduled
longest first on N workers (what run_jobs does with the benchmark's job order), so it
cannot beat the longest job:

    T(N) = s + c + makespan_LPT({t_j + o}, N),   T_serial = s + sum_j t_j.

The full benchmark's t_j: each (family, primitive) job time measured here, repeated for
every fold (a primitive that was not measured takes the family's mean over the measured
ones), at the measured budget. The RL units' t_j: the wall time of a finished unit of the
same method in --rl-runs (read only; the one with the most env episodes), scaled linearly
by its env episodes (training + learning-curve + evaluation episodes; the nominal
references by their episodes; the speed probe by its steps). Methods without a measured
unit are listed and left out. The RL serial share is not measured (taken as 0).

Outputs in --out: results.json (every measurement and the projection), scaling.png
(per-job times, measured speedups, projected wall times) and, printed, the tables.
The machine (cores, load average) is recorded: on a shared, loaded machine the speedups
are lower than on an idle one. The work is in baselines.parallel_bench.

Examples
--------
  asm-envs bench parallel --out runs/bench_parallel
  asm-envs bench parallel --out /tmp/bp --synthetic --families pmnn_0 pca_rbf
  asm-envs bench parallel --out runs/bench_parallel --folds 2 --primitives 2 3 \\
      --rl-runs runs/rl runs/rl_smoke
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from asm_envs.cli._command import command_line
from asm_envs.parallel.run import BACKENDS

#: Backends compared against the serial run (every backend but serial).
PARALLEL_BACKENDS = tuple(b for b in BACKENDS if b != "serial")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``asm-envs bench parallel``."""
    p = parser
    p.add_argument("--out", type=Path, default=Path("runs/bench_parallel"), metavar="DIR",
                   help="output directory (default: runs/bench_parallel); its work/ "
                        "subdirectory is emptied at the start")
    p.add_argument("--dataset", type=Path, default=Path("runs/dataset/dataset.h5"),
                   metavar="PATH", help="dataset (default: runs/dataset/dataset.h5)")
    p.add_argument("--synthetic", action="store_true",
                   help="use a SYNTHETIC dataset written to OUT (4 settings x 15 demos, "
                        "as asm-envs benchmark --synthetic) instead of --dataset")
    # the families' choices are checked in run: listing them imports torch
    p.add_argument("--families", nargs="+", default=None, metavar="ID",
                   help="families of the measured jobs (default: all)")
    p.add_argument("--primitives", nargs="+", type=int, default=[2], choices=[2, 3],
                   metavar="I", help="primitives of the measured jobs (default: 2)")
    p.add_argument("--folds", type=int, default=1, metavar="N",
                   help="folds of the measured jobs (default: 1)")
    p.add_argument("--budget", choices=("quick", "default"), default="quick",
                   help="training budget of the measured jobs (default: quick, as "
                        "asm-envs benchmark --quick)")
    p.add_argument("--max-steps", type=int, default=None,
                   help="override the budget's max steps (and the autoencoder's)")
    p.add_argument("--seed", type=int, default=0, help="master seed (default: 0)")
    p.add_argument("--backends", nargs="*", default=list(PARALLEL_BACKENDS),
                   choices=PARALLEL_BACKENDS,
                   help="backends compared with serial (default: process ray; none: "
                        "serial only, and no overheads in the projection)")
    p.add_argument("--workers-list", nargs="+", type=int, default=[1, 2], metavar="N",
                   help="worker counts measured (default: 1 2)")
    p.add_argument("--probe-jobs", type=int, default=20, metavar="N",
                   help="no-op jobs of the overhead probe (default: 20)")
    p.add_argument("--project", nargs="+", type=int, default=[16, 64, 256], metavar="N",
                   help="worker counts projected to (default: 16 64 256)")
    p.add_argument("--rl-runs", nargs="*", type=Path, default=[Path("runs/rl")],
                   metavar="DIR", help="asm-envs rl benchmark output directories whose "
                   "finished units give the RL per-unit times (read only; default: runs/rl)")
    p.add_argument("--rl-preset", default="full", help="RL preset projected (default: full)")
    p.add_argument("--ray-address", default=None, metavar="ADDR",
                   help="measure Ray on this running cluster instead of a local instance")
    p.add_argument("--no-figures", action="store_true", help="skip scaling.png")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bars")


def needed_extras(args: argparse.Namespace) -> tuple[str, ...]:
    """torch (the measured jobs), the RL presets (yaml), matplotlib and, for Ray, ray."""
    extras = ["models", "rl"]
    if not args.no_figures:
        extras.append("viz")
    if "ray" in args.backends:
        extras.append("dist")
    return tuple(extras)


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Measure, project, write; 1 if a backend's numbers differ from the serial ones."""
    for name in ("folds", "probe_jobs"):
        if getattr(args, name) < (2 if name == "probe_jobs" else 1):
            parser.error(f"--{name.replace('_', '-')}={getattr(args, name)} is out of range")
    if any(n < 1 for n in [*args.workers_list, *args.project]):
        parser.error("worker counts must be >= 1")
    if args.max_steps is not None and args.max_steps < 1:
        parser.error(f"--max-steps={args.max_steps} must be >= 1")
    if args.ray_address is not None and "ray" not in args.backends:
        parser.error("--ray-address needs ray among --backends")
    from feedback_models.registry import family_ids

    ids = list(family_ids())
    for fam in args.families or []:
        if fam not in ids:  # argparse's own message for a bad choice
            parser.error(f"argument --families: invalid choice: {fam!r} (choose from "
                         f"{', '.join(map(repr, ids))})")
    from asm_envs.output_lock import run_locked

    return run_locked(args.out, lambda: _run(args, command_line(parser, args)))


def _run(args: argparse.Namespace, command: str) -> int:
    """The work of :func:`run`, with ``args.out`` locked."""
    from baselines.parallel_bench.run import run_parallel_bench
    from baselines.parallel_bench.tables import format_tables

    if not args.synthetic and not args.dataset.is_file():
        print(f"error: {args.dataset} is missing (collect it with asm-envs collect, "
              "or pass --synthetic)", file=sys.stderr)
        return 2
    doc = run_parallel_bench(
        args.out, dataset=None if args.synthetic else args.dataset, families=args.families,
        primitives=args.primitives, folds=args.folds, budget=args.budget,
        max_steps=args.max_steps, seed=args.seed, backends=args.backends,
        workers_list=args.workers_list, probe_jobs=args.probe_jobs, workers=args.project,
        rl_runs=args.rl_runs, rl_preset=args.rl_preset, ray_address=args.ray_address,
        figures=not args.no_figures, progress=not args.no_progress, command=command)
    print(format_tables(doc))
    print("wrote", *doc["files"].values(), sep="\n  ")
    return 0 if all(r["identical"] for r in doc["measured"]["runs"]) else 1
