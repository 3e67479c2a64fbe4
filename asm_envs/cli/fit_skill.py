"""Fit the default skill: nominal demos, per-primitive DMPs, expected sensor traces.

Collects --n-demos nominal demonstrations at 0 deg, fits the per-primitive position and
quaternion DMPs, unrolls the nominal plan as many times at 0 deg with the z force control
on, fits the expected tactile traces and writes the skill (a small versioned .npz)
atomically to --out. It prints a summary table and, with --summary-json PATH, writes it as
JSON too (not by default: the default --out is inside the package's data directory, which
ships every file in it).

Example:
  asm-envs fit-skill --seed 0 --n-demos 15 --out asm_envs/data/default_skill.npz
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``asm-envs fit-skill``."""
    parser.add_argument("--seed", type=int, default=0, help="master seed (default 0)")
    parser.add_argument("--n-demos", type=int, default=15,
                        help="nominal demos and expected-trace unrolls (default 15, as the "
                             "paper)")
    parser.add_argument("--out", type=Path, default=None,
                        help="skill file to write (default: the shipped asm_envs/data/"
                             "default_skill.npz)")
    parser.add_argument("--summary-json", type=Path, default=None,
                        help="also write the summary (digest, taus, ...) to this JSON file")
    parser.add_argument("--no-progress", action="store_true", help="hide the tqdm bars")


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Fit, write and summarise the skill."""
    if args.n_demos < 1:
        parser.error(f"--n-demos={args.n_demos} is out of range; allowed: >= 1")
    from asm_envs.skills import default_skill_path
    from asm_envs.studies.fit_skill import fit_and_save_skill, format_skill_table

    out = default_skill_path() if args.out is None else args.out
    skill, summary = fit_and_save_skill(out, seed=args.seed, n_demos=args.n_demos,
                                        summary_json=args.summary_json,
                                        progress=not args.no_progress)
    print(format_skill_table(skill, summary))
    return 0
