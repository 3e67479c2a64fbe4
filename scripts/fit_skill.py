"""Regenerate the default skill file: pipeline steps 1-4 in simulation.

Collects ``--n-demos`` nominal demonstrations at 0 deg, fits the per-primitive
position and quaternion DMPs, unrolls the nominal plan as many times at 0 deg
with the z force control on, fits the expected tactile traces and writes the
skill (a small versioned ``.npz``) atomically to ``--out``, prints a summary table
and, with ``--summary-json PATH``, writes it as JSON too (not by default: the default
``--out`` is inside the package's data directory, which ships every file in it).

Example::

    python scripts/fit_skill.py --seed 0 --n-demos 15 --out asm_envs/data/default_skill.npz
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from asm_envs.atomic import atomic_write_json
from asm_envs.demos import build_skill
from asm_envs.skills import default_skill_path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=0, help="master seed (default 0)")
    ap.add_argument("--n-demos", type=int, default=15,
                    help="nominal demos and expected-trace unrolls (default 15, as the paper)")
    ap.add_argument("--out", type=Path, default=default_skill_path(),
                    help="skill file to write (default: the shipped asm_envs/data/"
                         "default_skill.npz)")
    ap.add_argument("--summary-json", type=Path, default=None,
                    help="also write the summary (digest, taus, ...) to this JSON file")
    ap.add_argument("--no-progress", action="store_true", help="hide the tqdm bars")
    args = ap.parse_args(argv)
    if args.n_demos < 1:
        ap.error(f"--n-demos={args.n_demos} is out of range; allowed: >= 1")
    t0 = time.perf_counter()
    skill = build_skill(seed=args.seed, n_demos=args.n_demos, progress=not args.no_progress)
    skill.save(args.out)
    wall = time.perf_counter() - t0
    plan = skill.plan()
    summary = {
        "skill_file": str(args.out),
        "digest": skill.digest(),
        "seed": args.seed,
        "n_demos": args.n_demos,
        "tau_s": [p.tau for p in skill.primitives],
        "plan_steps": plan.n_steps,
        "plan_boundaries": list(plan.boundaries),
        "expected_tactile_range_counts": [
            [float(np.min(e - e[0])), float(np.max(e - e[0]))]
            for e in (skill.expected_tactile(i) for i in (1, 2, 3))
        ],
        "wall_s": wall,
    }
    if args.summary_json is not None:
        atomic_write_json(args.summary_json, summary)
    print(f"{'primitive':<10}{'tau [s]':>10}{'steps':>8}")
    for i, p in enumerate(skill.primitives, start=1):
        print(f"{i:<10}{p.tau:>10.3f}{p.n_steps:>8d}")
    print(f"wrote {args.out} (sha256 {summary['digest'][:16]}...) in {wall:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
