"""Closed-loop evaluation of a policy over tilts and seeds, with figures.

Nominal vs learned-feedback-adapted vs oracle scraping. Unrolls
asm_envs/TiltBoardScraping-v2 at the trained tilts and at unseen ones, with the coupling
term computed online by the learned model (a CouplingPolicy bundle directory, as written
by `asm-envs demo` or `asm-envs train-policy`), and compares with the nominal plan (no
coupling) and the privileged oracle. Writes OUT/results.json, OUT/table.md, one PNG per
trained setting in the layout of the paper's robot figure (coupling term on top, one
electrode's deviation below: demos, demo mean +- 1 std, nominal and adapted unrolls), the
inference latency, and, with rendering available, OUT/side_by_side_10deg.gif (and .mp4
with imageio-ffmpeg): nominal, adapted and oracle side by side, each with its contact
view, electrode map of dS and overlay, in real time. The episodes run through
asm_envs.evaluation (feedback_models.closed_loop.bundle_factory loads the bundles); the
logic is feedback_models.closed_loop_run (run_closed_loop).

Examples
--------
  asm-envs closed-loop --model runs/pipeline/policy_pmnn_100 --out runs/eval
  asm-envs closed-loop --model A --ffnn B --dataset runs/dataset/dataset.h5
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from asm_envs.cli._command import command_line
from asm_envs.constants import TILT_LIMIT_DEG

#: The defaults of --trained-tilts and --unseen-tilts [deg]
#: (feedback_models.closed_loop_run.TRAINED_TILTS and UNSEEN_TILTS).
TRAINED = (2.5, 5.0, 7.5, 10.0)
UNSEEN = (1.25, 6.25, 8.75, 12.0, -5.0)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``asm-envs closed-loop``."""
    p = parser
    p.add_argument("--model", type=Path, required=True, metavar="DIR",
                   help="coupling-policy bundle of the PMNN (the 'adapted' policy)")
    p.add_argument("--ffnn", type=Path, default=None, metavar="DIR",
                   help="optional coupling-policy bundle of an FFNN, evaluated alongside")
    p.add_argument("--out", type=Path, default=Path("runs/closed_loop"), metavar="DIR",
                   help="output directory (default: runs/closed_loop)")
    p.add_argument("--dataset", type=Path, default=None, metavar="PATH",
                   help="corrected dataset whose demos the trace plots show (optional)")
    p.add_argument("--seeds", type=int, default=10, help="episodes per tilt (default: 10)")
    p.add_argument("--trained-tilts", type=float, nargs="+", default=list(TRAINED),
                   metavar="DEG", help="tilts the model was trained on (default: 2.5 5 7.5 10)")
    p.add_argument("--unseen-tilts", type=float, nargs="*", default=list(UNSEEN),
                   metavar="DEG", help="unseen tilts (default: 1.25 6.25 8.75 12 -5)")
    p.add_argument("--workers", type=int, default=2, help="worker processes (default: 2)")
    p.add_argument("--no-video", action="store_true", help="skip the side-by-side GIF and MP4")
    p.add_argument("--no-progress", action="store_true", help="hide progress bars")


def check_arguments(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """``parser.error`` (exit status 2) for bad values."""
    for flag, path in (("--model", args.model), ("--ffnn", args.ffnn),
                       ("--dataset", args.dataset)):
        if path is not None and not path.exists():
            parser.error(f"{flag} {path}: no such file or directory")
    if args.seeds < 1 or args.workers < 1:
        parser.error("--seeds and --workers must be >= 1")
    bad = [t for t in [*args.trained_tilts, *args.unseen_tilts]
           if not -TILT_LIMIT_DEG <= t <= TILT_LIMIT_DEG]
    if bad:
        parser.error(f"tilts {bad} outside the tilt stage's range "
                     f"[{-TILT_LIMIT_DEG:g}, {TILT_LIMIT_DEG:g}] deg")


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Check the options, then evaluate into --out (locked while it runs)."""
    check_arguments(parser, args)
    command = command_line(parser, args)
    # Headless rendering for the video; must be chosen before mujoco makes a GL context
    # (importing the logic below imports mujoco).
    os.environ.setdefault("MUJOCO_GL", "egl")
    from asm_envs.output_lock import run_locked
    from feedback_models.closed_loop_run import run_closed_loop

    def evaluate() -> int:
        run_closed_loop(args.model, args.out, ffnn=args.ffnn, dataset=args.dataset,
                        seeds=args.seeds, trained_tilts=args.trained_tilts,
                        unseen_tilts=args.unseen_tilts, workers=args.workers,
                        video=not args.no_video, progress=not args.no_progress,
                        command=command)
        return 0

    return run_locked(args.out, evaluate)
