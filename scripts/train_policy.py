#!/usr/bin/env python
"""Train a feedback-model family on all demos of a dataset and save it as an env policy.

One roll-coupling model per coupled primitive (2 and 3) is trained on every demo of the
dataset (85 % of the rows train it, 15 % drive early stopping) and saved as a
CouplingPolicy bundle directory, which scripts/evaluate_closed_loop.py takes as --model or
--ffnn.

Examples
--------
  python scripts/train_policy.py --family pmnn_100 --out runs/policies/pmnn_100
  python scripts/train_policy.py --family ffnn --out runs/policies/ffnn
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    from feedback_models.registry import family_ids

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                epilog=__doc__.split("\n\n", 1)[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--family", default="pmnn_100", choices=family_ids(),
                   help="model family (default: pmnn_100)")
    p.add_argument("--dataset", type=Path, default=Path("runs/dataset/dataset.h5"),
                   metavar="PATH", help="corrected dataset (default: runs/dataset/dataset.h5)")
    p.add_argument("--skill", type=Path, default=None, metavar="PATH",
                   help="skill the dataset was recorded with (default: the shipped one)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help="bundle directory to write")
    p.add_argument("--seed", type=int, default=0, help="seed (default: 0)")
    args = p.parse_args(argv)
    if not args.dataset.exists():
        p.error(f"--dataset {args.dataset}: no such file (collect it with "
                "scripts/collect_demos.py)")
    if args.skill is not None and not args.skill.exists():
        p.error(f"--skill {args.skill}: no such file")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    import gymnasium as gym

    import asm_envs  # noqa: F401
    from asm_envs.datasets.hdf5 import load_dataset
    from feedback_models.final import fit_final_models
    from feedback_models.policy import CouplingPolicy

    t0 = time.perf_counter()
    dataset = load_dataset(args.dataset)
    models = fit_final_models(dataset, family=args.family, seed=args.seed)
    env = gym.make("asm_envs/TiltBoardScraping-v2",
                   skill=None if args.skill is None else str(args.skill))
    digest = dataset.metadata.get("skill_digest")
    if digest is not None and digest != env.unwrapped.skill.digest():
        print(f"warning: {args.dataset} was recorded with skill {digest[:12]}, the env runs "
              f"{env.unwrapped.skill.digest()[:12]}; pass --skill", file=sys.stderr)
    out = CouplingPolicy(models, env).save(args.out)
    env.close()
    for prim, model in sorted(models.items()):
        h = model.history
        best = None if h is None else h.best_val_nmse
        print(f"primitive {prim}: {type(model).__name__}, best validation NMSE {best}")
    print(f"wrote {out} in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
