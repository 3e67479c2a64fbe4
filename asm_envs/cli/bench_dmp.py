"""DMP fit, rollout and batched rollouts against movement-primitives' CartesianDMP.

Fits and rolls out a position (3-D) + quaternion DMP on one synthetic 1001-sample demo,
with ours and with movement_primitives.dmp.CartesianDMP in the same run, and a
256-trajectory batched rollout (own starts, goals, tau and coupling terms) against
movement-primitives rolling out trajectories one by one (a subset is timed and scaled per
trajectory). Medians over repeats. Needs the bench extra (movement-primitives,
pytransform3d).

Writes DIR/results.json (atomically) and DIR/bench_dmp.png if matplotlib is available;
prints a table.

Example:
  asm-envs bench dmp --out runs/bench/dmp
"""

from __future__ import annotations

import argparse
from pathlib import Path

#: Options that must be >= 1.
_POSITIVE = ("repeats", "mp_repeats", "batch", "batch_repeats", "mp_subset")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``asm-envs bench dmp``."""
    parser.add_argument("--out", type=Path, default=Path("runs/bench_dmp"),
                        help="output directory for results.json and bench_dmp.png "
                             "(default: runs/bench_dmp)")
    parser.add_argument("--repeats", type=int, default=30,
                        help="repeats for our fit/rollout (default: 30)")
    parser.add_argument("--mp-repeats", type=int, default=5,
                        help="repeats for movement-primitives' fit/rollout (default: 5)")
    parser.add_argument("--batch", type=int, default=256,
                        help="trajectories in the batch (default: 256)")
    parser.add_argument("--batch-repeats", type=int, default=5,
                        help="repeats of the batch (default: 5)")
    parser.add_argument("--mp-subset", type=int, default=16,
                        help="trajectories movement-primitives rolls out one by one (scaled) "
                             "(default: 16)")
    parser.add_argument("--seed", type=int, default=0, help="(default: 0)")


def needed_extras(args: argparse.Namespace) -> tuple[str, ...]:
    """movement-primitives for the comparison rows, which every run has."""
    return ("bench",)


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Time both, write the results and the figure, print the table."""
    for name in _POSITIVE:
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    from asm_envs.studies.dmp_speed import bench_dmp, format_dmp_table
    from asm_envs.studies.speed_figures import plot_dmp_speedups

    res = bench_dmp(args.out, repeats=args.repeats, mp_repeats=args.mp_repeats,
                    batch=args.batch, batch_repeats=args.batch_repeats,
                    mp_subset=args.mp_subset, seed=args.seed)
    print(format_dmp_table(res))
    print(f"wrote {args.out / 'results.json'}")
    plot_dmp_speedups(res, args.out / "bench_dmp.png")
    return 0
