"""Where the simulator's time goes: solver settings and grasps, speed against physics.

The real-time factor of the scraping simulator is bounded by MuJoCo's contact solver
(asm-envs bench sim reports the bound). This reruns the same corrected demo episodes
(10 deg board, the scripted teacher) under each variant below and reports, per variant,
what it buys in speed and what it costs in physics:

* rtf: simulated time / wall time of a full episode, median;
* physics_bound_rtf: simulated time / time inside mj_step (MuJoCo's step timer);
* slip_mm: the largest displacement of the tool in the hand over the episodes [mm];
* misalignment_p3_deg: mean |roll misalignment| over primitive 3 [deg];
* unstable: episodes in which the physics diverged.

Variants (--variants, default all):

base
    The calibrated scene (elliptic cones, impratio 100, Newton, 1/600 s).
impratio30 / impratio10_noslip5
    Softer friction cones, without and with MuJoCo's noslip post-solver (noslip in place
    of a high impratio).
pyramidal
    Pyramidal friction cones.
tolerance1e-6
    A looser solver tolerance (the solver already needs about two Newton iterations).
welded_tool
    A COST BOUND, NOT A MODEL. The 20 pad contacts are switched off and the tool is
    welded to the hand; only the edge touches the board. It has no tactile signal and its
    teacher no longer controls the blade's roll; it shows the speed of a grasp that costs
    the solver nothing.

Candidates of issue 15 that are not variants here, and why:

* Contact exclusions. The scene's contype/conaffinity already leave only the 27 pairs
  that can touch (20 pads with the adapter, 7 edge spheres with the board): no pair is
  left to exclude, and an explicit <pair> list would name the same 27.
* A 1/450 s step. The 300 Hz control step must be a whole number of physics steps
  (SimConfig.control_hz): 450 / 300 = 1.5 is not; and 1/300 s (one substep) is above the
  scene's 2 ms stability bound (SceneConfig.timestep).
* Pad count and size. They set the tactile signal the calibration fitted; a change needs
  a new calibration, not a speed study.

No variant is adopted by this study: a variant replaces the default only if the
calibration bands (tests/test_calibration_stats.py in the checkout), the slip and
stability tests and the closed-loop table all hold with it.

Writes DIR/results.json, DIR/table.md and DIR/cost_vs_slip.png (needs the viz extra).

Example:
  asm-envs bench sim-cost --out runs/study/sim_cost --episodes 3
"""

from __future__ import annotations

import argparse
from pathlib import Path

#: The names of ``asm_envs.studies.sim_cost.VARIANTS``, in order (a test checks they
#: match; the study module imports mujoco, which ``--help`` must not).
VARIANT_NAMES: tuple[str, ...] = ("base", "impratio30", "impratio10_noslip5", "pyramidal",
                                  "tolerance1e-6", "welded_tool")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``asm-envs bench sim-cost``."""
    parser.add_argument("--out", required=True, type=Path, help="output directory")
    parser.add_argument("--episodes", type=int, default=3,
                        help="episodes per variant (default 3)")
    parser.add_argument("--roll", type=float, default=10.0,
                        help="board roll [deg] (default 10)")
    parser.add_argument("--variants", nargs="+", default=list(VARIANT_NAMES),
                        choices=list(VARIANT_NAMES), metavar="NAME",
                        help="variants to run (default: all): " + ", ".join(VARIANT_NAMES))
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def needed_extras(args: argparse.Namespace) -> tuple[str, ...]:
    """matplotlib, for the cost-against-slip figure every run draws."""
    return ("viz",)


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Run the variants, write the results, table and figure, print the table."""
    if args.episodes < 1:
        parser.error("--episodes must be >= 1")
    if not -20.0 <= args.roll <= 20.0:
        parser.error("--roll must be in [-20, 20] deg")
    from asm_envs.studies.sim_cost import run_sim_cost_study

    _, table = run_sim_cost_study(args.out, variants=args.variants, episodes=args.episodes,
                                  roll_deg=args.roll, progress=not args.no_progress)
    print(table)
    print(f"wrote {args.out / 'results.json'}, table.md, cost_vs_slip.png")
    return 0
