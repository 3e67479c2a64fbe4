#!/usr/bin/env python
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
train_rl.py on the same OUT fails at once (exit status 2).

Our checkpoints and run.json are arrays and JSON, read without unpickling. SB3's model
files (OUT/model.zip, OUT/checkpoint/model.zip and replay_buffer.pkl) are read only by
SB3, which unpickles parts of them: resume or evaluate only run directories you trust.

Examples
--------
  python scripts/train_rl.py --method ppo --seed 0 --out runs/rl/ppo_s0 --episodes 20
  python scripts/train_rl.py --method cmaes --tilt 12 --seed 0 --out runs/rl/cma12
  python scripts/train_rl.py --method ppo_pmnn --tilt 12 --pmnn runs/policies/pmnn_100 --out D
  python scripts/train_rl.py --method ppo --seed 0 --out runs/rl/ppo_s0 --eval-only
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    from baselines.registry import METHODS

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                epilog=__doc__.split("\n\n", 1)[1],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--method", required=True, help=f"one of {', '.join(METHODS)}")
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
    args = p.parse_args(argv)
    if args.method not in METHODS:
        p.error(f"--method {args.method!r} is not a method; allowed: {', '.join(METHODS)}")
    m = METHODS[args.method]
    if m.kind in ("per_tilt", "finetune") and args.tilt is None:
        p.error(f"--method {args.method} runs at one tilt; pass --tilt DEG")
    if m.needs_pmnn and args.pmnn is None:
        p.error(f"--method {args.method} needs --pmnn DIR (a CouplingPolicy bundle)")
    for flag, path in (("--pmnn", args.pmnn), ("--dataset", args.dataset),
                       ("--hyperparams", args.hyperparams)):
        if path is not None and not path.exists():
            p.error(f"{flag} {path}: no such file or directory")
    if m.needs_dataset and args.dataset is None:
        p.error("--method pi2_retrain needs --dataset PATH (the demos)")
    if args.eval_seeds < 1:
        p.error(f"--eval-seeds {args.eval_seeds}: must be >= 1")
    if args.eval_only and not (args.out / "run.json").is_file():
        p.error(f"--eval-only: {args.out} holds no finished run (no run.json)")
    return args


def main(argv: list[str] | None = None) -> int:
    """Train and evaluate one run with ``--out`` locked; returns the exit status."""
    args = parse_args(argv)
    from asm_envs.errors import DataError
    from asm_envs.output_lock import run_locked

    # a checkpoint or record that cannot be trusted is an error message, not a traceback
    return run_locked(args.out, lambda: _run(args), failures={DataError: 1})


def _run(args: argparse.Namespace) -> int:
    """The work of :func:`main`, with ``args.out`` locked (one writer at a time)."""
    import os

    os.environ.setdefault("MUJOCO_GL", "egl")
    from asm_envs.atomic import atomic_write_json
    from asm_envs.errors import DataError
    from baselines.common import eval_seeds_for, set_torch_threads
    from baselines.config import TRAINED, UNSEEN
    from baselines.registry import get_method
    from baselines.runner import evaluate_output, load_run, make_context, save_run
    from baselines.stats import curve_bands, plot_curves

    set_torch_threads(1)
    tilts = args.eval_tilts or ([args.tilt] if args.tilt is not None else [*TRAINED, *UNSEEN])
    if args.eval_only:
        doc, out = load_run(args.out / "run.json")
        if doc.get("method") != args.method:
            raise DataError(args.out / "run.json", f"records a run of another method; "
                                                   f"--method is {args.method!r}",
                            field="method", value=doc.get("method"))
    else:
        ctx = make_context(args.method, args.seed, args.out, hyperparams=args.hyperparams,
                           episodes=args.episodes, tilt_deg=args.tilt,
                           curve_tilts=tuple(tilts),
                           # the curve's points (the start included) on the final
                           # evaluation's env seeds, so they compare episode for episode
                           curve_seeds=eval_seeds_for(args.seed, args.eval_seeds),
                           curve_points=args.curve_points, pmnn_bundle=args.pmnn,
                           dataset=args.dataset, progress=not args.no_progress,
                           resume=not args.fresh)
        out = get_method(args.method).train(ctx)
        save_run(args.out / "run.json", out, method=args.method, seed=args.seed)
    records = evaluate_output(out, args.method, tilts, eval_seeds_for(args.seed, args.eval_seeds),
                              workers=args.workers, progress=not args.no_progress)
    run = {"method": args.method, "seed": args.seed, "env_id": out.env_id,
           "episodes": out.episodes, "records": records, "curve": out.curve}
    bands = curve_bands([run])
    atomic_write_json(args.out / "result.json",
                      {**run, "learning_curves": bands, "extra": out.extra})
    if bands:
        plot_curves({"methods": {args.method: {"learning_curves": bands}}},
                    args.out / "curve.png")
    history = out.extra.get("history")
    if args.method == "pi2_retrain" and history:
        from baselines.retrain_loop import distillation_table

        print(distillation_table(history))
    mis = [r["misalignment_p3_mean_deg"] for r in records]
    print(f"{args.method} seed {args.seed}: {out.episodes} env episodes, mean misalignment "
          f"{sum(mis) / len(mis):.2f} deg over {len(mis)} episodes; wrote "
          f"{args.out / 'result.json'}" + (f" and {args.out / 'curve.png'}" if bands else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
