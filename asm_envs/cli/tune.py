"""Hyperparameter search of a feedback-model family with Ray Tune.

For each --family, Ray Tune runs --samples trials suggested by OptunaSearch (Optuna's TPE
sampler, seeded with --seed). A trial builds the family's model with the suggested knobs
and, for each primitive and each of the first --folds leave-one-demo-out folds, fits it on
the fold's training split (early stopping on its validation split, the benchmark's own
85 / 7.5 / 7.5 split and seeds) and scores it on the validation split. The objective is
the mean validation NMSE over those (primitive, fold) pairs. The test split and the
held-out (generalization) demos are never built, so this is honest model selection. One
caveat: the validation rows of fold k come from the demos other folds hold out, so a
configuration tuned on several folds has seen (through the validation NMSE only) demos
that the benchmark later holds out; use --folds 1 to tune on fold 0 alone. The logic is
feedback_models.tune (run_tuning).

Search spaces (what the families offer): each family's row in feedback_models/registry.py
holds its knobs (Family.search_space; the list below is read from it), and a family with
none is not tunable. PMNN-100 and the FFNNs search the learning rate lr, RMSProp's L2
penalty weight_decay (the paper's default is 0, no decay), dropout and the hidden width
(PMNN: one layer; FFNN: two layers, H and H/4). pmnn_6 keeps its 6 hidden units (its width
is what defines it); pmnn_0 has no hidden layer, so no dropout either. PCA+RBF trains
nothing by gradient: it searches the PCA variance kept and the number of phase kernels
n_phase (its ridge is already chosen by validation NMSE inside every fit). AE+RBF is not
tuned (its autoencoder has its own training).

The best configuration of every family goes to OUT/best_config.json, in the format
`asm-envs benchmark --config` reads ({"config_version": 1, "families": {...}} plus a
"tuning" record: objective, trials, search space, seeds); OUT/trials.json lists every
trial with its validation NMSE. Ray runs locally with --workers CPUs (trials at once), or
joins the cluster at --ray-address (started with `ray start --head`).

Examples
--------
  asm-envs tune --family pmnn_100 pca_rbf --samples 20 --out runs/tune
  asm-envs tune --family pmnn_100 --quick --samples 8 --folds 1 --out /tmp/t
  asm-envs tune --family pca_rbf --synthetic --samples 2 --out /tmp/ts
  asm-envs benchmark --out runs/bench_tuned --config runs/tune/best_config.json
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from asm_envs.cli._command import tunable_choices


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``asm-envs tune``; the epilog ends with the families' search spaces."""
    p = parser
    found = tunable_choices()
    tunable, spaces = found if found is not None else (None, None)
    if spaces is not None:
        p.epilog = f"{p.epilog}\n\n{spaces}" if p.epilog else spaces
    p.add_argument("--family", nargs="+", required=True, choices=tunable, metavar="ID",
                   help="families to tune: " + (
                       ", ".join(tunable) if tunable is not None
                       else "those of feedback_models.registry with a search space "
                            "(needs the models extra)"))
    p.add_argument("--out", type=Path, default=Path("runs/tune"), metavar="DIR",
                   help="output directory (default: runs/tune)")
    p.add_argument("--dataset", type=Path, default=Path("runs/dataset/dataset.h5"),
                   metavar="PATH", help="dataset file (default: runs/dataset/dataset.h5)")
    p.add_argument("--synthetic", action="store_true",
                   help="ignore --dataset; tune on a small SYNTHETIC dataset written to "
                        "OUT/synthetic_dataset.h5 (a smoke run, not a result)")
    p.add_argument("--samples", type=int, default=20, metavar="N",
                   help="trials per family (default: 20)")
    p.add_argument("--folds", type=int, default=3, metavar="N",
                   help="validation splits of the first N folds in the objective "
                        "(default: 3)")
    p.add_argument("--primitives", nargs="+", type=int, default=[2, 3], choices=[1, 2, 3],
                   metavar="I", help="primitives (default: 2 3)")
    p.add_argument("--quick", action="store_true",
                   help="the benchmark's --quick budget (max 600 steps) instead of the "
                        "default (max 4000)")
    p.add_argument("--seed", type=int, default=0,
                   help="master seed: the folds' splits and model seeds, and Optuna's "
                        "sampler (default: 0)")
    p.add_argument("--workers", type=int, default=2, metavar="N",
                   help="trials at once, one CPU each; the CPUs of the local Ray instance "
                        "(default: 2)")
    p.add_argument("--ray-address", default=None, metavar="ADDR",
                   help="join a running Ray cluster (`ray start --head`; HOST:6379 or auto) "
                        "instead of starting a local one")


def check_arguments(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """``parser.error`` (exit status 2) for bad values."""
    from feedback_models.tune import tunable_families

    tunable = tunable_families()
    bad = [f for f in args.family if f not in tunable]
    if bad:  # only reachable when the choices could not be listed at parse time
        parser.error(f"--family {' '.join(bad)}: not tunable; choose from {', '.join(tunable)}")
    for name in ("samples", "folds", "workers"):
        if getattr(args, name) < 1:
            parser.error(f"--{name}={getattr(args, name)} is out of range; allowed: "
                         "integers >= 1")
    if args.ray_address is not None and not args.ray_address.strip():
        parser.error("--ray-address='' is out of range; allowed: HOST:PORT, ray://HOST:PORT "
                     "or auto")
    if not args.synthetic and not args.dataset.is_file():
        parser.error(f"--dataset {args.dataset}: no such file (collect it with "
                     "asm-envs collect, or use --synthetic)")


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Check the options, then tune every --family into --out (locked while it runs)."""
    check_arguments(parser, args)
    from asm_envs.output_lock import run_locked

    return run_locked(args.out, lambda: _tune(args))


def _tune(args: argparse.Namespace) -> int:
    """The work of :func:`run`, with ``args.out`` locked (one writer at a time)."""
    from feedback_models.tune import RayStartError, format_tuning, run_tuning

    try:
        result = run_tuning(args.family, args.dataset, args.out, synthetic=args.synthetic,
                            prims=args.primitives, folds=args.folds, quick=args.quick,
                            seed=args.seed, samples=args.samples, workers=args.workers,
                            ray_address=args.ray_address)
    except RayStartError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(format_tuning(result))
    return 0
