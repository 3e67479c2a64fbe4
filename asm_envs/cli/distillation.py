"""How much of PI2's gain each distillation option keeps in the PMNN.

Which distillation option keeps PI2's gain in the PI2 + retraining loop (issue 22, item 1).
Runs the loop of `pi2_retrain` (baselines.retrain_loop) under each distillation option
(--options, default all) for --seeds at --tilt, and reports per iteration and stage
primitive the mean |roll misalignment| [deg] of the closed loop the iteration started
from, of PI2's improved open loop and of the retrained PMNN's closed loop, and the share
of PI2's gain that the retrained PMNN kept, (c - r) / (c - o): pooled over seeds (the
ratio of the seed means) and per seed. Each iteration's retrained PMNN is also evaluated
on --eval-seeds env seeds (primitive 3, beside the demo PMNN on the same seeds).

Options (baselines.distillation_study.OPTIONS; everything else is the authors' loop):
  authors                  8 improved rollouts enter the retraining set beside the demos
  early_stop_new           early stopping on the new setting's held-out rows only
  weighted                 the new setting's rows repeated to half the training rows
  weighted_early_stop_new  both of the above
  more_improved            24 improved rollouts (the method row's default)

No option is adopted by this study: the method row's default stays as it is.

The demo PMNN and dataset are the `standard` RL benchmark's (trained into --cache if
needed, as asm-envs rl benchmark does), unless --pmnn / --dataset are given. Each run
is a job of asm_envs.parallel.run_jobs: it writes OUT/units/<option>/seed<k>/result.json
atomically when it finishes, and rerunning the same command resumes, skipping finished
runs. Writes OUT/results.json, OUT/table.md and OUT/kept.png. OUT is locked for the
whole run: a second writer on the same OUT fails at once (exit status 2). The work is in
baselines.distillation_study.

Examples
--------
  asm-envs distillation --out runs/study/distillation
  asm-envs distillation --out /tmp/d --options authors more_improved --seeds 0
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from asm_envs.parallel.cli import add_backend_arguments, check_backend_arguments

#: The keys of ``baselines.distillation_study.OPTIONS``, for the help text (listing them
#: from there would import torch; ``run`` checks against the real ones, and
#: tests/test_distillation_study.py checks that the two agree).
OPTION_NAMES: tuple[str, ...] = ("authors", "early_stop_new", "weighted",
                                 "weighted_early_stop_new", "more_improved")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``asm-envs distillation``."""
    p = parser
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory")
    p.add_argument("--options", nargs="+", default=None, metavar="OPTION",
                   help=f"distillation options (default: all): {', '.join(OPTION_NAMES)}")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], metavar="K",
                   help="training seeds (default: 0 1 2)")
    p.add_argument("--tilt", type=float, default=12.0, metavar="DEG",
                   help="board roll of the new setting [deg] (default: 12)")
    p.add_argument("--stages", nargs="+", default=["2,3"], metavar="P[,P]",
                   help="the loop's stages, each a comma-separated set of coupled "
                        "primitives improved together (default: 2,3, as the standard "
                        "benchmark runs it; the authors: 2 3)")
    p.add_argument("--iterations", type=int, default=2,
                   help="iterations per stage (default: 2)")
    p.add_argument("--eval-seeds", type=int, default=10,
                   help="env seeds of each retrained PMNN's evaluation (default: 10)")
    p.add_argument("--pmnn", type=Path, default=None, metavar="DIR",
                   help="demo PMNN CouplingPolicy bundle (default: the standard "
                        "benchmark's, trained into --cache)")
    p.add_argument("--dataset", type=Path, default=None, metavar="PATH",
                   help="corrected demo dataset (default: as asm-envs rl benchmark)")
    p.add_argument("--cache", type=Path, default=Path("runs/baselines_cache"), metavar="DIR",
                   help="cache of the demo dataset and PMNN (default: runs/baselines_cache)")
    add_backend_arguments(p, workers_help="loop runs at once")
    p.add_argument("--no-progress", action="store_true", help="hide progress bars")


def check_arguments(args: argparse.Namespace, parser: argparse.ArgumentParser) -> None:
    """``parser.error`` (exit status 2) for bad options; parses ``args.stages`` in place
    (``["2,3"]`` -> ``[[2, 3]]``) and sets ``args.options`` (None: all)."""
    from baselines.distillation_study import OPTIONS

    check_backend_arguments(parser, args)
    if args.options is None:
        args.options = list(OPTIONS)
    bad = [o for o in args.options if o not in OPTIONS]
    if bad:
        parser.error(f"--options {' '.join(bad)}: not distillation options; allowed: "
                     f"{', '.join(OPTIONS)}")
    try:
        args.stages = [[int(x) for x in s.split(",")] for s in args.stages]
    except ValueError:
        parser.error(f"--stages {' '.join(args.stages)}: each stage is primitives joined by "
                     "commas, e.g. 2,3 or 2 3")
    if any(p_ not in (2, 3) for s in args.stages for p_ in s) or \
            any(len(set(s)) != len(s) for s in args.stages):
        parser.error(f"--stages {args.stages}: primitives are 2 and 3, each once per stage")
    if args.iterations < 1:
        parser.error(f"--iterations {args.iterations}: must be >= 1")
    if args.eval_seeds < 1:
        parser.error(f"--eval-seeds {args.eval_seeds}: must be >= 1")
    if len(set(args.seeds)) != len(args.seeds) or min(args.seeds) < 0:
        parser.error(f"--seeds {args.seeds}: distinct non-negative integers")
    for flag, path in (("--pmnn", args.pmnn), ("--dataset", args.dataset)):
        if path is not None and not path.exists():
            parser.error(f"{flag} {path}: no such file or directory")


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Run (or resume) the study with ``--out`` locked; the exit status."""
    check_arguments(args, parser)
    from asm_envs.output_lock import run_locked
    from asm_envs.parallel import JobsFailedError

    return run_locked(args.out, lambda: _run(args), failures={JobsFailedError: 1})


def _run(args: argparse.Namespace) -> int:
    """The work of :func:`run`, with ``args.out`` locked."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    from baselines.distillation_study import run_study

    doc = run_study(args.out, options=args.options, seeds=args.seeds, tilt_deg=args.tilt,
                    stages=args.stages, iterations=args.iterations,
                    eval_seeds=args.eval_seeds, pmnn=args.pmnn, dataset=args.dataset,
                    cache=args.cache, backend=args.backend, workers=args.workers,
                    ray_address=args.ray_address, progress=not args.no_progress)
    print(doc["table"])
    print(f"wrote {args.out / 'results.json'}, {args.out / 'table.md'} and {doc['figure']} "
          f"in {doc['wall_time_s']:.0f} s")
    return 0
