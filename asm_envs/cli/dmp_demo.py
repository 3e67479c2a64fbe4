"""Position and quaternion DMPs on a demo trajectory, with a figure.

Fits position + quaternion DMPs to a synthetic scraping-like demo and reports the
errors. The demo: the hand goes down 87 mm, then strokes 65 mm along y, while the tool
rotates by a few degrees. It fits one position DMP (3-D) and one quaternion DMP to the
whole motion, rolls them out, and prints the reproduction errors (position RMSE in mm,
orientation error in deg, goal error). Writes DIR/results.json (atomically) and
DIR/demo_dmp.png.

Example:
  asm-envs dmp-demo --out runs/demo_dmp
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``asm-envs dmp-demo``."""
    parser.add_argument("--out", type=Path, default=Path("runs/demo_dmp"),
                        help="output directory for results.json and demo_dmp.png "
                             "(default: runs/demo_dmp)")
    parser.add_argument("--dt", type=float, default=1 / 300,
                        help="sample period, s (default: 1/300)")
    parser.add_argument("--n-basis", type=int, default=25,
                        help="basis functions per DMP (default: 25)")


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Fit, roll out, write the results and the figure, print the errors."""
    from asm_envs.studies.dmp_demo import format_dmp_demo, plot_dmp_demo, run_dmp_demo

    fit = run_dmp_demo(args.out, dt=args.dt, n_basis=args.n_basis)
    print(format_dmp_demo(fit.results))
    plot_dmp_demo(fit, args.out / "demo_dmp.png")
    print(f"wrote {args.out / 'results.json'} and {args.out / 'demo_dmp.png'}")
    return 0
