"""The paper's whole pipeline, end to end, in simulation (what make demo runs).

1. nominal demos at 0 deg and the skill: per-primitive position/quaternion DMPs and the
   expected sensor traces from 15 unrolls of the nominal plan (asm_envs.demos.build_skill);
2. the corrected dataset at 2.5, 5, 7.5 and 10 deg (dS, p, u, C_target);
3. the real-against-simulated tactile calibration figure (asm-envs calibrate's
   asm_envs.studies.calibrate.run_calibration, skipped with a note if it fails);
4. the leave-one-demo-out NMSE of PMNN-100 (honest protocol: selection by validation);
5. PMNN-100 trained on all demos, per primitive 2 and 3;
6. closed-loop evaluation: nominal vs PMNN-adapted vs oracle at trained and unseen tilts;
7. the closed-loop figures at 10 deg: coupling term and one electrode's deviation against
   the demos, and a video of the nominal, PMNN-adapted and oracle runs side by side, each
   labelled, with its contact view, both fingertips' electrode maps of dS and the overlay
   (coupling term, roll misalignment, paint removed), in real time: a GIF, and an MP4
   when imageio-ffmpeg is installed (the viz extra).

It ends with a summary: the NMSE table, the nominal-vs-adapted table and the paths of the
figures. Every stage writes under --out; rerunning resumes the dataset collection where it
stopped. The logic is feedback_models.pipeline (run_pipeline). Files:

  OUT/summary.json                               tables, timings, "figures": the paths below
  OUT/benchmark/nmse_and_dominant_features.png   the paper's NMSE figure (one family)
  OUT/calibration/calibration.png                real vs simulated tactile statistics
  OUT/traces_10deg.png                           closed-loop traces with the demos
  OUT/side_by_side_10deg.gif                     nominal | adapted | oracle (not with --quick)
  OUT/side_by_side_10deg.mp4                     the same as H.264 (with imageio-ffmpeg)
  OUT/side_by_side_10deg.png                     one frame of it, in full colour

--no-figures skips stages 3 and 7 and the NMSE figure. --quick skips the GIF and MP4
(rendering three full episodes costs more than the rest of the figures together); the
PNGs are cheap and are still written. A figure whose stage fails (e.g. no headless GL for
the GIF) is skipped with a note; the tables are still written.

Examples
--------
  asm-envs demo                 # defaults (about 15 min on 2 cores)
  asm-envs demo --quick         # smoke run (a few minutes)
  asm-envs demo --no-figures    # tables only
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``asm-envs demo``."""
    p = parser
    p.add_argument("--out", type=Path, default=Path("runs/pipeline"), metavar="DIR",
                   help="output directory (default: runs/pipeline)")
    p.add_argument("--seed", type=int, default=0, help="master seed (default: 0)")
    p.add_argument("--quick", action="store_true",
                   help="smoke run: 5 nominal demos, 4 demos per setting, 3 folds, short "
                        "training, 2 seeds per tilt; the PNG figures are still written, the "
                        "side-by-side GIF and MP4 are skipped")
    p.add_argument("--no-figures", action="store_true",
                   help="write no figures (no calibration, NMSE, trace, GIF or MP4)")
    p.add_argument("--workers", type=int, default=2, help="worker processes (default: 2)")
    p.add_argument("--no-progress", action="store_true", help="hide progress bars")


def needed_extras(args: argparse.Namespace) -> tuple[str, ...]:
    """``models``, and ``viz`` (matplotlib) unless --no-figures."""
    return ("models",) if args.no_figures else ("models", "viz")


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Check the options, then run the pipeline into --out (locked while it runs)."""
    if args.workers < 1:
        parser.error("--workers must be >= 1")
    # Headless rendering for the GIF; must be chosen before mujoco makes a GL context
    # (importing the logic below imports mujoco).
    os.environ.setdefault("MUJOCO_GL", "egl")
    from asm_envs.output_lock import run_locked
    from feedback_models.pipeline import run_pipeline

    def pipeline() -> int:
        run_pipeline(args.out, seed=args.seed, quick=args.quick,
                     figures=not args.no_figures, workers=args.workers,
                     progress=not args.no_progress)
        return 0

    return run_locked(args.out, pipeline)
