"""Train a feedback model on a dataset and save it as a policy bundle.

One roll-coupling model per coupled primitive (2 and 3) is trained on every demo of the
dataset (85 % of the rows train it, 15 % drive early stopping) and saved as a
CouplingPolicy bundle directory, which `asm-envs closed-loop` takes as --model or --ffnn.
The logic is feedback_models.final (train_policy).

Examples
--------
  asm-envs train-policy --family pmnn_100 --out runs/policies/pmnn_100
  asm-envs train-policy --family ffnn --out runs/policies/ffnn
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from asm_envs.cli._command import family_choices


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``asm-envs train-policy``."""
    p = parser
    p.add_argument("--family", default="pmnn_100", choices=family_choices(),
                   help="model family (default: pmnn_100)")
    p.add_argument("--dataset", type=Path, default=Path("runs/dataset/dataset.h5"),
                   metavar="PATH", help="corrected dataset (default: runs/dataset/dataset.h5)")
    p.add_argument("--skill", type=Path, default=None, metavar="PATH",
                   help="skill the dataset was recorded with (default: the shipped one)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help="bundle directory to write")
    p.add_argument("--seed", type=int, default=0, help="seed (default: 0)")


def check_arguments(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """``parser.error`` (exit status 2) for bad values."""
    from feedback_models.registry import family_ids

    if args.family not in family_ids():  # only when the choices could not be listed
        parser.error(f"--family {args.family}: choose from {', '.join(family_ids())}")
    if not args.dataset.exists():
        parser.error(f"--dataset {args.dataset}: no such file (collect it with "
                     "asm-envs collect)")
    if args.skill is not None and not args.skill.exists():
        parser.error(f"--skill {args.skill}: no such file")


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Check the options, then train and save the bundle."""
    check_arguments(parser, args)
    from feedback_models.final import train_policy

    trained = train_policy(args.dataset, args.out, family=args.family, skill=args.skill,
                           seed=args.seed)
    if trained.skill_mismatch is not None:
        print(f"warning: {trained.skill_mismatch}", file=sys.stderr)
    print(trained.describe())
    return 0
