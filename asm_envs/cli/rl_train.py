"""Train (or evaluate) one RL run of a baselines method, resumable from its last checkpoint.

Trains --method with --seed into --out (SB3 methods: SB3's own save/load, checkpoints in
OUT/checkpoint/; episodic methods and the retraining loop: OUT/checkpoint.npz after every
generation / iteration), logs to TensorBoard (OUT/tb), shows a progress bar, records the
finished run in OUT/run.json, then evaluates the result with asm_envs.evaluation and
writes OUT/result.json (the evaluation on --eval-seeds env seeds per tilt, the curve and
its IQM bands, the method's extras: for pi2_retrain the per-iteration distillation log)
and, if the run has a learning curve, OUT/curve.png (misalignment vs training episodes,
IQM over the curve seeds with 95 % bands). Rerunning the same command continues from the
last checkpoint.
--eval-only re-evaluates a finished run. OUT is locked for the whole run: a second
asm-envs rl train on the same OUT fails at once (exit status 2). The work is in
baselines.single_run.

Our checkpoints and run.json are arrays and JSON, read without unpickling. SB3's model
files (OUT/model.zip, OUT/checkpoint/model.zip and replay_buffer.pkl) are read only by
SB3, which unpickles parts of them: resume or evaluate only run directories you trust.

Examples
--------
  asm-envs rl train --method ppo --seed 0 --out runs/rl/ppo_s0 --episodes 20
  asm-envs rl train --method cmaes --tilt 12 --seed 0 --out runs/rl/cma12
  asm-envs rl train --method ppo_pmnn --tilt 12 --pmnn runs/policies/pmnn_100 --out D
  asm-envs rl train --method ppo --seed 0 --out runs/rl/ppo_s0 --eval-only
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from asm_envs.cli.rl import METHOD_NAMES


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``asm-envs rl train``."""
    p = parser
    p.add_argument("--method", required=True, help=f"one of {', '.join(METHOD_NAMES)}")
    p.add_argument("--seed", type=int, default=0, help="training seed (default: 0)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="run directory")
    p.add_argument("--episodes", type=int, default=None,
                   help="env-episode budget (default: the method's n_timesteps)")
    p.add_argument("--tilt", type=float, default=None, metavar="DEG",
                   help="tilt of a per-tilt or fine-tuning method [deg]")
    p.add_argument("--pmnn", type=Path, default=None, metavar="DIR",
                   help="demo PMNN bundle (PMNN-based methods)")
    p.add_argument("--dataset", type=Path, default=None, metavar="PATH",
                   help="demo dataset (the methods that retrain on it: pi2_retrain)")
    p.add_argument("--hyperparams", type=Path, default=None, metavar="YAML",
                   help="RL-Zoo-format hyperparameter overrides, merged over the method's "
                        "own (default: baselines/hyperparams.yml)")
    p.add_argument("--eval-tilts", type=float, nargs="+", default=None, metavar="DEG",
                   help="evaluation tilts (default: 2.5 5 7.5 10 1.25 6.25 8.75 12 -5, or "
                        "--tilt)")
    p.add_argument("--eval-seeds", type=int, default=10,
                   help="env seeds (episodes) per tilt of the final evaluation and of every "
                        "learning-curve point, the same for every method (1000 * seed + k, "
                        "k < N; default: 10)")
    p.add_argument("--curve-points", type=int, default=0,
                   help="learning-curve evaluations over the budget (default: 0)")
    p.add_argument("--workers", type=int, default=2, help="evaluation workers (default: 2)")
    p.add_argument("--eval-only", action="store_true", help="evaluate a trained run only")
    p.add_argument("--fresh", action="store_true", help="ignore existing checkpoints")
    p.add_argument("--no-progress", action="store_true", help="hide progress bars")


def check_arguments(args: argparse.Namespace, parser: argparse.ArgumentParser) -> None:
    """``parser.error`` (exit status 2) for a bad method, tilt, path or seed count."""
    from baselines.registry import METHODS

    if args.method not in METHODS:
        parser.error(f"--method {args.method!r} is not a method; allowed: "
                     f"{', '.join(METHODS)}")
    m = METHODS[args.method]
    if m.kind in ("per_tilt", "finetune") and args.tilt is None:
        parser.error(f"--method {args.method} runs at one tilt; pass --tilt DEG")
    if m.needs_pmnn and args.pmnn is None:
        parser.error(f"--method {args.method} needs --pmnn DIR (a CouplingPolicy bundle)")
    for flag, path in (("--pmnn", args.pmnn), ("--dataset", args.dataset),
                       ("--hyperparams", args.hyperparams)):
        if path is not None and not path.exists():
            parser.error(f"{flag} {path}: no such file or directory")
    if m.needs_dataset and args.dataset is None:
        parser.error("--method pi2_retrain needs --dataset PATH (the demos)")
    if args.eval_seeds < 1:
        parser.error(f"--eval-seeds {args.eval_seeds}: must be >= 1")
    if args.eval_only and not (args.out / "run.json").is_file():
        parser.error(f"--eval-only: {args.out} holds no finished run (no run.json)")


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Train and evaluate one run with ``--out`` locked; the exit status."""
    check_arguments(args, parser)
    from asm_envs.errors import DataError
    from asm_envs.output_lock import run_locked

    # a checkpoint or record that cannot be trusted is an error message, not a traceback
    return run_locked(args.out, lambda: _run(args), failures={DataError: 1})


def _run(args: argparse.Namespace) -> int:
    """The work of :func:`run`, with ``args.out`` locked (one writer at a time)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    from baselines.single_run import format_single_run, train_single_run

    done = train_single_run(args.method, args.out, seed=args.seed, episodes=args.episodes,
                            tilt_deg=args.tilt, pmnn=args.pmnn, dataset=args.dataset,
                            hyperparams=args.hyperparams, eval_tilts=args.eval_tilts,
                            eval_seeds=args.eval_seeds, curve_points=args.curve_points,
                            workers=args.workers, eval_only=args.eval_only,
                            fresh=args.fresh, progress=not args.no_progress)
    print(format_single_run(done))
    return 0
