"""Choose a fine-tuner's settings on the validation tilts (11 and -4 deg), never the test's.

Reads a grid file (YAML: the method and its candidate settings, each an RL-Zoo-format
override entry; baselines/selection_grids/ holds the committed ones), runs every candidate
through the RL benchmark's validation preset (the standard preset's 3 seeds, 10 env seeds
per evaluation, budgets, per-preset knobs and demo PMNN, at 11 and -4 deg) into
OUT/<candidate>/, and writes OUT/selection.json, OUT/selection.md (one row per candidate:
per validation tilt the demo PMNN's and the end's mean primitive-3 misalignment and the
cut, the worst seed's end against its start, the mean cut) and OUT/selection.png. The
chosen candidate has the highest mean cut among those whose every seed ends at most 10 %
worse than its start (else the highest mean cut, flagged). Nothing here runs at a test
tilt (12, -5 deg).

Rerunning the same command resumes: finished runs are kept, an unfinished one restarts.
A candidate directory whose hyperparams.yml holds other settings than the grid's is
refused (exit status 1). OUT is locked for the whole run (exit status 2 if another
process holds it). The work is in baselines.selection.

Examples
--------
  asm-envs rl select --grid baselines/selection_grids/pi2_retrain.yml \
      --out runs/rl_select/pi2_retrain
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from asm_envs.parallel.cli import add_backend_arguments, check_backend_arguments


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``asm-envs rl select``."""
    p = parser
    p.add_argument("--grid", type=Path, required=True, metavar="YAML",
                   help="grid file: {method: NAME, candidates: {name: override entry}}")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory")
    p.add_argument("--pmnn", type=Path, default=None, metavar="DIR",
                   help="demo PMNN CouplingPolicy bundle (default: the standard preset's, "
                        "trained into --cache)")
    p.add_argument("--dataset", type=Path, default=None, metavar="PATH",
                   help="corrected demo dataset (default: runs/dataset/dataset.h5 if it "
                        "exists, else one collected into --cache)")
    p.add_argument("--cache", type=Path, default=Path("runs/baselines_cache"), metavar="DIR",
                   help="cache of the demo dataset and PMNN (default: runs/baselines_cache)")
    add_backend_arguments(p, workers_help="runs at once (serial: evaluation processes "
                                          "of each run)")
    p.add_argument("--no-progress", action="store_true", help="hide progress bars")


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Run (or resume) the selection with ``--out`` locked; the exit status."""
    for flag, path in (("--grid", args.grid), ("--pmnn", args.pmnn),
                       ("--dataset", args.dataset)):
        if path is not None and not path.exists():
            parser.error(f"{flag} {path}: no such file or directory")
    check_backend_arguments(parser, args)
    from asm_envs.errors import ConfigError
    from asm_envs.output_lock import run_locked
    from asm_envs.parallel import JobsFailedError

    return run_locked(args.out, lambda: _run(args),
                      failures={JobsFailedError: 1, ConfigError: 1})


def _run(args: argparse.Namespace) -> int:
    """The work of :func:`run`, with ``args.out`` locked."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    from baselines.selection import run_selection

    doc = run_selection(args.grid, args.out, pmnn=args.pmnn, dataset=args.dataset,
                        cache=args.cache, backend=args.backend, workers=args.workers,
                        ray_address=args.ray_address, progress=not args.no_progress)
    print(doc["table"])
    print(f"wrote {args.out / 'selection.json'}")
    return 0
