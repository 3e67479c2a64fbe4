"""The simulator's real-time factor, its physics-only bound and the overhead over mj_step.

Measures, in one run on one core:

* real_time_factor: simulated time / wall time of full corrected demo episodes
  (simulator + controllers + tactile + paint + scripted teacher + recording), median.
* step_us: one 300 Hz ScrapingSim.step during steady scraping, median over blocks of
  steps.
* raw_us: mujoco.mj_step(model, data, n_substeps) for the same model, the same substeps
  and the same trajectory (the PD targets the facade computed, replayed from the same
  snapshot), median over interleaved blocks.
* overhead_ratio = step_us / raw_us.
* physics_bound_rtf: simulated time / time spent inside mj_step over the same full
  episodes (MuJoCo's own mjTIMER_STEP), median: the real-time factor the episodes would
  reach if every line of Python cost nothing. physics_us breaks one physics step down by
  MuJoCo's stage timers (collision, constraint solver, ...), episode mean.

Writes DIR/results.json (atomically) and prints a table.

Example:
  asm-envs bench sim --out runs/bench/sim
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``asm-envs bench sim``."""
    parser.add_argument("--out", required=True, type=Path, help="output directory")
    parser.add_argument("--episodes", type=int, default=5,
                        help="full episodes to time (default 5)")
    parser.add_argument("--blocks", type=int, default=40, help="interleaved timing blocks")
    parser.add_argument("--block-steps", type=int, default=150,
                        help="control steps per block")
    parser.add_argument("--no-compare-numpy", dest="compare_numpy", action="store_false",
                        help="skip the episodes of the numpy reference path")


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Time the simulator, write the results, print the table."""
    for name in ("episodes", "blocks", "block_steps"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be >= 1")
    from asm_envs.studies.sim_speed import bench_sim, format_sim_table

    results = bench_sim(args.out, episodes=args.episodes, blocks=args.blocks,
                        block_steps=args.block_steps, compare_numpy=args.compare_numpy)
    print(format_sim_table(results))
    print(f"wrote {args.out / 'results.json'}")
    return 0
